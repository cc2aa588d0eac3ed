<!-- "Bring your own stack", exercised with our own nodes: the experiment runs with its own
     localiser and navigation switched off and this file as the extra launch file, so the
     world comes from the trial and everything else from here (test_experiment_cli.py). The
     MCL starts at 0,0 and is told the start through initialpose by the trial, as amcl would
     be. -->
<launch>
  <include file="$(find whereami)/launch/mcl.launch.xml">
    <arg name="x" value="0"/>
    <arg name="y" value="0"/>
    <arg name="yaw" value="0"/>
  </include>
  <include file="$(find whereami)/launch/nav.launch.xml"/>
</launch>
