<!-- Shared bring-up of one robot in a world: world (simulator) + map_server +
     robot_state_publisher (+ localiser, navigation, rviz as they land).
     Included by benchmark.launch and alternative.launch; see docs/launch.md. -->
<launch>
  <arg name="robot"/>
  <arg name="world" default="$(find whereami)/worlds/arena.yaml"/>
  <arg name="localiser" default="none"/>   <!-- mcl | ekf | truth | none (bring your own) -->
  <arg name="navigation" default="false"/>
  <arg name="rviz" default="false"/>
  <arg name="headless" default="false"/>
  <arg name="seed" default="1"/>
  <arg name="real_time_factor" default="1.0"/>
  <arg name="x" default=""/>
  <arg name="y" default=""/>
  <arg name="yaw" default=""/>
  <!-- With localiser:=mcl, also run the EKF passively (no map->odom) for a head-to-head. -->
  <arg name="ekf_beside" default="false"/>

  <param name="/use_sim_time" value="true"/>
  <param name="robot_description" textfile="$(find whereami)/urdf/$(arg robot).urdf"/>

  <node pkg="whereami" type="world" name="world" required="true" output="screen">
    <rosparam command="load" file="$(find whereami)/config/world.yaml"/>
    <param name="world" value="$(arg world)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="real_time_factor" value="$(arg real_time_factor)"/>
    <param name="x" value="$(arg x)" if="$(eval arg('x') != '')"/>
    <param name="y" value="$(arg y)" if="$(eval arg('y') != '')"/>
    <param name="yaw" value="$(arg yaw)" if="$(eval arg('yaw') != '')"/>
    <param name="publish_truth_tf" value="$(eval arg('localiser') == 'truth')"/>
  </node>

  <!-- The map node reads the world file's `map:` (or a plain map_server YAML). -->
  <node pkg="whereami" type="map_server" name="map_server" args="$(arg world)" required="true"/>

  <node pkg="robot_state_publisher" type="robot_state_publisher" name="robot_state_publisher">
    <param name="publish_frequency" value="50.0"/>
  </node>

  <!-- The localiser starts from the spawn pose (x, y, yaw; 0 when not given, the worlds'
       usual spawn) with amcl's default initial covariance. -->
  <group if="$(eval localiser == 'mcl')">
    <include file="$(find whereami)/launch/mcl.launch.xml">
      <arg name="x" value="$(eval arg('x') if arg('x') != '' else 0.0)"/>
      <arg name="y" value="$(eval arg('y') if arg('y') != '' else 0.0)"/>
      <arg name="yaw" value="$(eval arg('yaw') if arg('yaw') != '' else 0.0)"/>
      <arg name="seed" value="$(arg seed)"/>
    </include>
  </group>
  <group if="$(eval localiser == 'ekf' or (localiser == 'mcl' and ekf_beside))">
    <include file="$(find whereami)/launch/ekf.launch.xml">
      <arg name="x" value="$(eval arg('x') if arg('x') != '' else 0.0)"/>
      <arg name="y" value="$(eval arg('y') if arg('y') != '' else 0.0)"/>
      <arg name="yaw" value="$(eval arg('yaw') if arg('yaw') != '' else 0.0)"/>
      <arg name="world" value="$(arg world)"/>
      <arg name="publish_tf" value="$(eval localiser == 'ekf')"/>
    </include>
  </group>
  <group if="$(arg navigation)">
    <include file="$(find whereami)/launch/navigation.launch.xml"/>
  </group>

  <node if="$(eval arg('rviz') and not arg('headless'))" pkg="rviz" type="rviz" name="rviz"
        args="-d $(find whereami)/config/whereami.rviz"/>
</launch>
