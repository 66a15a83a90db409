<?xml version="1.0"?>
<package format="2">
  <name>controller_manager_msgs</name>
  <version>0.20.0</version>
  <description>
    Message-only stand-in for controller_manager_msgs (ros_control, ROS 1 Noetic), carried
    by tams_pour for systems without ros_control (Debian 12): list_controllers and
    switch_controller, field for field as upstream so that md5sums match a real controller
    manager (pinned by test/ros/test_interfaces.py).
  </description>
  <maintainer email="tams-pour@example.org">tams_pour developers</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <depend>std_msgs</depend>
  <exec_depend>message_runtime</exec_depend>
</package>
