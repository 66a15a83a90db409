<launch>
  <!-- The cell and the trajectory server with the extracted motions: /pour, /pourHumanly,
       /gripperControl, /smooth and /showTrajectory in one node. sim:=false expects the real
       UR and gripper drivers at the same interfaces. -->
  <arg name="trajectories" default="$(find tams_pour)/.cache/trajectories.bag"/>
  <arg name="rviz" default="true"/>
  <arg name="sim" default="true"/>
  <arg name="kernels" default="20"/>
  <arg name="controller" default="scaled_pos_joint_traj_controller"/>
  <!-- the simulated plant's own physics (YAML mapping, see sim.launch): the controller and
       tune_pouring never read it -->
  <arg name="plant" default=""/>
  <!-- server:=false starts the cell alone (the server apart, as a real driver outlives it);
       required:=false lets any node die without ending the others (fault tests, a real lab
       that restarts one) -->
  <arg name="server" default="true"/>
  <!-- rack:=true: the bottles stand in the rack, the hand starts empty; /serve takes them -->
  <arg name="rack" default="false"/>
  <arg name="initial_fill" default="500"/>
  <arg name="required" default="true"/>
  <include file="$(find tams_pour)/launch/sim.launch">
    <arg name="sim" value="$(arg sim)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="rviz_config" value="$(find tams_pour)/rviz/pour.rviz"/>
    <arg name="controller" value="$(arg controller)"/>
    <arg name="plant" value="$(arg plant)"/>
    <arg name="required" value="$(arg required)"/>
    <arg name="rack" value="$(arg rack)"/>
    <arg name="initial_fill" value="$(arg initial_fill)"/>
  </include>
  <node if="$(arg server)" pkg="tams_pour" type="trajectory_server" name="trajectory_server"
        output="screen" required="$(arg required)">
    <param name="trajectories" value="$(arg trajectories)"/>
    <param name="action_ns" value="/$(arg controller)/follow_joint_trajectory"/>
    <param name="planner/kernels" value="$(arg kernels)"/>
    <param name="serve" value="$(arg rack)"/>
  </node>
</launch>
