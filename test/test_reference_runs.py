"""
Calibration runs 1, 2 and 4 against MODEL.md §9 and against Hua (1996).

Two sets of figures are checked, both with the §8 defaults, fixed-step RK4 at
dt = 0.05 s and the stop at |heel| = 50 deg:

* the founders' reference reading of MODEL.md §9 (the same equations must give the
  same numbers), in the bands of §9: t(50 deg) +-1 s, water +-5 t, r +-0.1 deg/s,
  drift +-1 deg, turned +-3 deg, speeds +-0.3 kn, the Run 1 statics +-0.3 deg;
* the paper's printed final conditions (MODEL.md §6.2) within the tolerances of §9.

All figures are typed in from MODEL.md; none is taken from the code under test.
Heel is reported, as in the paper, as a magnitude to port (-phi).
"""

import math

from herald_sim.analysis.series import RunSeries
from herald_sim.analysis.summary import summarise
from herald_sim.config import load_scenario
from herald_sim.model.deck_water import DeckWater
from herald_sim.model.dynamics import MW, P, PHI, PSI, R, U, V
from herald_sim.model.hydrostatics import gz_m
from herald_sim.model.units import TONNE_KG
from herald_sim.runtime.offline import run
import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

DT_S = 0.05
KNOT_M_S = 1852.0 / 3600.0

# MODEL.md §9 table: the reference reading (RK4, dt = 0.05 s).
REFERENCE = {
    'run01': {'capsized': False, 't50_s': None, 'speed_kn': 18.0, 'surge_kn': 18.0,
              'turned_deg': 0.0, 'r_deg_s': 0.0, 'drift_deg': 0.0, 'water_t': 600.0,
              'ingress_stop_s': 20.0},
    'run02': {'capsized': True, 't50_s': 39.1, 'speed_kn': 12.6, 'surge_kn': 11.8,
              'turned_deg': 80.5, 'r_deg_s': 3.79, 'drift_deg': 20.5, 'water_t': 415.0,
              'ingress_stop_s': 26.9},
    'run04': {'capsized': False, 't50_s': None, 'speed_kn': 8.1, 'surge_kn': 7.3,
              'turned_deg': 121.5, 'r_deg_s': 2.39, 'drift_deg': 25.7, 'water_t': 448.0,
              'ingress_stop_s': 31.1},
}

# MODEL.md §9 Run 2 time history: t, V kn, drift, r deg/s, heel, turned, water t,
# K' water, K' turning (equivalent heel K / (W GM), deg, to port positive).
RUN2_HISTORY = (
    (8.0, 17.9, 3.8, 0.78, 18.3, 2.9, 264.0, 10.4, 4.5),
    (16.0, 17.5, 5.7, 1.66, 16.9, 13.2, 328.0, 12.7, 7.3),
    (24.0, 16.7, 9.1, 2.64, 27.8, 29.8, 392.0, 15.2, 11.7),
    (32.0, 14.9, 14.6, 3.47, 34.2, 54.7, 415.0, 15.6, 15.3),
)

_CACHE = {}


def run_default(name):
    """Return (trajectory, summary) of a paper run with the defaults, run once."""
    if name not in _CACHE:
        traj = run(load_scenario(name), dt_s=DT_S)
        _CACHE[name] = (traj, summarise(RunSeries.from_trajectory(traj)))
    return _CACHE[name]


def heel_deg(traj):
    """Return the heel history as a magnitude to port, in degrees."""
    return -np.degrees(traj.states[:, PHI])


def static_capacity_t(config):
    """
    Return the largest water mass (t) with a static equilibrium, from K_w and W GZ.

    Tangency of the water heeling moment and the restoring moment: the mass at which
    min over heel of [|K_w(m, phi)| - W GZ(phi)] is zero (MODEL.md §3.6).
    """
    water = DeckWater.from_config(config)
    ship = config.ship

    def margin(heel, mass):
        return -water.moment_n_m(mass, -heel) - ship.weight_n * gz_m(
            heel, ship.gm_m, config.options.gz_curve)

    def min_margin(mass_t):
        grid = np.radians(np.arange(3.0, 56.0, 0.25))
        values = [margin(a, mass_t * TONNE_KG) for a in grid]
        i = int(np.argmin(values))
        best = minimize_scalar(margin, bounds=(grid[max(i - 1, 0)], grid[i + 1]),
                               args=(mass_t * TONNE_KG,), method='bounded',
                               options={'xatol': 1e-10})
        return best.fun

    return brentq(min_margin, 500.0, 1500.0, xtol=1e-3)


