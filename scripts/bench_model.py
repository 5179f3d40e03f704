#!/usr/bin/env python3
"""
Benchmark the physics core; print one JSON object.

1. RK4 steps per second of the full right-hand side with water on deck (Run 2 state
   at t = 20 s, ingress on), timed over many steps.
2. Run 2 from t = 0 to 38 s (just before capsize): our fixed-step RK4 (dt = 0.05 s)
   against scipy.integrate.solve_ivp (RK45, rtol 1e-8) on the same right-hand side,
   in the same process: wall-time ratio and the difference of the final heel, once
   with the ingress latch as an exact terminal event and once with the ingress
   switched off at the step where our per-step latch fired (integration error only;
   the latch resolution of about q dt tonnes is MODEL.md §7's only dt effect).
"""

import json
import math
import time

from herald_sim.config import load_scenario
from herald_sim.model.dynamics import PHI, U, V
from herald_sim.model.integrators import rk4_step
from herald_sim.model.simulation import Simulator
from scipy.integrate import solve_ivp

T_COMPARE_S = 38.0
DT_S = 0.05


def best_of(repeats, func):
    """Return the smallest wall time of ``repeats`` calls of func and its last result."""
    best, result = math.inf, None
    for _ in range(repeats):
        start = time.perf_counter()
        result = func()
        best = min(best, time.perf_counter() - start)
    return best, result


def rk4_steps_per_s(scenario) -> float:
    """Time bare RK4 steps of the full right-hand side with water on deck."""
    sim = Simulator(scenario, DT_S)
    while sim.time_s < 20.0:
        sim.step()
    dynamics, inputs, state = sim.dynamics, sim.inputs, sim.state

    def rhs(y):
        return dynamics.derivatives(y, inputs)

    n = 20000

    def steps():
        y = state
        for _ in range(n):
            y = rk4_step(rhs, y, 1e-6)
        return y

    elapsed, _ = best_of(3, steps)
    return n / elapsed


def ours(scenario) -> tuple:
    """
    Integrate with the simulator (RK4, latch per step) to T_COMPARE_S.

    Return the heel and the time the latch stopped the ingress.
    """
    sim = Simulator(scenario, DT_S)
    while sim.time_s < T_COMPARE_S - 1e-9:
        sim.step()
    return sim.state[PHI], sim.ingress_stop_s


def reference(scenario, switch_s=None) -> float:
    """
    Integrate with solve_ivp RK45 (rtol 1e-8) and return the heel.

    The ingress stops at the exact latch event, or at ``switch_s`` when given.
    """
    sim = Simulator(scenario, DT_S)
    dynamics, phase = sim.dynamics, scenario.ingress[0]
    flooding = sim.inputs
    dry = flooding._replace(ingress_kg_s=0.0)
    v_stop = phase.stop_speed_fraction * scenario.initial.speed_m_s

    def latch(t, y):
        return math.hypot(y[U], y[V]) - v_stop
    latch.terminal = True

    first = solve_ivp(lambda t, y: dynamics.derivatives(y, flooding),
                      (0.0, switch_s or T_COMPARE_S), sim.state, method='RK45', rtol=1e-8,
                      atol=1e-10, events=None if switch_s else latch)
    second = solve_ivp(lambda t, y: dynamics.derivatives(y, dry), (first.t[-1], T_COMPARE_S),
                       first.y[:, -1], method='RK45', rtol=1e-8, atol=1e-10)
    return float(second.y[PHI, -1])


def main() -> None:
    """Run the benchmarks and print the JSON object."""
    scenario = load_scenario('run02')
    steps_per_s = rk4_steps_per_s(scenario)
    t_ours, (heel_ours, switch_s) = best_of(5, lambda: ours(scenario))
    t_ref, heel_ref = best_of(3, lambda: reference(scenario))
    heel_same_switch = reference(scenario, switch_s)
    print(json.dumps({
        'rk4_steps_per_s': round(steps_per_s),
        'run02_rk4_wall_s': round(t_ours, 4),
        'run02_solve_ivp_rk45_wall_s': round(t_ref, 4),
        'speedup_vs_solve_ivp': round(t_ref / t_ours, 1),
        'final_heel_deg_rk4': round(-math.degrees(heel_ours), 4),
        'final_heel_deg_solve_ivp': round(-math.degrees(heel_ref), 4),
        'final_heel_difference_deg': round(abs(math.degrees(heel_ours - heel_ref)), 4),
        'final_heel_difference_same_switch_deg': round(
            abs(math.degrees(heel_ours - heel_same_switch)), 4),
        'compare_until_s': T_COMPARE_S,
        'dt_s': DT_S,
        'targets': {'rk4_steps_per_s': 40000, 'speedup_vs_solve_ivp': 20,
                    'final_heel_difference_deg': 0.05},
    }))


if __name__ == '__main__':
    main()
