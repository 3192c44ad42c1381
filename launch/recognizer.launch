<launch>
  <!-- Camera + recognizer, as two nodes or (nodelets:=true) two nodelets in one manager so frames pass
       without a copy. Both variants read the same parameters, set once below in each component's
       namespace (/camera, /urgr). The recognizer runs what models_dir's manifest (recognizer.json)
       ships; a *_model argument replaces one stage's file (none: off). Included by urgr.launch,
       demo.launch and offline.launch; arguments in docs/PARAMETERS.md. -->
  <arg name="camera" default="true"/>
  <arg name="source" default="0"/>
  <arg name="loop" default="false"/>
  <arg name="rate" default="30"/>
  <arg name="exit_at_end" default="true"/>
  <arg name="camera_info_url" default=""/>
  <arg name="models_dir" default="$(find urgr)/models"/>
  <!-- "" = the manifest's file; a path = that file (must load); none = the stage off. -->
  <arg name="detector_model" default=""/>
  <arg name="hqnet_model" default=""/>
  <arg name="classifier_model" default=""/>
  <arg name="hand_locator_model" default=""/>
  <arg name="hand_classifier_model" default=""/>
  <arg name="pose_model" default=""/>
  <!-- "" = config/recognizer.yaml's value. -->
  <arg name="score_threshold" default=""/>
  <arg name="async_search" default=""/>
  <arg name="detect_every" default=""/>
  <arg name="follow_pose" default=""/>
  <arg name="tiles_per_frame_tracked" default=""/>
  <arg name="hand_mirror_read" default=""/>
  <arg name="hand_quick_read" default=""/>
  <arg name="user_policy" default=""/>
  <!-- A YAML file of urgr_node parameters loaded over config/recognizer.yaml (and under the args above). -->
  <arg name="recognizer_params" default=""/>
  <arg name="image_transport" default="raw"/>
  <arg name="nodelets" default="false"/>
  <arg name="camera_required" default="false"/>
  <arg name="wait_for_subscribers" default="0"/>

  <group if="$(arg camera)" ns="camera">
    <rosparam command="load" file="$(find urgr)/config/camera.yaml"/>
    <param name="source" value="$(arg source)"/>
    <param name="loop" value="$(arg loop)"/>
    <param name="rate" value="$(arg rate)"/>
    <param name="exit_at_end" value="$(arg exit_at_end)"/>
    <param name="camera_info_url" value="$(arg camera_info_url)"/>
    <param name="wait_for_subscribers" value="$(arg wait_for_subscribers)"/>
  </group>
  <group ns="urgr">
    <rosparam command="load" file="$(find urgr)/config/recognizer.yaml"/>
    <rosparam if="$(eval arg('recognizer_params') != '')" command="load" file="$(arg recognizer_params)"/>
    <param name="models_dir" value="$(arg models_dir)"/>
    <param if="$(eval arg('detector_model') != '')" name="detector_model" value="$(arg detector_model)"/>
    <param if="$(eval arg('hqnet_model') != '')" name="hqnet_model" value="$(arg hqnet_model)"/>
    <param if="$(eval arg('classifier_model') != '')" name="classifier_model" value="$(arg classifier_model)"/>
    <param if="$(eval arg('hand_locator_model') != '')" name="hand_locator_model" value="$(arg hand_locator_model)"/>
    <param if="$(eval arg('hand_classifier_model') != '')" name="hand_classifier_model" value="$(arg hand_classifier_model)"/>
    <param if="$(eval arg('pose_model') != '')" name="pose_model" value="$(arg pose_model)"/>
    <param if="$(eval arg('score_threshold') != '')" name="score_threshold" type="double" value="$(arg score_threshold)"/>
    <param if="$(eval arg('async_search') != '')" name="async_search" type="bool" value="$(arg async_search)"/>
    <param if="$(eval arg('detect_every') != '')" name="detect_every" type="int" value="$(arg detect_every)"/>
    <param if="$(eval arg('follow_pose') != '')" name="follow_pose" type="bool" value="$(arg follow_pose)"/>
    <param if="$(eval arg('tiles_per_frame_tracked') != '')" name="tiles_per_frame_tracked" type="int" value="$(arg tiles_per_frame_tracked)"/>
    <param if="$(eval arg('hand_mirror_read') != '')" name="hand_mirror_read" value="$(arg hand_mirror_read)"/>
    <param if="$(eval arg('hand_quick_read') != '')" name="hand_quick_read" type="bool" value="$(arg hand_quick_read)"/>
    <param if="$(eval arg('user_policy') != '')" name="user_policy" value="$(arg user_policy)"/>
    <param name="image_transport" value="$(arg image_transport)"/>
  </group>

  <group unless="$(arg nodelets)">
    <node if="$(arg camera)" pkg="urgr" type="camera_node" name="camera" output="screen" required="$(arg camera_required)"/>
    <node pkg="urgr" type="urgr_node" name="urgr" output="screen" required="true"/>
  </group>
  <group if="$(arg nodelets)">
    <node pkg="nodelet" type="nodelet" name="urgr_manager" args="manager" output="screen" required="true"/>
    <node if="$(arg camera)" pkg="nodelet" type="nodelet" name="camera" args="load urgr/CameraNodelet urgr_manager"
          output="screen" required="$(arg camera_required)"/>
    <node pkg="nodelet" type="nodelet" name="urgr" args="load urgr/RecognizerNodelet urgr_manager" output="screen"
          required="true"/>
  </group>
</launch>
