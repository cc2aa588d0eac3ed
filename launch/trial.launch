<!-- One experiment trial (scripts/whereami experiment starts one per trial, each on its own
     master): the stack of robot.launch.xml, or the user's own (localiser:=none
     navigation:=false extra_launch:=FILE), and the trial node, which sends the goal, scores
     the run and, when it is done, takes the launch down. docs/experiment.md. -->
<launch>
  <arg name="robot"/>
  <arg name="world"/>
  <arg name="x"/>
  <arg name="y"/>
  <arg name="yaw"/>
  <arg name="goal"/>                       <!-- "[x, y, yaw]" in the map frame -->
  <arg name="out"/>                        <!-- the trial's row (JSON) -->
  <arg name="trajectory"/>                 <!-- the trial's samples (CSV) -->
  <arg name="scenario" default="paper"/>   <!-- paper | tracking | global | kidnap | random -->
  <arg name="localiser" default="mcl"/>    <!-- mcl | ekf | none -->
  <arg name="beside" default=""/>          <!-- ekf beside the mcl, mcl beside the ekf, or "" -->
  <arg name="navigation" default="true"/>
  <arg name="planner" default="astar"/>
  <arg name="controller" default="dwa"/>
  <arg name="seed" default="1"/>
  <arg name="real_time_factor" default="2.0"/>
  <arg name="time_limit" default="300"/>   <!-- s of sim time from the goal -->
  <arg name="stuck_time" default="30"/>    <!-- s of sim time without progress: stuck -->
  <arg name="kidnap_after" default="0"/>   <!-- m driven before the teleport (kidnap) -->
  <arg name="kidnap_to" default="[]"/>
  <arg name="extra_launch" default=""/>    <!-- the user's own nodes, started beside -->
  <arg name="screenshots" default=""/>     <!-- a directory: rviz pictures at start, mid, goal -->
  <arg name="bag" default=""/>             <!-- a rosbag of the trial (all but the camera) -->

  <include file="$(find whereami)/launch/robot.launch.xml">
    <arg name="robot" value="$(arg robot)"/>
    <arg name="world" value="$(arg world)"/>
    <arg name="x" value="$(arg x)"/>
    <arg name="y" value="$(arg y)"/>
    <arg name="yaw" value="$(arg yaw)"/>
    <arg name="localiser" value="$(arg localiser)"/>
    <arg name="ekf_beside" value="$(eval beside == 'ekf')"/>
    <arg name="mcl_beside" value="$(eval beside == 'mcl')"/>
    <arg name="navigation" value="$(arg navigation)"/>
    <arg name="planner" value="$(arg planner)"/>
    <arg name="controller" value="$(arg controller)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="real_time_factor" value="$(arg real_time_factor)"/>
  </include>
  <include if="$(eval extra_launch != '')" file="$(arg extra_launch)"/>
  <node if="$(eval bag != '')" pkg="rosbag" type="record" name="record"
        args="-a -x '/camera/.*' -O $(arg bag) --lz4"/>

  <node pkg="whereami" type="trial_node.py" name="trial" required="true" output="screen">
    <param name="scenario" value="$(arg scenario)"/>
    <rosparam param="goal" subst_value="true">$(arg goal)</rosparam>
    <param name="out" value="$(arg out)"/>
    <param name="trajectory" value="$(arg trajectory)"/>
    <param name="beside" value="$(arg beside)"/>
    <param name="localiser" value="$(arg localiser)"/>
    <param name="screenshots" value="$(arg screenshots)"/>
    <param name="time_limit" value="$(arg time_limit)"/>
    <param name="stuck_time" value="$(arg stuck_time)"/>
    <param name="kidnap_after" value="$(arg kidnap_after)"/>
    <rosparam param="kidnap_to" subst_value="true">$(arg kidnap_to)</rosparam>
  </node>
</launch>
