<launch>
  <!-- Replays a rosbag through the recognizer on the bag's clock.
       roslaunch urgr offline.launch bag:=/path/to/run.bag [image_topic:=/camera/image_raw] [rate:=1]
       Arguments: docs/PARAMETERS.md. -->
  <arg name="bag"/>
  <arg name="rate" default="1.0"/>
  <arg name="image_topic" default="/camera/image_raw"/>
  <arg name="camera_info_topic" default="/camera/camera_info"/>
  <arg name="models_dir" default="$(find urgr)/models"/>
  <arg name="hand_stage" default="false"/>
  <arg name="image_transport" default="raw"/>
  <arg name="rviz" default="false"/>
  <!-- evaluate:=true: score urgr/gesture against the bag's urgr/GestureLabel (issue 7) -->
  <arg name="evaluate" default="false"/>
  <arg name="label_topic" default="/urgr/label"/>
  <arg name="report_dir" default="$(optenv PWD .)/urgr_live_report"/>
  <param name="use_sim_time" value="true"/>

  <node pkg="rosbag" type="play" name="player" args="--clock --delay=2 --rate=$(arg rate) $(arg bag)" required="true" output="screen">
    <remap from="$(arg image_topic)" to="camera/image_raw"/>
    <remap from="$(arg camera_info_topic)" to="camera/camera_info"/>
  </node>
  <node pkg="urgr" type="urgr_node" name="urgr" output="screen" required="true">
    <rosparam command="load" file="$(find urgr)/config/recognizer.yaml"/>
    <param name="detector_model" value="$(arg models_dir)/person_detector.onnx"/>
    <param name="hqnet_model" value="$(arg models_dir)/hqnet.onnx"/>
    <param name="classifier_model" value="$(eval '' if hand_stage else models_dir + '/gvit.onnx')"/>
    <param name="hand_locator_model" value="$(eval models_dir + '/hand_locator.onnx' if hand_stage else '')"/>
    <param name="hand_classifier_model" value="$(eval models_dir + '/hand_classifier.onnx' if hand_stage else '')"/>
    <param name="image_transport" value="$(arg image_transport)"/>
  </node>
  <node if="$(arg evaluate)" pkg="urgr" type="evaluator_node" name="evaluator" output="screen">
    <remap from="urgr/label" to="$(arg label_topic)"/>
    <param name="report_dir" value="$(arg report_dir)"/>
  </node>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find urgr)/config/urgr.rviz"/>
</launch>
