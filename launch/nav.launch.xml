<!-- The navigation node (navigation:=true in robot.launch.xml), run as move_base so every
     name resolves as move_base's: action move_base, move_base_simple/goal, move_base/make_plan,
     move_base/clear_costmaps. Parameters: config/nav.yaml (docs/nav.md); the footprint comes
     from robot_description (the URDF). -->
<launch>
  <arg name="planner" default="astar"/>      <!-- astar | ompl -->
  <arg name="controller" default="dwa"/>     <!-- dwa | rpp -->
  <arg name="_planner_check" value="$(eval planner in ('astar', 'ompl') or
       planner_must_be_astar_or_ompl)"/>
  <arg name="_controller_check" value="$(eval controller in ('dwa', 'rpp') or
       controller_must_be_dwa_or_rpp)"/>
  <node pkg="whereami" type="move_base" name="move_base" output="screen" required="true">
    <rosparam command="load" file="$(find whereami)/config/nav.yaml"/>
    <param name="planner" value="$(arg planner)"/>
    <param name="controller" value="$(arg controller)"/>
    <!-- OMPL spends its whole time budget on every plan, in the control loop: plan once,
         and again only when the plan fails (docs/nav.md, known gaps). -->
    <param name="planner_frequency" value="0.0" if="$(eval planner == 'ompl')"/>
  </node>
</launch>
