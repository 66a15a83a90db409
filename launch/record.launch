<launch>
  <!-- Record one bag of a person pouring (thesis 5.3, listing 5.1; docs/recording_format.md):
         roslaunch tams_pour record.launch config:=3 person:=anna [root:=DIR] [camera:=true]
       into <root>/<config>/<person>/<n>.bag, n counted up, with the calibrations that
       calibrate glass and calibrate mouth wrote into <root> (or glass:=, offset:=). Ctrl-C
       (or rosservice call /record/stop) ends it. The lab's mocap driver (mocap_optitrack,
       vrpn_client_ros, ...) runs on its own and publishes the rigid body on mocap_topic. -->
  <arg name="config"/>                                  <!-- table 5.1: 1-9 -->
  <arg name="person"/>
  <arg name="root" default="$(env HOME)/tams_pour_recordings"/>
  <arg name="number" default="0"/>                      <!-- 0: the next free one -->
  <arg name="camera" default="false"/>
  <arg name="image_topic" default="/camera/image_raw"/>
  <arg name="glass" default="$(arg root)/glass.yaml"/>  <!-- calibrate glass's YAML -->
  <!-- the drivers: the mouth from the rigid body, the USB scale -->
  <arg name="drivers" default="true"/>
  <arg name="mocap_topic" default="/mocap/bottle/pose"/>
  <arg name="offset" default="$(arg root)/mouth.yaml"/> <!-- calibrate mouth's YAML -->
  <arg name="scale_port" default="/dev/ttyUSB0"/>
  <arg name="scale_preset" default="and"/>
  <arg name="scale_baud" default="9600"/>

  <!-- required: without the glass on /tf_static the bag cannot be extracted -->
  <node pkg="tams_pour" type="lab_frames" name="glass_frame" required="true">
    <param name="glass_calibration" value="$(arg glass)"/>
  </node>
  <group if="$(arg drivers)">
    <node pkg="tams_pour" type="mouth_publisher" name="mouth_publisher" required="true">
      <param name="input" value="$(arg mocap_topic)"/>
      <param name="offset" value="$(arg offset)"/>
    </node>
    <node pkg="tams_pour" type="scale_driver" name="scale_driver" required="true">
      <param name="port" value="$(arg scale_port)"/>
      <param name="preset" value="$(arg scale_preset)"/>
      <param name="baud" value="$(arg scale_baud)"/>
    </node>
  </group>
  <node pkg="tams_pour" type="record" name="record" output="screen" required="true">
    <param name="config" value="$(arg config)"/>
    <param name="person" type="str" value="$(arg person)"/>
    <param name="root" value="$(arg root)"/>
    <param name="number" value="$(arg number)"/>
    <param name="camera" value="$(arg camera)"/>
    <param name="image_topic" value="$(arg image_topic)"/>
  </node>
</launch>
