<!-- The soak (scripts/whereami soak, docs/soak.md): the world, the MCL with the EKF beside it,
     and navigation, as robot.launch.xml brings them up, and the watch node, which sends random
     goals for `hours` of wall time, samples every node's memory and CPU and both localisers'
     errors, and then takes the launch down. -->
<launch>
  <arg name="robot" default="benchmark"/>
  <arg name="world" default="$(find whereami)/worlds/office.yaml"/>
  <arg name="hours" default="2.0"/>
  <arg name="real_time_factor" default="2.0"/>
  <arg name="seed" default="1"/>
  <arg name="out"/>                         <!-- folder: samples.csv, goals.csv, events.log -->
  <arg name="sample_period" default="60"/>  <!-- wall s between samples -->
  <arg name="bag" default=""/>              <!-- a rosbag of what replay needs (none: "") -->

  <!-- Every node at its usual level, and move_base's heap after each goal (docs/soak.md). -->
  <env name="ROSCONSOLE_CONFIG_FILE" value="$(find whereami)/config/soak_rosconsole.config"/>

  <include file="$(find whereami)/launch/robot.launch.xml">
    <arg name="robot" value="$(arg robot)"/>
    <arg name="world" value="$(arg world)"/>
    <arg name="localiser" value="mcl"/>
    <arg name="ekf_beside" value="true"/>
    <arg name="navigation" value="true"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="real_time_factor" value="$(arg real_time_factor)"/>
  </include>

  <node if="$(eval bag != '')" pkg="rosbag" type="record" name="record"
        args="-O $(arg bag) --lz4 /scan /tf /tf_static /odom /ground_truth"/>

  <node pkg="whereami" type="soak_node.py" name="soak" required="true" output="screen">
    <param name="hours" value="$(arg hours)"/>
    <param name="world" value="$(arg world)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="out" value="$(arg out)"/>
    <param name="sample_period" value="$(arg sample_period)"/>
  </node>
</launch>
