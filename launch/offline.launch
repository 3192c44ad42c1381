<launch>
  <!-- Replays a rosbag through the recognizer (the shipped models, as recognizer.launch) on the bag's
       clock. roslaunch urgr offline.launch bag:=/path/to/run.bag [image_topic:=/camera/image_raw] [rate:=1]
       evaluate:=true scores urgr/gesture against the bag's urgr/GestureLabel. Arguments: docs/PARAMETERS.md. -->
  <arg name="bag"/>
  <arg name="rate" default="1.0"/>
  <arg name="image_topic" default="/camera/image_raw"/>
  <arg name="camera_info_topic" default="/camera/camera_info"/>
  <arg name="models_dir" default="$(find urgr)/models"/>
  <arg name="detector_model" default=""/>
  <arg name="hqnet_model" default=""/>
  <arg name="classifier_model" default=""/>
  <arg name="hand_locator_model" default=""/>
  <arg name="hand_classifier_model" default=""/>
  <arg name="pose_model" default=""/>
  <!-- A YAML file of urgr_node parameters loaded over config/recognizer.yaml. -->
  <arg name="recognizer_params" default=""/>
  <arg name="image_transport" default="raw"/>
  <arg name="rviz" default="false"/>
  <arg name="evaluate" default="false"/>
  <arg name="label_topic" default="/urgr/label"/>
  <arg name="report_dir" default="$(optenv PWD .)/urgr_live_report"/>
  <!-- The player ends the launch when the bag ends (required), after the last frame's gesture. -->
  <arg name="player_delay" default="2"/>
  <param name="use_sim_time" value="true"/>

  <node pkg="rosbag" type="play" name="player" args="--clock --delay=$(arg player_delay) --rate=$(arg rate) $(arg bag)"
        required="true" output="screen">
    <remap from="$(arg image_topic)" to="camera/image_raw"/>
    <remap from="$(arg camera_info_topic)" to="camera/camera_info"/>
  </node>
  <include file="$(find urgr)/launch/recognizer.launch">
    <arg name="camera" value="false"/>
    <arg name="models_dir" value="$(arg models_dir)"/>
    <arg name="detector_model" value="$(arg detector_model)"/>
    <arg name="hqnet_model" value="$(arg hqnet_model)"/>
    <arg name="classifier_model" value="$(arg classifier_model)"/>
    <arg name="hand_locator_model" value="$(arg hand_locator_model)"/>
    <arg name="hand_classifier_model" value="$(arg hand_classifier_model)"/>
    <arg name="pose_model" value="$(arg pose_model)"/>
    <arg name="recognizer_params" value="$(arg recognizer_params)"/>
    <arg name="image_transport" value="$(arg image_transport)"/>
  </include>
  <node if="$(arg evaluate)" pkg="urgr" type="evaluator_node" name="evaluator" output="screen">
    <remap from="urgr/label" to="$(arg label_topic)"/>
    <param name="report_dir" value="$(arg report_dir)"/>
  </node>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find urgr)/config/urgr.rviz"/>
</launch>
