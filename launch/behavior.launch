<launch>
  <!-- The behaviour layer: urgr/gesture -> high_cmd + cmd_vel + behavior/state, and optionally the
       simulated Go1 (high_cmd/cmd_vel -> high_state, odom, TF odom -> base_link, go1_sim/marker).
       Included by urgr.launch and demo.launch. Arguments and parameters: docs/PARAMETERS.md.
       Motion stays disabled until `rosservice call /behavior/enable true` unless enable_on_start:=true. -->
  <arg name="behavior_config" default="$(find urgr)/config/behavior.yaml"/>
  <!-- Empty: take start_enabled / rate_hz from behavior_config. -->
  <arg name="enable_on_start" default=""/>
  <arg name="behavior_rate" default=""/>
  <arg name="simulate" default="false"/>
  <arg name="sim_command_timeout" default="0.25"/>

  <node pkg="urgr" type="behavior_node" name="behavior_node" output="screen" required="true">
    <param name="config_file" value="$(arg behavior_config)"/>
    <param if="$(eval arg('enable_on_start') != '')" name="start_enabled" type="bool" value="$(arg enable_on_start)"/>
    <param if="$(eval arg('behavior_rate') != '')" name="rate" type="double" value="$(arg behavior_rate)"/>
  </node>

  <node if="$(arg simulate)" pkg="urgr" type="go1_sim_node" name="go1_sim" output="screen">
    <param name="command_timeout" value="$(arg sim_command_timeout)"/>
  </node>
</launch>
