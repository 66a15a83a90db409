<launch>
  <!-- The trajectory server with the extracted motions and rviz for analysing them.
       Select with the analyzer, e.g. configurations 1 to 3 within 0.5 m, coloured by direction
       (see the README). -->
  <arg name="trajectories" default="$(find tams_pour)/.cache/trajectories.bag"/>
  <arg name="rviz" default="true"/>
  <arg name="color_map" default="time"/>
  <node pkg="tams_pour" type="trajectory_server" name="trajectory_server" output="screen"
        required="true">
    <param name="trajectories" value="$(arg trajectories)"/>
    <param name="color_map" value="$(arg color_map)"/>
  </node>
  <!-- the glass frame of the recording lab, rviz's fixed frame (no tf warning) -->
  <node pkg="tams_pour" type="lab_frames" name="lab_frames"/>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz"
        args="-d $(find tams_pour)/rviz/analysis.rviz"/>
</launch>
