<!-- One robot drives a tour of the arena, steering on ground truth, localised by the MCL from
     the paper's start, the EKF beside it; used by scripts/whereami demo. -->
<launch>
  <arg name="robot" default="benchmark"/>
  <arg name="out" default="/tmp/whereami_tour.csv"/>
  <arg name="seed" default="1"/>
  <include file="$(find whereami)/launch/robot.launch.xml">
    <arg name="robot" value="$(arg robot)"/>
    <arg name="localiser" value="mcl"/>
    <arg name="ekf_beside" value="true"/>
    <arg name="real_time_factor" value="2.0"/>
    <arg name="seed" value="$(arg seed)"/>
  </include>
  <node pkg="whereami" type="demo_tour.py" name="demo_tour" output="screen" required="true"
        args="--out $(arg out)"/>
</launch>
