<launch>
  <!-- The real cell (thesis 6.1-6.3): a UR5 with ur_robot_driver, the Robotiq 3-finger gripper
       (ros-industrial robotiq_3f_gripper_control) and FT150 (robotiq_ft_sensor), the camera's
       driver (started apart: its image topics are arguments) and the USB glass scale, with the
       package's nodes on top: the same interfaces the simulated cell offers. The drivers are
       installed on the robot PC (README, "On the real cell"); each is started only when its
       argument is true, and its arguments are listed without them (roslaunch with its ros-args option). Check the
       cell first: rosrun tams_pour preflight. -->
  <arg name="robot_ip" doc="the UR5's IP address"/>
  <arg name="kinematics_config"
       doc="the arm's calibration (ur_calibration's calibration_correction), or ur5_default.yaml"/>
  <arg name="ur_driver" default="true" doc="start ur_robot_driver (ur_control.launch)"/>
  <arg name="gripper_driver" default="true" doc="start the gripper's Modbus RTU driver"/>
  <arg name="gripper_port" default="/dev/ttyUSB0" doc="the gripper's serial port"/>
  <arg name="ft_driver" default="true" doc="start the FT150's driver"/>
  <arg name="ft_port" default="/dev/ttyUSB1" doc="the FT150's serial port"/>
  <arg name="scale_port" default="/dev/ttyUSB2" doc="the glass scale's serial port"/>
  <arg name="scale_preset" default="and" doc="the scale's line format (scale_driver presets)"/>
  <arg name="camera_image" default="/camera/color/image_raw" doc="the camera's image topic"/>
  <arg name="camera_info" default="/camera/color/camera_info" doc="its camera_info topic"/>
  <arg name="trajectories" default="$(find tams_pour)/.cache/trajectories.bag"
       doc="the extracted motions"/>
  <arg name="controller" default="scaled_pos_joint_traj_controller"
       doc="the trajectory controller (the scaled one: the loop follows the speed slider)"/>
  <arg name="rviz" default="true" doc="show the cell in rviz"/>

  <include if="$(arg ur_driver)" file="$(find ur_robot_driver)/launch/ur_control.launch">
    <arg name="robot_ip" value="$(arg robot_ip)"/>
    <arg name="kinematics_config" value="$(arg kinematics_config)"/>
    <arg name="controller_config_file"
         value="$(find ur_robot_driver)/config/ur5_controllers.yaml"/>
    <arg name="use_tool_communication" value="false"/>
    <arg name="controllers"
         value="joint_state_controller $(arg controller) speed_scaling_state_controller"/>
  </include>
  <node if="$(arg gripper_driver)" pkg="robotiq_3f_gripper_control"
        type="Robotiq3FGripperRtuNode.py" name="robotiq_3f_gripper" args="$(arg gripper_port)"
        output="screen"/>
  <node pkg="tams_pour" type="robotiq_3f_adapter" name="robotiq_3f_adapter" output="screen">
    <param name="service" value="/gripper/control"/>
  </node>
  <node if="$(arg ft_driver)" pkg="robotiq_ft_sensor" type="rq_sensor" name="rq_sensor"
        output="screen">
    <param name="serial_id" value="$(arg ft_port)"/>
  </node>
  <node pkg="tams_pour" type="scale_driver" name="glass_scale" output="screen">
    <param name="port" value="$(arg scale_port)"/>
    <param name="preset" value="$(arg scale_preset)"/>
    <param name="output" value="/glass_scale/weight"/>
  </node>

  <!-- the cell's description on tf and the camera located by the table's tag (sim.launch
       without its simulated drivers) -->
  <include file="$(find tams_pour)/launch/sim.launch">
    <arg name="sim" value="false"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="rviz_config" value="$(find tams_pour)/rviz/pour.rviz"/>
    <arg name="controller" value="$(arg controller)"/>
    <arg name="required" value="false"/>
  </include>
  <param name="apriltag_localizer/image" value="$(arg camera_image)"/>
  <param name="apriltag_localizer/camera_info" value="$(arg camera_info)"/>

  <node pkg="tams_pour" type="trajectory_server" name="trajectory_server" output="screen">
    <param name="trajectories" value="$(arg trajectories)"/>
    <param name="action_ns" value="/$(arg controller)/follow_joint_trajectory"/>
    <param name="wrench_topic" value="/robotiq_ft_wrench"/>
    <param name="gripper_service" value="/gripper/control"/>
  </node>
</launch>
