<!-- The world node alone, unpaced (real_time_factor 0), every sensor at its default rate and
     rendered although nobody subscribes, for `seconds` of sim time; it then prints how many
     times real time it ran. Used by `scripts/whereami bench`. -->
<launch>
  <arg name="robot" default="benchmark"/>
  <arg name="world" default="$(find whereami)/worlds/arena.yaml"/>
  <arg name="seconds" default="60"/>
  <param name="/use_sim_time" value="true"/>
  <param name="robot_description" textfile="$(find whereami)/urdf/$(arg robot).urdf"/>
  <node pkg="whereami" type="world" name="world" required="true" output="screen">
    <rosparam command="load" file="$(find whereami)/config/world.yaml"/>
    <param name="world" value="$(arg world)"/>
    <param name="robot_description_file" value="$(find whereami)/urdf/$(arg robot).urdf"/>
    <param name="real_time_factor" value="0.0"/>
    <param name="render_unsubscribed" value="true"/>
    <param name="exit_after" value="$(arg seconds)"/>
    <!-- a slow constant turn, so the laser and camera see changing views -->
    <rosparam param="script">[[1000.0, 0.0, 0.3]]</rosparam>
  </node>
</launch>
