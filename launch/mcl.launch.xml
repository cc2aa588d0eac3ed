<!-- The MCL localiser (localiser:=mcl in robot.launch.xml): publishes map->odom.
     Parameters: config/mcl.yaml (docs/mcl.md). The initial pose is the spawn pose given to the
     world (x, y, yaw args), with amcl's default covariance around it, as the paper started. -->
<launch>
  <!-- x, y, yaw: the initial pose (one left empty: 0); all three empty: the spawn pose
       of `world` -->
  <arg name="x" default=""/>
  <arg name="y" default=""/>
  <arg name="yaw" default=""/>
  <arg name="seed" default="1"/>
  <arg name="world" default=""/>
  <arg name="tf_broadcast" default="true"/>
  <node pkg="whereami" type="mcl" name="mcl" output="screen">
    <rosparam command="load" file="$(find whereami)/config/mcl.yaml"/>
    <param name="initial_pose_world" value="$(arg world)"
           if="$(eval (arg('x'), arg('y'), arg('yaw')) == ('', '', ''))"/>
    <param name="initial_pose_x" value="$(eval arg('x') or 0.0)"/>
    <param name="initial_pose_y" value="$(eval arg('y') or 0.0)"/>
    <param name="initial_pose_a" value="$(eval arg('yaw') or 0.0)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="tf_broadcast" value="$(arg tf_broadcast)"/>
  </node>
</launch>
