<launch>
  <!-- rviz with config/urgr.rviz on a live annotated photo, for test/tools/rviz_screenshot.sh. -->
  <arg name="eval_models"/>
  <arg name="image" default="/usr/lib/python3/dist-packages/skimage/data/astronaut.png"/>
  <node pkg="urgr" type="urgr_node" name="urgr" required="true">
    <param name="detector_model" value="$(find urgr)/models/person_detector.onnx"/>
    <param name="hqnet_model" value=""/>
    <param name="classifier_model" value="$(arg eval_models)/colour_classifier.onnx"/>
  </node>
  <node pkg="urgr" type="publish_photo.py" name="publish_photo" required="true">
    <param name="image" value="$(arg image)"/>
  </node>
  <node pkg="urgr" type="markers_node.py" name="urgr_markers">
    <rosparam param="camera_mount">[0.3, 0.0, 0.5]</rosparam>
  </node>
  <node pkg="tf2_ros" type="static_transform_publisher" name="odom_to_base" args="0 0 0 0 0 0 odom base_link"/>
  <node pkg="rviz" type="rviz" name="rviz" args="-d $(find urgr)/config/urgr.rviz" required="true"/>
</launch>
