<?xml version="1.0"?>
<package format="2">
  <name>ur_msgs</name>
  <version>1.3.4</version>
  <description>
    Service-only stand-in for ur_msgs (Universal_Robots_ROS_Driver), carried by tams_pour for
    systems without the UR driver (Debian 12): SetSpeedSliderFraction, field for field as
    upstream so that its md5sum matches the real driver's service (pinned by
    test/ros/test_interfaces.py).
  </description>
  <maintainer email="tams-pour@example.org">tams_pour developers</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <depend>std_msgs</depend>
  <exec_depend>message_runtime</exec_depend>
</package>
