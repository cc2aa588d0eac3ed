<!-- The MCL localiser (localiser:=mcl in robot.launch.xml): publishes map->odom.
     Parameters: config/mcl.yaml (docs/mcl.md). The initial pose is the spawn pose given to the
     world (x, y, yaw args), with amcl's default covariance around it, as the paper started. -->
<launch>
  <arg name="x" default="0.0"/>
  <arg name="y" default="0.0"/>
  <arg name="yaw" default="0.0"/>
  <arg name="seed" default="1"/>
  <arg name="tf_broadcast" default="true"/>
  <node pkg="whereami" type="mcl" name="mcl" output="screen">
    <rosparam command="load" file="$(find whereami)/config/mcl.yaml"/>
    <param name="initial_pose_x" value="$(arg x)"/>
    <param name="initial_pose_y" value="$(arg y)"/>
    <param name="initial_pose_a" value="$(arg yaw)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="tf_broadcast" value="$(arg tf_broadcast)"/>
  </node>
</launch>
