<!-- The alternative robot of the "Where Am I" study in a world. docs/launch.md lists the args. -->
<launch>
  <arg name="world" default="$(find whereami)/worlds/arena.yaml"/>
  <arg name="localiser" default="none"/>
  <arg name="navigation" default="false"/>
  <arg name="planner" default="astar"/>
  <arg name="controller" default="dwa"/>
  <arg name="rviz" default="false"/>
  <arg name="headless" default="false"/>
  <arg name="seed" default="1"/>
  <arg name="real_time_factor" default="1.0"/>
  <arg name="x" default=""/>
  <arg name="y" default=""/>
  <arg name="yaw" default=""/>
  <arg name="ekf_beside" default="false"/>
  <arg name="mcl_beside" default="false"/>
  <include file="$(find whereami)/launch/robot.launch.xml">
    <arg name="robot" value="alternative"/>
    <arg name="world" value="$(arg world)"/>
    <arg name="localiser" value="$(arg localiser)"/>
    <arg name="navigation" value="$(arg navigation)"/>
    <arg name="planner" value="$(arg planner)"/>
    <arg name="controller" value="$(arg controller)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="headless" value="$(arg headless)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="real_time_factor" value="$(arg real_time_factor)"/>
    <arg name="x" value="$(arg x)"/>
    <arg name="y" value="$(arg y)"/>
    <arg name="yaw" value="$(arg yaw)"/>
    <arg name="ekf_beside" value="$(arg ekf_beside)"/>
    <arg name="mcl_beside" value="$(arg mcl_beside)"/>
  </include>
</launch>
