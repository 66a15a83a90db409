<launch>
  <!-- Extract the motions of the recordings in bag_folder and show them in rviz. -->
  <arg name="bag_folder" default="$(find tams_pour)/.cache/lab_seed1"/>
  <!-- its own output, not the .cache/trajectories.bag of the demo, pour.launch and
       analysis.launch (whose CSVs and extraction.json describe that set) -->
  <arg name="out_bag" default="$(find tams_pour)/.cache/extract_launch/trajectories.bag"/>
  <arg name="config" default="$(find tams_pour)/config/extractor.yaml"/>
  <arg name="rviz" default="true"/>
  <arg name="keep_alive" default="true"/>
  <node pkg="tams_pour" type="extractor" name="extractor" output="screen" required="true">
    <rosparam command="load" file="$(arg config)"/>
    <param name="bag_folder" value="$(arg bag_folder)"/>
    <param name="out_bag" value="$(arg out_bag)"/>
    <param name="csv_folder" value=""/>
    <param name="summary_json" value=""/>
    <param name="keep_alive" value="$(arg keep_alive)"/>
  </node>
  <!-- the glass frame of the recording lab, rviz's fixed frame (no tf warning) -->
  <node pkg="tams_pour" type="lab_frames" name="lab_frames"/>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz"
        args="-d $(find tams_pour)/rviz/extraction.rviz"/>
</launch>
