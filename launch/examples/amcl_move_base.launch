<!-- Bring your own stack: ROS amcl + move_base with the paper's Table 3 values, started beside
     each trial's world and map server by

       scripts/whereami experiment (localiser none, navigation false, extra-launch this file)

     and scored exactly as ours are; the exact command line is in docs/experiment.md.

     Debian 12 packages neither amcl nor move_base, so this file needs a ROS install that has
     them (ros-noetic-amcl, ros-noetic-move-base, ros-noetic-dwa-local-planner and
     ros-noetic-global-planner, e.g. on Ubuntu 20.04); the project's test suite cannot run
     it. The trial tells amcl the start through initialpose (amcl's default covariance), as a
     user would with rviz's 2D Pose Estimate. -->
<launch>
  <node pkg="amcl" type="amcl" name="amcl" output="screen">
    <param name="odom_model_type" value="diff-corrected"/>
    <param name="base_frame_id" value="base_footprint"/>
    <param name="transform_tolerance" value="0.2"/>                       <!-- Table 3 -->
  </node>
  <node pkg="move_base" type="move_base" name="move_base" output="screen">
    <param name="base_global_planner" value="global_planner/GlobalPlanner"/>
    <param name="base_local_planner" value="dwa_local_planner/DWAPlannerROS"/>
    <param name="controller_frequency" value="10.0"/>                      <!-- Table 3 -->
    <rosparam subst_value="true">
      global_costmap:
        global_frame: map
        robot_base_frame: base_footprint
        update_frequency: 20.0        # Table 3
        publish_frequency: 20.0       # Table 3
        transform_tolerance: 0.2      # Table 3
        static_map: true
        plugins:
          - {name: static_layer, type: "costmap_2d::StaticLayer"}
          - {name: obstacle_layer, type: "costmap_2d::ObstacleLayer"}
          - {name: inflation_layer, type: "costmap_2d::InflationLayer"}
        obstacle_layer:
          observation_sources: scan
          scan: {sensor_frame: laser_link, data_type: LaserScan, topic: scan, marking: true,
                 clearing: true, obstacle_range: 8.0, raytrace_range: 10.0}   # Table 3
        inflation_layer: {inflation_radius: 0.3}                               # Table 3
      local_costmap:
        global_frame: odom
        robot_base_frame: base_footprint
        update_frequency: 20.0
        publish_frequency: 20.0
        transform_tolerance: 0.2
        rolling_window: true
        width: 5.0
        height: 5.0
        resolution: 0.05
        plugins:
          - {name: obstacle_layer, type: "costmap_2d::ObstacleLayer"}
          - {name: inflation_layer, type: "costmap_2d::InflationLayer"}
        obstacle_layer:
          observation_sources: scan
          scan: {sensor_frame: laser_link, data_type: LaserScan, topic: scan, marking: true,
                 clearing: true, obstacle_range: 8.0, raytrace_range: 10.0}   # Table 3
        inflation_layer: {inflation_radius: 0.3}
    </rosparam>
    <param name="global_costmap/robot_radius" value="0.26"/>
    <param name="local_costmap/robot_radius" value="0.26"/>
  </node>
</launch>
