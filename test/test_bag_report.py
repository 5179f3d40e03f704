"""``herald-sim report`` on a bag: the summary read back from the bag equals the run's."""

from herald_sim.cli import main
from herald_sim.config import load_scenario
from herald_sim.model.trajectory import run, summary
import pytest


def test_report_of_a_bag_has_the_offline_summary(tmp_path):
    """A bag written by 'herald-sim run --bag' reports the same figures as the run itself."""
    bag = tmp_path / 'bag'
    assert main(['run', 'run02', '--out', str(tmp_path / 'run'), '--dt', '0.02',
                 '--bag', str(bag)]) == 0
    assert main(['report', str(bag)]) == 0
    report = (bag / 'report.md').read_text()
    assert (bag / 'report_figure.png').stat().st_size > 0
    assert 'Drawn from the bag' in report
    from herald_sim.bag_series import BagRun
    recorded = BagRun(bag).summary()
    expected = summary(run(load_scenario('run02'), dt_s=0.02))
    assert recorded['capsized'] is expected['capsized'] is True
    assert recorded['time_to_capsize_s'] == pytest.approx(expected['time_to_capsize_s'],
                                                          abs=1e-9)
    assert recorded['ingress_stop_s'] == pytest.approx(expected['ingress_stop_s'], abs=1e-9)
    for key, value in expected['final'].items():
        assert recorded['final'][key] == pytest.approx(value, rel=1e-9, abs=1e-9), key
    assert recorded['heel_pause'] == pytest.approx(expected['heel_pause'])
    assert recorded['options'] == expected['options']
    assert f"{expected['final']['turned_deg']:.1f}" in report
