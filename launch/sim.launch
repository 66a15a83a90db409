<launch>
  <!-- The TAMS UR5 pouring cell. sim:=true: simulated arm and gripper behind the interfaces
       a real UR driver and gripper driver offer; sim:=false: the real drivers provide them. -->
  <arg name="sim" default="true"/>
  <arg name="rviz" default="true"/>
  <arg name="rviz_config" default="$(find tams_pour)/rviz/cell.rviz"/>
  <arg name="bottle_in_gripper" default="true"/>
  <!-- rack:=true: the bottles are the rack's (config/cell.yaml), standing in their slots, the
       hand empty (the bartender: /serve takes them) -->
  <arg name="rack" default="false"/>
  <!-- camera:=false: no camera and no tag localizer (a cell that locates nothing by it) -->
  <arg name="camera" default="true"/>
  <!-- the simulated liquid: g in the bottle at the start, and the plant's physics as a YAML
       mapping (e.g. "{discharge_coefficient: 0.5, scale_lag: 0.3}"; empty: nominal) -->
  <arg name="initial_fill" default="500"/>
  <arg name="plant" default=""/>
  <arg name="initial_positions" default="pour_default"/>
  <!-- false: a node that dies does not end the others (a driver restarted on its own) -->
  <arg name="required" default="true"/>
  <arg name="controller" default="scaled_pos_joint_traj_controller"/>
  <arg name="gripper_service" default="/gripper/control"/>
  <arg name="cell_config" default="$(find tams_pour)/config/cell.yaml"/>
  <arg name="bottles_config" default="$(find tams_pour)/config/bottles.yaml"/>

  <param name="robot_description"
         command="rosrun tams_pour cell_urdf --cell-config $(arg cell_config) --bottles-config $(arg bottles_config)"/>
  <param name="bottle_description"
         command="rosrun tams_pour cell_urdf --bottle --cell-config $(arg cell_config) --bottles-config $(arg bottles_config)"/>

  <node pkg="robot_state_publisher" type="robot_state_publisher" name="robot_state_publisher">
    <param name="publish_frequency" value="125"/>
  </node>

  <group if="$(arg sim)">
    <node pkg="tams_pour" type="sim_arm" name="sim_arm" output="screen" required="$(arg required)">
      <param name="action_ns" value="/$(arg controller)/follow_joint_trajectory"/>
      <rosparam param="initial_positions" subst_value="true">$(arg initial_positions)</rosparam>
      <param name="cell_config" value="$(arg cell_config)"/>
      <param name="bottles_config" value="$(arg bottles_config)"/>
    </node>
    <node pkg="tams_pour" type="sim_liquid" name="sim_liquid" output="screen" required="$(arg required)">
      <param name="initial_fill" value="$(arg initial_fill)"/>
      <param name="rack" value="$(arg rack)"/>
      <param name="cell_config" value="$(arg cell_config)"/>
      <param name="bottles_config" value="$(arg bottles_config)"/>
      <rosparam if="$(eval plant != '')" param="plant" subst_value="true">$(arg plant)</rosparam>
    </node>
    <node if="$(arg camera)" pkg="tams_pour" type="sim_camera" name="sim_camera" output="screen">
      <param name="cell_config" value="$(arg cell_config)"/>
      <param name="bottles_config" value="$(arg bottles_config)"/>
    </node>
    <node pkg="tams_pour" type="sim_gripper" name="sim_gripper" output="screen" required="$(arg required)">
      <param name="service" value="$(arg gripper_service)"/>
      <param name="start_grasped" value="$(arg bottle_in_gripper)"/>
      <param name="rack" value="$(arg rack)"/>
      <param name="cell_config" value="$(arg cell_config)"/>
      <param name="bottles_config" value="$(arg bottles_config)"/>
    </node>
  </group>

  <!-- the camera located by the table's AprilTag (the real camera's images, or the simulated) -->
  <node if="$(arg camera)" pkg="tams_pour" type="apriltag_localizer" name="apriltag_localizer" output="screen">
    <param name="cell_config" value="$(arg cell_config)"/>
    <param name="bottles_config" value="$(arg bottles_config)"/>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(arg rviz_config)"/>
</launch>
