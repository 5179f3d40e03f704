"""
Robustness: no NaN or inf for any scenario, option, step or steering input.

Every state and every load must stay finite and |heel| must never exceed the stop
angle (the last state is interpolated to the crossing, MODEL.md §7), whatever the
scenario (run01-run12), the choice of each ModelOptions option, the integrator,
the step dt in [0.01, 0.5] s (the Pade step, 20 RHS calls, from 0.05 s to keep
the set fast), and rudder (+-35 deg) / throttle ([-1, 1]) commands
given mid-run through ``Simulator.set_rudder_command`` and ``set_throttle``.
"""

import dataclasses
import math

from herald_sim.config import CHOICES, load_scenario
from herald_sim.model.particulars import ModelOptions
from herald_sim.model.simulation import Simulator
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

pytestmark = pytest.mark.slow  # fuzzing: hundreds of full runs

SCENARIOS = tuple(f'run{i:02d}' for i in range(1, 13))


def option_values():
    """Return (option, value) for every choice of every string and bool option."""
    values = []
    for f in dataclasses.fields(ModelOptions):
        default = f.default
        if isinstance(default, bool):
            values += [(f.name, True), (f.name, False)]
        elif isinstance(default, str):
            assert f.name in CHOICES, f'option {f.name} has no list of choices'
            values += [(f.name, choice) for choice in CHOICES[f.name]]
    return values


OPTION_VALUES = option_values()


def with_options(scenario, **options):
    """Return the scenario with some model options changed."""
    config = scenario.config
    return dataclasses.replace(scenario, config=dataclasses.replace(
        config, options=dataclasses.replace(config.options, **options)))


def run_checked(scenario, dt_s, integrator='rk4', commands=()):
    """
    Run a scenario step by step, checking every state and load; return the simulator.

    ``commands`` are (time_s, rudder_rad or None, throttle or None), applied once the
    simulation time has reached them.
    """
    sim = Simulator(scenario, dt_s, integrator)
    stop = scenario.stop_heel_rad
    pending = sorted(commands, key=lambda c: c[0])
    while True:
        state = np.asarray(sim.state)
        assert np.all(np.isfinite(state)), (sim.time_s, state)
        assert np.all(np.isfinite(sim.loads())), sim.time_s
        assert abs(state[3]) <= stop * (1.0 + 1e-12)
        assert abs(state[9]) <= scenario.config.rudder.max_angle_rad * (1.0 + 1e-12)
        if sim.finished():
            break
        while pending and pending[0][0] <= sim.time_s:
            _, rudder, throttle = pending.pop(0)
            if rudder is not None:
                sim.set_rudder_command(rudder)
            if throttle is not None:
                sim.set_throttle(throttle)
        assert sim.step()
    assert math.isfinite(sim.time_s)
    # Fixed steps: the run ends at the first step at or past t_end.
    assert sim.time_s < scenario.t_end_s + dt_s + 1e-9
    if sim.capsized:
        # After the capsize nothing moves any more.
        frozen = list(sim.state)
        assert not sim.step()
        assert sim.state == frozen
        assert abs(sim.state[3]) == pytest.approx(stop, rel=1e-12)
    return sim


@pytest.mark.parametrize('name', SCENARIOS)
def test_every_scenario_finite(name):
    """Each paper run is finite with RK4 at dt = 0.05 s and with Pade at dt = 0.5 s."""
    scenario = load_scenario(name)
    run_checked(scenario, 0.05, 'rk4')
    run_checked(scenario, 0.5, 'pade')


@pytest.mark.parametrize('scenario_name', ['run02', 'run05'])
@pytest.mark.parametrize('option, value', OPTION_VALUES,
                         ids=[f'{o}={v}' for o, v in OPTION_VALUES])
def test_every_option_finite(scenario_name, option, value):
    """Every choice of every string or bool option runs finite (Runs 2 and 5)."""
    scenario = with_options(load_scenario(scenario_name), **{option: value})
    run_checked(scenario, 0.05, 'rk4', commands=[(20.0, math.radians(-35.0), -1.0)])


