<?xml version="1.0"?>
<package format="3">
  <name>tams_pour</name>
  <version>0.1.0</version>
  <description>
    Adaptive pouring of liquids from human demonstrations: record people pouring, cut the
    recordings into motions, analyse and see them, and replay them on a UR5 arm.
  </description>
  <maintainer email="tams-pour@example.org">tams_pour developers</maintainer>
  <license>BSD</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>actionlib_msgs</depend>
  <depend>trajectory_msgs</depend>
  <depend>control_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>visualization_msgs</depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>ur_dashboard_msgs</exec_depend>
  <exec_depend>ur_msgs</exec_depend>
  <exec_depend>controller_manager_msgs</exec_depend>
  <exec_depend>robotiq_3f_gripper_articulated_msgs</exec_depend>
  <exec_depend>robotiq_ft_sensor</exec_depend>

  <exec_depend>message_runtime</exec_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>actionlib</exec_depend>
  <exec_depend>rosbag</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>rviz</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-pykdl</exec_depend>
  <exec_depend>python3-serial</exec_depend>
  <test_depend>rostest</test_depend>
  <test_depend>python3-pytest</test_depend>
</package>
