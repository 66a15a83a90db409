<launch>
  <!-- The web page (thesis 6.9) on http://localhost:8000 and the rosbridge v2 server on
       ws://localhost:9090 (bridge.launch) over the pourer (pour.launch); the arguments of both
       are passed on. -->
  <arg name="trajectories" default="$(find tams_pour)/.cache/trajectories.bag"/>
  <arg name="rviz" default="true"/>
  <arg name="sim" default="true"/>
  <arg name="kernels" default="20"/>
  <arg name="controller" default="scaled_pos_joint_traj_controller"/>
  <arg name="bridge" default="true"/>
  <arg name="address" default="127.0.0.1"/>
  <arg name="port" default="9090"/>
  <arg name="page_port" default="8000"/>
  <arg name="topics_glob" default=""/>
  <arg name="services_glob" default=""/>
  <arg name="params_glob" default=""/>
  <include file="$(find tams_pour)/launch/pour.launch">
    <arg name="trajectories" value="$(arg trajectories)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="sim" value="$(arg sim)"/>
    <arg name="kernels" value="$(arg kernels)"/>
    <arg name="controller" value="$(arg controller)"/>
  </include>
  <include file="$(find tams_pour)/launch/bridge.launch">
    <arg name="bridge" value="$(arg bridge)"/>
    <arg name="address" value="$(arg address)"/>
    <arg name="port" value="$(arg port)"/>
    <arg name="page_port" value="$(arg page_port)"/>
    <arg name="topics_glob" value="$(arg topics_glob)"/>
    <arg name="services_glob" value="$(arg services_glob)"/>
    <arg name="params_glob" value="$(arg params_glob)"/>
  </include>
</launch>
