<launch>
  <!-- The behaviour layer: urgr/gesture -> the robot's command (robot_adapter go1: high_cmd + cmd_vel;
       cmd_vel: cmd_vel only) + behavior/state, and optionally the simulated Go1 (high_cmd/cmd_vel ->
       high_state, odom, TF odom -> base_link, go1_sim/marker). Included by urgr.launch and demo.launch.
       behavior_config is loaded onto the parameter server in /behavior_node (rosparam get
       /behavior_node/rate_hz); the arguments below override single values. docs/PARAMETERS.md.
       Motion stays disabled until `rosservice call /behavior/enable true` unless start_enabled:=true. -->
  <arg name="behavior_config" default="$(find urgr)/config/behavior.yaml"/>
  <!-- Empty: the value of behavior_config. -->
  <arg name="start_enabled" default=""/>
  <arg name="rate_hz" default=""/>
  <arg name="robot_adapter" default=""/>
  <!-- Deprecated names of start_enabled and rate_hz, read for one release (the node warns). -->
  <arg name="enable_on_start" default=""/>
  <arg name="behavior_rate" default=""/>
  <arg name="simulate" default="false"/>
  <arg name="sim_command_timeout" default="0.25"/>

  <node pkg="urgr" type="behavior_node" name="behavior_node" output="screen" required="true">
    <rosparam command="load" file="$(arg behavior_config)"/>
    <param if="$(eval arg('start_enabled') != '')" name="start_enabled" type="bool" value="$(arg start_enabled)"/>
    <param if="$(eval arg('rate_hz') != '')" name="rate_hz" type="double" value="$(arg rate_hz)"/>
    <param if="$(eval arg('robot_adapter') != '')" name="robot/adapter" type="str" value="$(arg robot_adapter)"/>
    <param if="$(eval arg('enable_on_start') != '')" name="enable_on_start" type="bool" value="$(arg enable_on_start)"/>
    <param if="$(eval arg('behavior_rate') != '')" name="behavior_rate" type="double" value="$(arg behavior_rate)"/>
  </node>

  <node if="$(arg simulate)" pkg="urgr" type="go1_sim_node" name="go1_sim" output="screen">
    <param name="command_timeout" value="$(arg sim_command_timeout)"/>
  </node>
</launch>
