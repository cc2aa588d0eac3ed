<!-- The EKF localiser (localiser:=ekf in robot.launch.xml, or beside the MCL with
     ekf_beside:=true): odometry prediction, laser scan-to-map and camera-landmark corrections.
     Parameters: config/ekf.yaml (docs/ekf.md). The initial pose is the spawn pose given to the
     world (x, y, yaw args) with amcl's default covariance; the landmarks come from the world. -->
<launch>
  <!-- x, y, yaw: the initial pose (one left empty: 0); all three empty: the spawn pose
       of `world` -->
  <arg name="x" default=""/>
  <arg name="y" default=""/>
  <arg name="yaw" default=""/>
  <arg name="seed" default="1"/>  <!-- unused: the EKF draws no random numbers -->
  <arg name="world" default=""/>
  <arg name="publish_tf" default="true"/>
  <arg name="use_laser" default="true"/>  <!-- false: landmarks only -->
  <node pkg="whereami" type="ekf" name="ekf" output="screen">
    <rosparam command="load" file="$(find whereami)/config/ekf.yaml"/>
    <param name="initial_pose_world" value="$(arg world)"
           if="$(eval (arg('x'), arg('y'), arg('yaw')) == ('', '', ''))"/>
    <param name="initial_pose_x" value="$(eval arg('x') or 0.0)"/>
    <param name="initial_pose_y" value="$(eval arg('y') or 0.0)"/>
    <param name="initial_pose_a" value="$(eval arg('yaw') or 0.0)"/>
    <param name="world" value="$(arg world)"/>
    <param name="publish_tf" value="$(arg publish_tf)"/>
    <param name="use_laser" value="$(arg use_laser)"/>
  </node>
</launch>
