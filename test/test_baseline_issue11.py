"""
The compiled kernel reproduces the pure-Python model it replaced (issue 11).

``test/data/baseline_issue11.json`` was recorded from main before the kernel (its
header names the commit; format: ``scripts/record_baseline.py``): the 13 packaged
scenarios and 16 option variants, RK4 and Pade at dt = 0.05 s.  Every summary figure,
and every decimated state, input and load, must agree within 1e-9 relative (a state
or load within 1e-9 of its column's range, so that a zero crossing does not count).
On the recording machine the kernel is in fact bit-identical but for one load value
of one case (2.9e-16 relative: a libm call numba and CPython reach differently).
"""

import json
import math
from pathlib import Path

from herald_sim.analysis.series import RunSeries
from herald_sim.analysis.summary import summarise
from herald_sim.config import load_scenario
from herald_sim.runtime.offline import run
import numpy as np
import pytest

BASELINE = json.loads((Path(__file__).resolve().parent / 'data' / 'baseline_issue11.json')
                      .read_text())
CASES = BASELINE['cases']
RTOL = 1e-9
OUTCOME = ('scenario', 'capsized', 'time_to_capsize_s', 't_end_s', 'max_heel_deg',
           'heel_pause', 'ingress_stop_s', 'final', 'error')


def case_id(case):
    """Name a baseline case: scenario, integrator and overrides."""
    return '-'.join([case['scenario'], case['integrator'], *case['overrides']])


def assert_close(ours, theirs, path='summary'):
    """Assert nested summaries equal: numbers within RTOL, everything else exactly."""
    if isinstance(theirs, dict):
        assert isinstance(ours, dict) and set(ours) == set(theirs), path
        for key in theirs:
            assert_close(ours[key], theirs[key], f'{path}.{key}')
    elif isinstance(theirs, float):
        assert isinstance(ours, float), path
        assert math.isclose(ours, theirs, rel_tol=RTOL, abs_tol=0.0), (path, ours, theirs)
    else:
        assert ours == theirs, (path, ours, theirs)


def test_baseline_covers_every_scenario_and_both_integrators():
    """The baseline holds the 13 packaged scenarios, 16 option variants, RK4 and Pade."""
    assert len(CASES) == 29
    assert 'a baseline of the old code' in BASELINE['header'].lower()
    assert {c['scenario'] for c in CASES if not c['overrides']} == {
        *(f'run{i:02d}' for i in range(1, 13)), 'accident1987'}
    assert {c['integrator'] for c in CASES} == {'rk4', 'pade'}


@pytest.mark.parametrize('case', CASES, ids=[case_id(c) for c in CASES])
def test_kernel_reproduces_the_baseline(case):
    """Each run's summary and decimated trajectory are the pure-Python model's."""
    scenario = load_scenario(case['scenario'], None, case['overrides'])
    traj = run(scenario, case['dt_s'], case['integrator'])
    ours = summarise(RunSeries.from_trajectory(traj))
    assert_close({key: ours[key] for key in OUTCOME},
                 {key: case['summary'][key] for key in OUTCOME})
    rows = case['rows']
    assert len(traj.time_s) == rows[-1] + 1
    np.testing.assert_allclose(traj.time_s[rows], case['time_s'], rtol=RTOL, atol=0.0)
    for name in ('states', 'inputs', 'loads'):
        expected = np.asarray(case[name])
        scale = np.broadcast_to(np.abs(expected).max(axis=0), expected.shape)
        np.testing.assert_array_less(
            np.abs(np.asarray(getattr(traj, name))[rows] - expected),
            RTOL * scale + 1e-300, err_msg=name)
