<?xml version="1.0"?>
<package format="2">
  <name>urgr</name>
  <version>0.1.0</version>
  <description>
    Ultra-range gesture recognition (URGR) for commanding a quadruped robot (Unitree Go1) with hand
    gestures from up to 25 m with one RGB webcam: a pretrained person detector, an experimental hand
    stage (hand locator + hand classifier, trained on synthetic renderings only and not yet measured
    on real people gesturing), and a gesture-to-Go1 behaviour layer that starts with motion disabled.
  </description>
  <maintainer email="urgr@example.org">urgr founders</maintainer>
  <license>MIT</license>

  <buildtool_depend>catkin</buildtool_depend>

  <depend>roscpp</depend>
  <depend>roslib</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>sensor_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>image_transport</depend>
  <depend>cv_bridge</depend>
  <depend>camera_info_manager</depend>
  <depend>tf2</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_geometry_msgs</depend>
  <depend>nodelet</depend>
  <depend>rosbag</depend>

  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>

  <test_depend>rostest</test_depend>
  <test_depend>rosunit</test_depend>

  <export>
    <nodelet plugin="${prefix}/nodelet_plugins.xml"/>
  </export>
</package>