def test_option_list_is_complete():
    """The sweep covers all three water formulas, including the exact box."""
    assert ('water_formula', 'box') in OPTION_VALUES
    assert ('water_formula', 'eq15') in OPTION_VALUES
    assert ('rudder_inflow', True) in OPTION_VALUES
    assert len(OPTION_VALUES) >= 20


@pytest.mark.parametrize('dt_s', [0.0, -0.05, 0.51, math.nan, math.inf])
def test_bad_step_rejected(dt_s):
    """A step outside (0, 0.5] s is refused."""
    with pytest.raises(ValueError):
        Simulator(load_scenario('run02'), dt_s)


def test_non_finite_commands_rejected():
    """A NaN or inf rudder or throttle command is refused, not propagated."""
    sim = Simulator(load_scenario('run02'), 0.05)
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(ValueError):
            sim.set_rudder_command(bad)
        with pytest.raises(ValueError):
            sim.set_throttle(bad)


COMMAND = st.tuples(st.floats(0.0, 60.0),
                    st.one_of(st.none(), st.floats(-35.0, 35.0).map(math.radians)),
                    st.one_of(st.none(), st.floats(-1.0, 1.0)))


FUZZED_OPTIONS = ('water_formula', 'gz_curve', 'turning_force', 'heel_coupling',
                  'rudder_inflow', 'xa_centripetal_terms')
OPTION_SETS = tuple(dict(zip(FUZZED_OPTIONS, values)) for values in (
    ('eq16', 'smooth', 'lift', 'clip', False, False),  # the paper's
    ('eq15', 'linear', 'steady', 'linear', True, False),
    ('box', 'smooth', 'full', 'cap', True, True),
    ('eq16', 'linear', 'full', 'linear', False, True),
    ('eq15', 'smooth', 'lift', 'cap', False, True),
    ('box', 'linear', 'steady', 'clip', True, False)))
"""The option sets the fuzzed runs draw from: each choice of each option in two or three
of them (``test_every_option_finite`` has each alone).  A fixed few, because each option
set is a compiled kernel of its own (about 10 CPU-s to compile): 216 combinations drawn
at random compiled for four minutes a run of the suite."""


def test_the_fuzzed_option_sets_have_every_choice():
    """Every choice of each fuzzed option is in the pool, at least twice."""
    for option in FUZZED_OPTIONS:
        drawn = [options[option] for options in OPTION_SETS]
        expected = CHOICES.get(option, (False, True))
        assert sorted(set(drawn), key=str) == sorted(expected, key=str)
        assert min(drawn.count(choice) for choice in expected) >= 2


@settings(max_examples=30, deadline=None)
@given(name=st.sampled_from(SCENARIOS), options=st.sampled_from(OPTION_SETS),
       g_g_m=st.floats(-3.0, 3.0),
       integrator_dt=st.one_of(st.tuples(st.just('rk4'), st.floats(0.01, 0.5)),
                               st.tuples(st.just('pade'), st.floats(0.05, 0.5))),
       commands=st.lists(COMMAND, max_size=4))
def test_fuzzed_runs_finite(name, options, g_g_m, integrator_dt, commands):
    """Fuzzed scenario, options, dt and mid-run helm/throttle stay finite and bounded."""
    integrator, dt_s = integrator_dt
    scenario = with_options(load_scenario(name), g_g_m=g_g_m, **options)
    run_checked(scenario, dt_s, integrator, commands)


def test_a_long_pade_step_keeps_the_rudder_at_its_stop():
    """
    At dt > 2 tau the Pade servo factor is negative: the rudder must still stop at 35 deg.

    Hypothesis found it (Run 1, Pade at 0.5 s, hard over at t = 0): 0.6222 rad > 0.6109.
    """
    scenario = load_scenario('run01')
    sim = Simulator(scenario, 0.5, 'pade')
    sim.set_rudder_command(math.radians(35.0))
    angles = []
    for _ in range(60):
        sim.step()
        angles.append(abs(sim.state[9]))
    stop = scenario.config.rudder.max_angle_rad
    assert max(angles) <= stop
    assert angles[-1] == pytest.approx(stop, rel=1e-9)  # it reaches the stop and holds