@pytest.mark.parametrize('name', sorted(REFERENCE))
def test_reference_final_conditions(name):
    """The final conditions of Runs 1, 2 and 4 are those of the §9 reference reading."""
    ref = REFERENCE[name]
    _, result = run_default(name)
    final = result['final']
    assert result['capsized'] is ref['capsized']
    if ref['t50_s'] is None:
        assert result['time_to_capsize_s'] is None
        assert result['t_end_s'] == pytest.approx(60.0, abs=1e-6)
    else:
        assert result['time_to_capsize_s'] == pytest.approx(ref['t50_s'], abs=1.0)
        assert final['heel_deg'] == pytest.approx(50.0, abs=1e-9)
    assert final['speed_kn'] == pytest.approx(ref['speed_kn'], abs=0.3)
    assert final['surge_speed_kn'] == pytest.approx(ref['surge_kn'], abs=0.3)
    assert final['turned_deg'] == pytest.approx(ref['turned_deg'], abs=3.0)
    assert final['turning_rate_deg_s'] == pytest.approx(ref['r_deg_s'], abs=0.1)
    assert final['drift_deg'] == pytest.approx(ref['drift_deg'], abs=1.0)
    assert final['water_t'] == pytest.approx(ref['water_t'], abs=5.0)
    assert result['ingress_stop_s'] == pytest.approx(ref['ingress_stop_s'], abs=0.2)


@pytest.mark.parametrize('row', RUN2_HISTORY, ids=lambda row: f't{row[0]:.0f}')
def test_run2_time_history(row):
    """Run 2 follows the §9 time-history table at t = 8, 16, 24 and 32 s."""
    t_s, speed_kn, drift, r_deg_s, heel, turned, water_t, kw_deg, kturn_deg = row
    traj, _ = run_default('run02')
    i = int(np.argmin(np.abs(traj.time_s - t_s)))
    assert traj.time_s[i] == pytest.approx(t_s, abs=1e-6)
    state = traj.states[i]
    ship = traj.scenario.config.ship
    w_gm = ship.weight_n * ship.gm_m
    # The table prints one decimal (r two): bands of a few units of the last digit.
    assert math.hypot(state[U], state[V]) / KNOT_M_S == pytest.approx(speed_kn, abs=0.2)
    assert math.degrees(math.atan2(-state[V], state[U])) == pytest.approx(drift, abs=0.3)
    assert math.degrees(state[R]) == pytest.approx(r_deg_s, abs=0.05)
    assert -math.degrees(state[PHI]) == pytest.approx(heel, abs=0.5)
    assert math.degrees(state[PSI]) == pytest.approx(turned, abs=1.0)
    assert state[MW] / TONNE_KG == pytest.approx(water_t, abs=1.0)
    assert -math.degrees(traj.column('roll_water')[i] / w_gm) == pytest.approx(kw_deg, abs=0.3)
    assert -math.degrees(traj.column('roll_turning')[i] / w_gm) == pytest.approx(
        kturn_deg, abs=0.3)


def test_run2_initial_turning_moment():
    """Run 2 starts upright with K' water 0 and K' turning 3.0 deg (§9 table, t = 0)."""
    traj, _ = run_default('run02')
    ship = traj.scenario.config.ship
    w_gm = ship.weight_n * ship.gm_m
    assert traj.column('roll_water')[0] == 0.0
    assert -math.degrees(traj.column('roll_turning')[0] / w_gm) == pytest.approx(3.0, abs=0.1)


def test_run2_heel_pause():
    """Run 2 pauses in its heeling at 18-20 deg for about 7 s before capsizing (§9)."""
    traj, result = run_default('run02')
    heel = heel_deg(traj)
    pause = result['heel_pause']
    assert pause is not None
    # MODEL.md §9: "at 18-20 deg for about 7 s" (half a degree and 1.5 s of reading).
    assert 17.5 <= pause['angle_deg'] <= 20.5
    assert pause['duration_s'] == pytest.approx(7.0, abs=1.5)
    # Over the reported interval the trajectory itself stays above 10 deg within a
    # 3 deg band, and the capsize comes after it.
    inside = ((traj.time_s >= pause['start_s'] - 1e-9)
              & (traj.time_s <= pause['start_s'] + pause['duration_s'] + 1e-9))
    assert heel[inside].min() >= 10.0 and np.ptp(heel[inside]) <= 3.0
    assert pause['start_s'] + pause['duration_s'] < result['time_to_capsize_s']


