"""
Hirano & Takashina (1980): heel coupling makes the turning radius fall with speed.

Hirano's finding, the base of Hua's model: with a fixed rudder angle, a ship whose
yaw derivatives change with heel (N'_beta up, N'_r down, N'_phi, MODEL.md §3.3)
turns on a tighter circle the faster she goes, because the outward heel grows with
speed; without that coupling the steady turning radius of the (Froude-independent)
MMG model is the same at every speed.  Here the ship is dry (no water, no ingress),
starts straight (drift 0) and has 20 deg starboard helm from t = 0; the radius
R = V / r is averaged over the last 20 s of a 300 s run, after the transient.

Coupling off means kappa_beta = kappa_r = 0 and N'_phi = 0; the heel itself still
occurs (and K_turn still acts).  The rudder force at delta != 0 exists with and
without the MMG inflow term, so both settings of ``rudder_inflow`` are checked.
"""

from herald_sim.config import load_scenario
from herald_sim.model.dynamics import PHI, R, U, V
from herald_sim.runtime.offline import run
import numpy as np
import pytest

pytestmark = pytest.mark.slow

SPEEDS_KN = (12.0, 16.0, 20.0)
T_END_S = 300.0
AVERAGE_S = 20.0
DT_S = 0.1
COUPLING_OFF = ('hull.kappa_beta_per_deg=0', 'hull.kappa_r_per_deg=0', 'hull.n_phi=0')

TURN_YAML = """\
# Steady-turn trial for the Hirano coupling test: dry deck, straight start, fixed helm.
name: hirano_turn
description: "Dry ship, 20 deg starboard helm from t = 0"
t_end_s: 60.0
stop_heel_deg: 50.0
initial:
  speed_kn: 18.0
  drift_deg: 0.0
  water_t: 0.0
ingress: []
timeline:
  - time_s: 0.0
    rudder_deg: 20.0
    label: "starboard helm"
"""


@pytest.fixture(scope='module')
def turns(tmp_path_factory):
    """Return {(rudder_inflow, coupling): [steady-turn figures per speed]}."""
    path = tmp_path_factory.mktemp('hirano') / 'turn.yaml'
    path.write_text(TURN_YAML)
    results = {}
    for inflow in (False, True):
        for coupling in (True, False):
            rows = []
            for speed in SPEEDS_KN:
                overrides = [f't_end_s={T_END_S}', f'initial.speed_kn={speed}',
                             f'options.rudder_inflow={str(inflow).lower()}']
                if not coupling:
                    overrides += list(COUPLING_OFF)
                scenario = load_scenario(str(path), overrides=overrides)
                assert scenario.ingress == ()
                assert scenario.initial.water_kg == 0.0
                traj = run(scenario, dt_s=DT_S)
                last = traj.time_s >= traj.time_s[-1] - AVERAGE_S
                rate = traj.states[last, R]
                rows.append({
                    'capsized': traj.capsized,
                    't_end_s': float(traj.time_s[-1]),
                    'radius_m': float(np.mean(
                        np.hypot(traj.states[last, U], traj.states[last, V]) / rate)),
                    'rate_change': float(np.ptp(rate) / abs(np.mean(rate))),
                    'rate_min': float(rate.min()),
                    'steady_heel_deg': float(np.degrees(np.mean(traj.states[last, PHI]))),
                    'max_heel_deg': float(np.degrees(np.max(np.abs(traj.states[:, PHI])))),
                    'rudder_deg': float(np.degrees(traj.column('delta')[-1])),
                })
            results[(inflow, coupling)] = rows
    return results


@pytest.mark.parametrize('inflow', [False, True], ids=['no-inflow', 'inflow'])
@pytest.mark.parametrize('coupling', [True, False], ids=['coupled', 'uncoupled'])
def test_steady_turn_reached(turns, inflow, coupling):
    """Each trial reaches a steady starboard turn, heeled outwards, far from capsize."""
    for row in turns[(inflow, coupling)]:
        assert not row['capsized']
        assert row['t_end_s'] == pytest.approx(T_END_S, abs=1e-6)
        assert row['rudder_deg'] == pytest.approx(20.0, abs=1e-6)
        assert row['rate_min'] > 0.0
        assert row['rate_change'] < 0.01
        # Outward heel (to port in a starboard turn, MODEL.md §1.2), well below 50 deg.
        assert row['steady_heel_deg'] < 0.0
        assert row['max_heel_deg'] < 20.0


@pytest.mark.parametrize('inflow', [False, True], ids=['no-inflow', 'inflow'])
def test_radius_falls_with_speed_when_coupled(turns, inflow):
    """With the heel coupling the steady radius falls as the approach speed rises."""
    radii = [row['radius_m'] for row in turns[(inflow, True)]]
    assert radii[0] > radii[1] > radii[2]
    assert radii[2] / radii[0] < 0.9
    # The heel, the cause of the effect, grows with speed.
    heels = [-row['steady_heel_deg'] for row in turns[(inflow, True)]]
    assert heels[0] < heels[1] < heels[2]


@pytest.mark.parametrize('inflow', [False, True], ids=['no-inflow', 'inflow'])
def test_radius_independent_of_speed_when_uncoupled(turns, inflow):
    """Without the coupling terms the steady radius changes by < 3 % across speeds."""
    radii = np.array([row['radius_m'] for row in turns[(inflow, False)]])
    assert (radii.max() - radii.min()) / radii.mean() < 0.03


@pytest.mark.parametrize('inflow', [False, True], ids=['no-inflow', 'inflow'])
def test_coupling_tightens_the_turn(turns, inflow):
    """At every speed the coupled ship turns tighter (Hirano §3.3: easier turning)."""
    for coupled, uncoupled in zip(turns[(inflow, True)], turns[(inflow, False)]):
        assert coupled['radius_m'] < uncoupled['radius_m']
