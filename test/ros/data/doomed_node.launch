<!-- A node that dies at start (a map server given no map): the trial must be recorded as
     crashed, naming the node and its exit code (test_experiment_cli.py). -->
<launch>
  <node pkg="whereami" type="map_server" name="doomed" args="/nonexistent/map.yaml"/>
</launch>
