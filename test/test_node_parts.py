"""Parts of the nodes that need no ROS graph: exit codes, delivery checks, marker frames."""

from herald_sim.config import ConfigError, load_scenario
from herald_sim.ros.markers import ShipMarkers
from herald_sim.ros.node_main import EXIT_BAD_CONFIGURATION, NodeError, run_node
from herald_sim.ros.scenario_player import ScenarioPlayer
import pytest


def test_a_configuration_error_exits_2_and_a_programming_error_keeps_its_traceback():
    def bad_configuration(_stop):
        raise ConfigError('a file', 'a.key', 'expected a number')

    def programming_error(_stop):
        raise ValueError('a bug, not a bad file')

    assert run_node('test_node', bad_configuration, []) == EXIT_BAD_CONFIGURATION
    with pytest.raises(ValueError, match='a bug'):
        run_node('test_node', programming_error, [])


def test_the_player_fails_when_a_command_is_not_acknowledged():
    class Unanswered:
        def wait_for_all_acked(self, _timeout) -> bool:
            return False

    with pytest.raises(NodeError, match='rudder_cmd'):
        ScenarioPlayer._delivered(None, Unanswered(), 'rudder_cmd')


def test_markers_use_the_configured_frames():
    markers = ShipMarkers(load_scenario('run02').config, odom_frame='world',
                          base_frame='hull', footprint_frame='flat')
    frames = {(m.ns, m.header.frame_id)
              for m in markers.array.markers + markers.scene_array.markers}
    assert frames == {('deck water', 'hull'), ('status', 'flat'), ('ship', 'hull'),
                      ('sea', 'flat'), ('sea grid', 'world'), ('track', 'world')}
