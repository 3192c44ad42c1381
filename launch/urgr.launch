<launch>
  <!-- On the robot: webcam -> recognizer -> behaviour -> Go1 high_cmd / cmd_vel.
       roslaunch urgr urgr.launch source:=/dev/video0 camera_info_url:=file:///...
       Runs the models that models/ ships (models/recognizer.json). Arguments: docs/PARAMETERS.md.
       Motion stays disabled until `rosservice call /behavior/enable true`. -->
  <arg name="source" default="0"/>
  <!-- A file or folder source only: frames per second, and subscribers to wait for before the first. -->
  <arg name="rate" default="30"/>
  <arg name="wait_for_subscribers" default="0"/>
  <arg name="camera_info_url" default=""/>
  <arg name="models_dir" default="$(find urgr)/models"/>
  <!-- "" = config/recognizer.yaml's user_policy. -->
  <arg name="user_policy" default=""/>
  <!-- A YAML file of urgr_node parameters loaded over config/recognizer.yaml. -->
  <arg name="recognizer_params" default=""/>
  <arg name="nodelets" default="true"/>
  <arg name="image_transport" default="raw"/>
  <arg name="behavior" default="true"/>
  <!-- "" = config/behavior.yaml's robot.adapter (go1); cmd_vel: a geometry_msgs/Twist base. -->
  <arg name="robot_adapter" default=""/>
  <arg name="rviz" default="false"/>
  <!-- Where the camera sits on the robot (base_link, metres): the Go1's front head camera by default. -->
  <arg name="camera_mount" default="[0.28, 0.0, 0.05]"/>

  <include file="$(find urgr)/launch/recognizer.launch">
    <arg name="source" value="$(arg source)"/>
    <arg name="rate" value="$(arg rate)"/>
    <arg name="wait_for_subscribers" value="$(arg wait_for_subscribers)"/>
    <arg name="camera_info_url" value="$(arg camera_info_url)"/>
    <arg name="models_dir" value="$(arg models_dir)"/>
    <arg name="user_policy" value="$(arg user_policy)"/>
    <arg name="recognizer_params" value="$(arg recognizer_params)"/>
    <arg name="nodelets" value="$(arg nodelets)"/>
    <arg name="image_transport" value="$(arg image_transport)"/>
    <arg name="exit_at_end" value="false"/>
  </include>
  <include if="$(arg behavior)" file="$(find urgr)/launch/behavior.launch">
    <arg name="robot_adapter" value="$(arg robot_adapter)"/>
  </include>
  <node pkg="urgr" type="markers_node.py" name="markers" output="screen">
    <rosparam param="camera_mount" subst_value="true">$(arg camera_mount)</rosparam>
  </node>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find urgr)/config/urgr.rviz"/>
</launch>
