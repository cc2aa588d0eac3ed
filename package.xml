<?xml version="1.0"?>
<package format="3">
  <name>whereami</name>
  <version>0.1.0</version>
  <description>
    whereami: a ROS 1 localisation and navigation stack in C++ - a Bullet world simulator,
    an adaptive MCL, an EKF, costmaps and planners, and an experiment runner that reproduces
    and extends the "Where Am I" localisation study. Drop-in compatible with map_server, amcl
    and move_base interfaces.
  </description>
  <maintainer email="maintainers@whereami-robotics.org">whereami maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>

  <!-- ROS 1 -->
  <depend>roscpp</depend>
  <depend>std_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>std_srvs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>tf2</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_geometry_msgs</depend>
  <depend>message_filters</depend>
  <depend>dynamic_reconfigure</depend>
  <depend>tf2_msgs</depend>
  <depend>boost</depend>
  <depend>move_base_msgs</depend>
  <depend>actionlib</depend>
  <depend>actionlib_msgs</depend>
  <depend>map_msgs</depend>

  <!-- ROS-free core -->
  <depend>yaml-cpp</depend>
  <depend>libopencv-dev</depend>
  <depend>eigen</depend>
  <depend>bullet</depend>
  <depend>urdfdom</depend>
  <depend>osmesa</depend>
  <depend>ompl</depend>

  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>rviz</exec_depend>

  <!-- Python: launch-time tools, the screenshot, the demo -->
  <exec_depend>rospy</exec_depend>
  <exec_depend>roslaunch</exec_depend>
  <exec_depend>rosgraph</exec_depend>
  <exec_depend>roslib</exec_depend>
  <exec_depend>rosbag</exec_depend>
  <exec_depend>rosmaster</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>xvfb</exec_depend>

  <test_depend>rostest</test_depend>
  <test_depend>gtest</test_depend>
  <test_depend>python3-nose</test_depend>
  <test_depend>benchmark</test_depend>
</package>
