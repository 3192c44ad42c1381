<library path="lib/liburgr_nodelets">
  <class name="urgr/CameraNodelet" type="urgr_ros::CameraNodelet" base_class_type="nodelet::Nodelet">
    <description>Publishes frames from a V4L2 camera, a video file or an image folder (see docs/PARAMETERS.md).</description>
  </class>
  <class name="urgr/RecognizerNodelet" type="urgr_ros::RecognizerNodelet" base_class_type="nodelet::Nodelet">
    <description>Detects the user, restores the crop with HQ-Net and classifies the gesture (see docs/PARAMETERS.md).</description>
  </class>
</library>
