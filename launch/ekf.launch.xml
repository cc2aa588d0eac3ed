<!-- The EKF localiser (localiser:=ekf in robot.launch.xml, or beside the MCL with
     ekf_beside:=true): odometry prediction, laser scan-to-map and camera-landmark corrections.
     Parameters: config/ekf.yaml (docs/ekf.md). The initial pose is the spawn pose given to the
     world (x, y, yaw args) with amcl's default covariance; the landmarks come from the world. -->
<launch>
  <arg name="x" default="0.0"/>
  <arg name="y" default="0.0"/>
  <arg name="yaw" default="0.0"/>
  <arg name="seed" default="1"/>  <!-- unused: the EKF draws no random numbers -->
  <arg name="world" default=""/>
  <arg name="publish_tf" default="true"/>
  <arg name="use_laser" default="true"/>  <!-- false: landmarks only -->
  <node pkg="whereami" type="ekf" name="ekf" output="screen">
    <rosparam command="load" file="$(find whereami)/config/ekf.yaml"/>
    <param name="initial_pose_x" value="$(arg x)"/>
    <param name="initial_pose_y" value="$(arg y)"/>
    <param name="initial_pose_a" value="$(arg yaw)"/>
    <param name="world" value="$(arg world)"/>
    <param name="publish_tf" value="$(arg publish_tf)"/>
    <param name="use_laser" value="$(arg use_laser)"/>
  </node>
</launch>
