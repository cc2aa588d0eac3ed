<!-- Shared bring-up of one robot in a world: world (simulator) + map_server +
     robot_state_publisher (+ localiser, navigation, rviz as they land).
     Included by benchmark.launch and alternative.launch; see docs/launch.md. -->
<launch>
  <arg name="robot"/>
  <arg name="world" default="$(find whereami)/worlds/arena.yaml"/>
  <arg name="localiser" default="none"/>   <!-- mcl | ekf | truth | none (bring your own) -->
  <arg name="navigation" default="false"/>
  <arg name="planner" default="astar"/>     <!-- astar | ompl (navigation:=true) -->
  <arg name="controller" default="dwa"/>    <!-- dwa | rpp (navigation:=true) -->
  <arg name="rviz" default="false"/>
  <arg name="headless" default="false"/>
  <arg name="seed" default="1"/>
  <arg name="real_time_factor" default="1.0"/>
  <arg name="x" default=""/>
  <arg name="y" default=""/>
  <arg name="yaw" default=""/>
  <!-- With localiser:=mcl, also run the EKF passively (no map->odom) for a head-to-head. -->
  <arg name="ekf_beside" default="false"/>
  <!-- With localiser:=ekf, also run the MCL passively (no map->odom) for a head-to-head. -->
  <arg name="mcl_beside" default="false"/>

  <!-- What is not there is refused when the launch file is read, naming the reason (an
       unknown name in $(eval) makes roslaunch stop with it and exit 1). -->
  <arg name="_localiser_check" value="$(eval localiser in ('mcl', 'ekf', 'truth', 'none') or
       localiser_must_be_mcl_ekf_truth_or_none)"/>

  <arg name="_spawn_given" value="$(eval (arg('x'), arg('y'), arg('yaw')) != ('', '', ''))"/>

  <param name="/use_sim_time" value="true"/>
  <param name="robot_description" textfile="$(find whereami)/urdf/$(arg robot).urdf"/>

  <node pkg="whereami" type="world" name="world" required="true" output="screen">
    <rosparam command="load" file="$(find whereami)/config/world.yaml"/>
    <param name="world" value="$(arg world)"/>
    <param name="robot_description_file" value="$(find whereami)/urdf/$(arg robot).urdf"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="real_time_factor" value="$(arg real_time_factor)"/>
    <!-- the spawn: x, y, yaw (one left empty: 0); all three empty: the world file's -->
    <param name="x" value="$(eval arg('x') or 0.0)" if="$(arg _spawn_given)"/>
    <param name="y" value="$(eval arg('y') or 0.0)" if="$(arg _spawn_given)"/>
    <param name="yaw" value="$(eval arg('yaw') or 0.0)" if="$(arg _spawn_given)"/>
    <param name="publish_truth_tf" value="$(eval arg('localiser') == 'truth')"/>
  </node>

  <!-- The map node reads the world file's `map:` (or a plain map_server YAML). -->
  <node pkg="whereami" type="map_server" name="map_server" args="$(arg world)" required="true"/>

  <node pkg="robot_state_publisher" type="robot_state_publisher" name="robot_state_publisher">
    <param name="publish_frequency" value="50.0"/>
  </node>

  <!-- The localiser starts from the spawn pose (x, y, yaw as the world has them; the world
       file's spawn when none is given) with amcl's default initial covariance. -->
  <group if="$(eval localiser == 'mcl' or (localiser == 'ekf' and mcl_beside))">
    <include file="$(find whereami)/launch/mcl.launch.xml">
      <arg name="tf_broadcast" value="$(eval localiser == 'mcl')"/>
      <arg name="x" value="$(arg x)"/>
      <arg name="y" value="$(arg y)"/>
      <arg name="yaw" value="$(arg yaw)"/>
      <arg name="world" value="$(arg world)"/>
      <arg name="seed" value="$(arg seed)"/>
    </include>
  </group>
  <group if="$(eval localiser == 'ekf' or (localiser == 'mcl' and ekf_beside))">
    <include file="$(find whereami)/launch/ekf.launch.xml">
      <arg name="x" value="$(arg x)"/>
      <arg name="y" value="$(arg y)"/>
      <arg name="yaw" value="$(arg yaw)"/>
      <arg name="world" value="$(arg world)"/>
      <arg name="publish_tf" value="$(eval localiser == 'ekf')"/>
    </include>
  </group>
  <group if="$(arg navigation)">
    <include file="$(find whereami)/launch/nav.launch.xml">
      <arg name="planner" value="$(arg planner)"/>
      <arg name="controller" value="$(arg controller)"/>
    </include>
  </group>

  <node if="$(eval arg('rviz') and not arg('headless'))" pkg="rviz" type="rviz" name="rviz"
        args="-d $(find whereami)/config/whereami.rviz"/>
</launch>
