<!--
  replay.launch.py in the XML front end (same nodes, arguments and parameters):
    ros2 launch herald_sim replay.launch.xml scenario:=accident1987 output:=bags/accident1987
  The launch ends when the recorder has closed the bag (record:=false: when the player
  ends) or when sim_node exits.  XML cannot test an exit code: if the player fails while
  recording, stop the launch with Ctrl-C (the recorder closes its bag).
-->
<launch>
  <arg name="scenario" default="accident1987"
       description="scenario name (config/scenarios) or path to a scenario file"/>
  <arg name="output" default="out/$(var scenario)"
       description="bag directory to create (default out/SCENARIO; give one for a path)"/>
  <arg name="record" default="true" description="record the run into the bag output"/>
  <arg name="real_time_factor" default="1.0" description="sim seconds per wall second; 0 runs free"/>
  <arg name="rate_hz" default="50.0" description="simulator ticks per sim second"/>
  <arg name="compression" default="none" description="bag chunk compression: none or zstd"/>

  <node pkg="herald_sim" exec="sim_node" output="screen" on_exit="shutdown">
    <param name="scenario" value="$(var scenario)"/>
    <param name="start_paused" value="true"/>
    <param name="real_time_factor" value="$(var real_time_factor)"/>
    <param name="rate_hz" value="$(var rate_hz)"/>
  </node>
  <node pkg="herald_sim" exec="recorder" output="screen" on_exit="shutdown" if="$(var record)">
    <param name="output" value="$(var output)"/>
    <param name="scenario" value="$(var scenario)"/>
    <param name="compression" value="$(var compression)"/>
  </node>
  <node pkg="herald_sim" exec="scenario_player" output="screen" if="$(var record)">
    <param name="scenario" value="$(var scenario)"/>
    <param name="wait_for_recorder" value="true"/>
  </node>
  <node pkg="herald_sim" exec="scenario_player" output="screen" on_exit="shutdown"
        unless="$(var record)">
    <param name="scenario" value="$(var scenario)"/>
    <param name="wait_for_recorder" value="false"/>
  </node>
</launch>
