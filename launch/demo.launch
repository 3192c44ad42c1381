<launch>
  <!-- The embedded default (make demo): a clip through the whole graph and the simulated Go1, with a
       monitor printing each recognized gesture and robot command and a summary at the end.
       roslaunch urgr demo.launch [source:=clip] [rviz:=true]. Arguments: docs/PARAMETERS.md. -->
  <arg name="source" default="/usr/share/doc/opencv-doc/examples/data/vtest.avi"/>
  <arg name="labels" default=""/>
  <arg name="rate" default="10"/>
  <arg name="models_dir" default="$(find urgr)/models"/>
  <!-- "" = the manifest's file (models_dir/recognizer.json); a path = that file; none = the stage off. -->
  <arg name="detector_model" default=""/>
  <arg name="hqnet_model" default=""/>
  <arg name="classifier_model" default=""/>
  <arg name="hand_locator_model" default=""/>
  <arg name="hand_classifier_model" default=""/>
  <arg name="pose_model" default=""/>
  <arg name="behavior" default="true"/>
  <arg name="rviz" default="false"/>
  <!-- Where the camera sits on the robot (base_link, metres): the Go1's front head camera by default. -->
  <arg name="camera_mount" default="[0.28, 0.0, 0.05]"/>

  <include file="$(find urgr)/launch/recognizer.launch">
    <arg name="source" value="$(arg source)"/>
    <arg name="rate" value="$(arg rate)"/>
    <arg name="models_dir" value="$(arg models_dir)"/>
    <arg name="detector_model" value="$(arg detector_model)"/>
    <arg name="hqnet_model" value="$(arg hqnet_model)"/>
    <arg name="classifier_model" value="$(arg classifier_model)"/>
    <arg name="hand_locator_model" value="$(arg hand_locator_model)"/>
    <arg name="hand_classifier_model" value="$(arg hand_classifier_model)"/>
    <arg name="pose_model" value="$(arg pose_model)"/>
    <arg name="camera_required" value="true"/>
  </include>
  <group if="$(arg behavior)">
    <include file="$(find urgr)/launch/behavior.launch">
      <arg name="simulate" value="true"/>
      <arg name="start_enabled" value="true"/>
    </include>
  </group>
  <node pkg="urgr" type="demo_monitor.py" name="demo_monitor" output="screen">
    <param name="labels" value="$(arg labels)"/>
  </node>
  <node pkg="urgr" type="markers_node.py" name="markers" output="screen">
    <rosparam param="camera_mount" subst_value="true">$(arg camera_mount)</rosparam>
  </node>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find urgr)/config/urgr.rviz"/>
</launch>
