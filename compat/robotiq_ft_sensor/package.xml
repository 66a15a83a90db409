<?xml version="1.0"?>
<package format="2">
  <name>robotiq_ft_sensor</name>
  <version>1.0.0</version>
  <description>
    Service-only stand-in for robotiq_ft_sensor (ros-industrial robotiq), carried by
    tams_pour for systems without the Robotiq driver (Debian 12): the FT150 driver's
    sensor_accessor (zeroing), field for field as upstream so that the md5sum matches the
    real driver's service (pinned by test/ros/test_interfaces.py).
  </description>
  <maintainer email="tams-pour@example.org">tams_pour developers</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <depend>std_msgs</depend>
  <exec_depend>message_runtime</exec_depend>
</package>
