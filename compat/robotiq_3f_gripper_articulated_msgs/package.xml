<?xml version="1.0"?>
<package format="2">
  <name>robotiq_3f_gripper_articulated_msgs</name>
  <version>1.0.0</version>
  <description>
    Message-only stand-in for robotiq_3f_gripper_articulated_msgs (ros-industrial robotiq),
    carried by tams_pour for systems without the Robotiq driver (Debian 12): the
    register-level input and output of the 3-finger gripper, field for field as upstream so
    that md5sums match the real driver's topics (pinned by test/ros/test_interfaces.py).
  </description>
  <maintainer email="tams-pour@example.org">tams_pour developers</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <depend>std_msgs</depend>
  <exec_depend>message_runtime</exec_depend>
</package>
