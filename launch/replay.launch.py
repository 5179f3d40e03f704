"""
Replay a scenario through the herald_sim nodes: sim_node, scenario_player, recorder.

    ros2 launch herald_sim replay.launch.py scenario:=accident1987 output:=bags/accident1987

sim_node starts paused with the scenario, the player plays that run (waiting for the
recorder when ``record`` is true) and the launch ends when the recorder has closed the
bag (``record:=false``: when the player ends), or when any of them fails.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent
from launch.conditions import IfCondition
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

ARGUMENTS = {
    'scenario': ('accident1987', 'scenario name (config/scenarios) or path to a scenario file'),
    'output': (['out/', LaunchConfiguration('scenario')],
               'bag directory to create (default out/SCENARIO; give one for a path)'),
    'record': ('true', 'record the run into the bag output'),
    'real_time_factor': ('1.0', 'sim seconds per wall second; 0 runs free'),
    'rate_hz': ('50.0', 'simulator ticks per sim second'),
    'compression': ('none', 'bag chunk compression: none or zstd'),
}


def _shutdown(reason: str) -> EmitEvent:
    return EmitEvent(event=Shutdown(reason=reason))


def _player_exited(event, context):
    """End the launch when the player failed, or ended with no recorder to wait for."""
    if event.returncode != 0:
        return [_shutdown(f'scenario_player exited with {event.returncode}')]
    if not IfCondition(LaunchConfiguration('record')).evaluate(context):
        return [_shutdown('the scenario is over')]
    return None


def generate_launch_description() -> LaunchDescription:
    """Return the three nodes and their arguments."""
    scenario = LaunchConfiguration('scenario')
    record = LaunchConfiguration('record')
    return LaunchDescription([
        *(DeclareLaunchArgument(name, default_value=default, description=text)
          for name, (default, text) in ARGUMENTS.items()),
        Node(package='herald_sim', executable='sim_node', output='screen',
             parameters=[{
                 'scenario': scenario, 'start_paused': True,
                 'real_time_factor': ParameterValue(LaunchConfiguration('real_time_factor'),
                                                    value_type=float),
                 'rate_hz': ParameterValue(LaunchConfiguration('rate_hz'), value_type=float)}],
             on_exit=_shutdown('sim_node exited')),
        Node(package='herald_sim', executable='recorder', output='screen',
             condition=IfCondition(record),
             parameters=[{'output': LaunchConfiguration('output'), 'scenario': scenario,
                          'compression': LaunchConfiguration('compression')}],
             on_exit=_shutdown('the recorder closed the bag')),
        Node(package='herald_sim', executable='scenario_player', output='screen',
             parameters=[{'scenario': scenario,
                          'wait_for_recorder': ParameterValue(record, value_type=bool)}],
             on_exit=_player_exited),
    ])
