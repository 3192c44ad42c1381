<launch>
  <!-- Camera + recognizer, as two nodes or (nodelets:=true) two nodelets in one process so frames
       pass without a copy. Included by urgr.launch, demo.launch; arguments in docs/PARAMETERS.md. -->
  <arg name="source" default="0"/>
  <arg name="loop" default="false"/>
  <arg name="rate" default="30"/>
  <arg name="exit_at_end" default="true"/>
  <arg name="camera_info_url" default=""/>
  <arg name="models_dir" default="$(find urgr)/models"/>
  <arg name="detector_model" default="$(arg models_dir)/person_detector.onnx"/>
  <arg name="hqnet_model" default="$(arg models_dir)/hqnet.onnx"/>
  <!-- hand_stage:=true: the two-stage gesture classifier (hand locator + hand classifier) instead of GViT. -->
  <arg name="hand_stage" default="false"/>
  <arg name="classifier_model" default="$(eval '' if hand_stage else models_dir + '/gvit.onnx')"/>
  <arg name="hand_locator_model" default="$(eval models_dir + '/hand_locator.onnx' if hand_stage else '')"/>
  <arg name="hand_classifier_model" default="$(eval models_dir + '/hand_classifier.onnx' if hand_stage else '')"/>
  <arg name="score_threshold" default="0.35"/>
  <!-- When the person search runs (issue 8); "" = config/recognizer.yaml's value. -->
  <arg name="async_search" default=""/>
  <arg name="detect_every" default=""/>
  <arg name="tiles_per_frame_tracked" default=""/>
  <!-- How the hand stage reads its locator: model | on | off; "" = config/recognizer.yaml's value. -->
  <arg name="hand_mirror_read" default=""/>
  <!-- Who is the user among several people: highest_score | largest_box | gesturing (needs a gesture
       classifier, e.g. hand_stage:=true; models/README.md 'The user among several people'); "" = config/recognizer.yaml's value. -->
  <arg name="user_policy" default=""/>
  <arg name="image_transport" default="raw"/>
  <arg name="nodelets" default="false"/>
  <arg name="camera_required" default="false"/>
  <arg name="wait_for_subscribers" default="0"/>

  <group unless="$(arg nodelets)">
    <node pkg="urgr" type="camera_node" name="camera" output="screen" required="$(arg camera_required)">
      <rosparam command="load" file="$(find urgr)/config/camera.yaml"/>
      <param name="source" value="$(arg source)"/>
      <param name="loop" value="$(arg loop)"/>
      <param name="rate" value="$(arg rate)"/>
      <param name="exit_at_end" value="$(arg exit_at_end)"/>
      <param name="camera_info_url" value="$(arg camera_info_url)"/>
      <param name="wait_for_subscribers" value="$(arg wait_for_subscribers)"/>
    </node>
    <node pkg="urgr" type="urgr_node" name="urgr" output="screen" required="true">
      <rosparam command="load" file="$(find urgr)/config/recognizer.yaml"/>
      <param name="detector_model" value="$(arg detector_model)"/>
      <param name="hqnet_model" value="$(arg hqnet_model)"/>
      <param name="classifier_model" value="$(arg classifier_model)"/>
      <param name="hand_locator_model" value="$(arg hand_locator_model)"/>
      <param name="hand_classifier_model" value="$(arg hand_classifier_model)"/>
      <param name="score_threshold" value="$(arg score_threshold)"/>
      <param if="$(eval arg('async_search') != '')" name="async_search" type="bool" value="$(arg async_search)"/>
      <param if="$(eval arg('detect_every') != '')" name="detect_every" type="int" value="$(arg detect_every)"/>
      <param if="$(eval arg('tiles_per_frame_tracked') != '')" name="tiles_per_frame_tracked" type="int" value="$(arg tiles_per_frame_tracked)"/>
      <param if="$(eval arg('hand_mirror_read') != '')" name="hand_mirror_read" value="$(arg hand_mirror_read)"/>
      <param if="$(eval arg('user_policy') != '')" name="user_policy" value="$(arg user_policy)"/>
      <param name="image_transport" value="$(arg image_transport)"/>
    </node>
  </group>

  <group if="$(arg nodelets)">
    <node pkg="nodelet" type="nodelet" name="urgr_manager" args="manager" output="screen" required="true"/>
    <node pkg="nodelet" type="nodelet" name="camera" args="load urgr/CameraNodelet urgr_manager" output="screen">
      <rosparam command="load" file="$(find urgr)/config/camera.yaml"/>
      <param name="source" value="$(arg source)"/>
      <param name="loop" value="$(arg loop)"/>
      <param name="rate" value="$(arg rate)"/>
      <param name="camera_info_url" value="$(arg camera_info_url)"/>
      <param name="wait_for_subscribers" value="$(arg wait_for_subscribers)"/>
    </node>
    <node pkg="nodelet" type="nodelet" name="urgr" args="load urgr/RecognizerNodelet urgr_manager" output="screen">
      <rosparam command="load" file="$(find urgr)/config/recognizer.yaml"/>
      <param name="detector_model" value="$(arg detector_model)"/>
      <param name="hqnet_model" value="$(arg hqnet_model)"/>
      <param name="classifier_model" value="$(arg classifier_model)"/>
      <param name="hand_locator_model" value="$(arg hand_locator_model)"/>
      <param name="hand_classifier_model" value="$(arg hand_classifier_model)"/>
      <param name="score_threshold" value="$(arg score_threshold)"/>
      <param if="$(eval arg('async_search') != '')" name="async_search" type="bool" value="$(arg async_search)"/>
      <param if="$(eval arg('detect_every') != '')" name="detect_every" type="int" value="$(arg detect_every)"/>
      <param if="$(eval arg('tiles_per_frame_tracked') != '')" name="tiles_per_frame_tracked" type="int" value="$(arg tiles_per_frame_tracked)"/>
      <param if="$(eval arg('hand_mirror_read') != '')" name="hand_mirror_read" value="$(arg hand_mirror_read)"/>
      <param if="$(eval arg('user_policy') != '')" name="user_policy" value="$(arg user_policy)"/>
      <param name="image_transport" value="$(arg image_transport)"/>
    </node>
  </group>
</launch>
