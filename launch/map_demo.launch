<!-- Serve one map with whereami's map_server and draw what it serves to a PNG.
     roslaunch whereami map_demo.launch map:=/abs/path/map.yaml out:=/abs/path/map.png -->
<launch>
  <arg name="map" default="$(find whereami)/maps/arena.yaml"/>
  <arg name="out" default="/tmp/whereami_map.png"/>
  <node pkg="whereami" type="map_server" name="map_server" args="$(arg map)" required="true"/>
  <node pkg="whereami" type="map_snapshot.py" name="map_snapshot" output="screen"
        args="--out $(arg out) --timeout 30" required="true"/>
</launch>