def test_run1_heel_history():
    """Run 1 passes 20 deg at 16.4 s, overshoots to 24.1 deg at 25 s and settles at 23.0."""
    traj, result = run_default('run01')
    heel = heel_deg(traj)
    first = int(np.argmax(heel >= 20.0))
    assert first > 0
    # Linear interpolation of the crossing between the two samples around it.
    t20 = np.interp(20.0, heel[first - 1:first + 1], traj.time_s[first - 1:first + 1])
    assert t20 == pytest.approx(16.4, abs=0.1)
    peak = int(np.argmax(heel))
    assert heel[peak] == pytest.approx(24.1, abs=0.3)
    assert traj.time_s[peak] == pytest.approx(25.0, abs=1.0)
    assert result['max_heel_deg'] == pytest.approx(24.1, abs=0.3)
    assert result['final']['heel_deg'] == pytest.approx(23.0, abs=0.3)
    assert np.degrees(np.abs(traj.states[:, P])).max() == pytest.approx(2.5, abs=0.1)
    # Turning is frozen (MODEL.md §6.1): nothing but roll and ingress moves.
    assert np.ptp(traj.states[:, R]) == 0.0
    assert np.ptp(traj.states[:, PSI]) == 0.0


def test_run4_heel_history():
    """Run 4 heels to 32.6 deg at 44 s and falls back to 25 deg at 60 s (§9)."""
    traj, result = run_default('run04')
    heel = heel_deg(traj)
    peak = int(np.argmax(heel))
    assert heel[peak] == pytest.approx(32.6, abs=0.5)
    assert traj.time_s[peak] == pytest.approx(44.0, abs=1.0)
    assert result['final']['heel_deg'] == pytest.approx(25.0, abs=0.5)


def test_paper_run1():
    """Hua Run 1: about 23 deg steady heel with 600 t; about 750 t carried statically."""
    traj, result = run_default('run01')
    assert not result['capsized']
    assert result['final']['water_t'] == pytest.approx(600.0, abs=1.0)
    # Steady heel: the mean over the last 10 s, once the roll has damped out.
    last = traj.time_s >= traj.time_s[-1] - 10.0
    assert heel_deg(traj)[last].mean() == pytest.approx(23.0, abs=1.0)
    capacity = static_capacity_t(traj.scenario.config)
    assert 750.0 <= capacity <= 800.0


def test_paper_run2():
    """Hua Run 2 capsizes with 416 +- 10 t of water and r = 3.53 +- 0.5 deg/s."""
    _, result = run_default('run02')
    assert result['capsized']
    assert result['final']['water_t'] == pytest.approx(416.0, abs=10.0)
    assert result['final']['turning_rate_deg_s'] == pytest.approx(3.53, abs=0.5)


def test_paper_run4():
    """Hua Run 4 survives 60 s with 448 +- 10 t of water and r = 2.34 +- 0.4 deg/s."""
    _, result = run_default('run04')
    assert not result['capsized']
    assert result['t_end_s'] == pytest.approx(60.0, abs=1e-6)
    assert result['max_heel_deg'] < 50.0
    assert result['final']['water_t'] == pytest.approx(448.0, abs=10.0)
    assert result['final']['turning_rate_deg_s'] == pytest.approx(2.34, abs=0.4)


def test_ingress_durations_against_paper():
    """The ingress lasts (water - W0) / q: Run 2 27.0 s and Run 4 31.0 s (§6.2), +- 0.5 s."""
    for name, printed in (('run02', 27.0), ('run04', 31.0)):
        _, result = run_default(name)
        duration = (result['final']['water_t'] - 200.0) / 8.0
        assert duration == pytest.approx(printed, abs=0.5)
        assert result['ingress_stop_s'] == pytest.approx(duration, abs=0.1)


def test_turning_sense_of_the_accident():
    """Run 2 turns to starboard while heeling to port, as HOFE did (MODEL.md §1.2)."""
    traj, _ = run_default('run02')
    late = traj.time_s > 5.0
    assert np.all(traj.states[late, R] > 0.0)
    assert np.all(traj.states[late, PHI] < 0.0)
