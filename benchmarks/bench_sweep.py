#!/usr/bin/env python3
"""
Benchmark the compiled model kernel, the batch driver and ``herald-sim sweep``.

    python -m benchmarks.bench_sweep [--cases 100000] [--quick]

Prints one JSON object: each figure with its target (issue 11) and whether it is met.
Ratios are measured in one run, on the same machine state, best of several repeats
(the 2-core machines are shared: absolute figures are noisy, ratios less so).

1. single-trajectory RK4 steps/s: Run 2 run to its end by the compiled kernel on one
   thread (``run_cases`` of its option set, one case), default options and ``water_formula=box``,
   per second of wall time (the target) and of CPU time (what a busy machine leaves);
   also ``Simulator.step`` called from Python, and the cost of a scenario from
   ``load_scenario`` against ``config.variants`` (no targets).
2. Run 2 compiled against the same source run as plain Python (NUMBA_DISABLE_JIT=1, in
   a subprocess).
3. Run 2 to 38 s: the compiled RK4 run against ``scipy.integrate.solve_ivp`` (RK45,
   rtol 1e-8) on the same compiled right-hand side, with the ingress stopped at the
   same time (the kernel's latch time); the heel at 38 s of both.
4. Batch: 10,000 Run 2 variants on all cores (numba threads), scenario-steps/s.
5. A Run 2 sweep of ``--cases`` cases (speed x ingress rate), end to end through
   ``herald-sim sweep`` in a subprocess, Parquet included (default backend).
6. Dask: the same kind of sweep (20,000 cases) on a LocalCluster of 2 workers against 1
   (one thread each), timed from the first task to the last result (cluster start-up
   and the workers' first kernel load excluded).
7. The kernel's compile time with an empty cache (``NUMBA_CACHE_DIR``, a new
   interpreter): the first call, one default Run 2 (RK4) as ``herald-sim run`` makes it
   (wall and CPU seconds, imports excluded); ``compile_kernel`` (what sim_node compiles
   before it starts: both integrators); and everything ``batch.warm_up`` compiles (the
   figure issue 11 reported as the first-call compile).  The start-up with a warm
   cache: a new interpreter to the end of one Run 2 through ``herald-sim``'s runner.
8. The Pade step: Run 2 steps/s, and its 10 x 10 solve in compiled loops, the kernel's
   ``solve_in_place`` against LAPACK's gesv through numba (``np.linalg.solve``, what the
   step called before issue 19), ns per solve.
9. Sweep phases (issue 18.3), a 2,040-case Run 2 sweep through ``herald-sim sweep`` on
   2 workers: the phases of its ``sweep.json`` (setup, compute, merge, report, whole
   command), the computation itself (the same chunks run in this process with the
   kernel loaded, CPU-s over the workers) and the fixed costs around it: in wall time,
   the whole command minus that computation (meaningful on an idle machine only); in
   CPU time, the sweep process's own CPU (imports, setup, merge, report) plus the fork
   server's and the workers' start-up; the cost of refusing a bad sweep file; the CPU
   of each extra worker at start-up (forked from the preloaded fork server) against a
   spawned worker that imports and loads the kernel itself, and the fork server's
   one-time cost.  ``--phases`` runs this part alone.
"""

import argparse
from dataclasses import replace
import json
import math
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

from herald_sim.config import load_scenario
from herald_sim.config.variants import ScenarioVariants
from herald_sim.model import kernel
from herald_sim.model.simulation import Simulator
from herald_sim.sweep import batch
from herald_sim.sweep.runner import DaskBackend, plan_of
from herald_sim.sweep.spec import load_sweep
import numpy as np
from scipy.integrate import solve_ivp

T_COMPARE_S = 38.0
TARGETS = {
    'rk4_steps_per_s': 1_000_000, 'rk4_steps_per_s_box': 1_000_000,
    'rk4_steps_per_cpu_s': 1_000_000, 'rk4_steps_per_cpu_s_box': 1_000_000,
    'compiled_vs_python': 25.0, 'speedup_vs_solve_ivp': 8.0, 'heel_38s_difference_deg': 0.05,
    'batch_scenario_steps_per_s': 2_000_000, 'sweep_wall_s': 60.0,
    'dask_2_vs_1_workers': 1.8, 'warm_start_s': 2.0, 'first_call_compile_s': 10.0,
    'first_call_compile_cpu_s': 10.0,
    'batch_parallel_speedup': 2.0, 'pade_solve_vs_lapack': 1.0,
    'sweep_2040_fixed_s': 2.0, 'sweep_2040_fixed_cpu_s': 2.0, 'sweep_2040_report_s': 1.0,
    'worker_start_up_cpu_s': 0.5,
    'bad_sweep_file_cpu_s': 2.0, 'bad_sweep_file_rss_mb': 200.0,
}
ABOVE = {'heel_38s_difference_deg', 'sweep_wall_s', 'warm_start_s', 'first_call_compile_s',
         'first_call_compile_cpu_s', 'sweep_2040_fixed_s', 'sweep_2040_fixed_cpu_s',
         'sweep_2040_report_s', 'worker_start_up_cpu_s', 'bad_sweep_file_cpu_s',
         'bad_sweep_file_rss_mb'}
"""Figures whose target is an upper bound (the others are lower bounds)."""


def best_of(repeats, func):
    """Return the smallest wall time of ``repeats`` calls and the last result."""
    best, result = math.inf, None
    for _ in range(repeats):
        start = time.perf_counter()
        result = func()
        best = min(best, time.perf_counter() - start)
    return best, result


def packed_run02(overrides=(), n=1, t_end_s=None):
    """Return Run 2 (n copies) packed for the kernel."""
    scenario = load_scenario('run02', None, list(overrides))
    if t_end_s is not None:
        scenario = replace(scenario, t_end_s=t_end_s)
    return batch.pack([scenario] * n, batch.Settings())


def steps_of(packed):
    """Return the integration steps the packed cases took."""
    return int(packed.outcomes[:, kernel.O_SAMPLES].sum()) - len(packed.scenarios)


def single_trajectory(overrides, repeats, integrator='rk4'):
    """Return steps/s of Run 2 on one thread (wall, and CPU time) and its wall time."""
    scenario = load_scenario('run02', None, list(overrides))
    packed = batch.pack([scenario], batch.Settings(integrator=integrator))
    batch.run_packed(packed)
    elapsed, _ = best_of(repeats, lambda: batch.run_packed(packed))
    cpu = math.inf
    for _ in range(repeats):
        start = time.process_time()
        batch.run_packed(packed)
        cpu = min(cpu, time.process_time() - start)
    return steps_of(packed) / elapsed, steps_of(packed) / cpu, elapsed


def scenario_build_us(n=2000):
    """Return the microseconds per scenario of load_scenario and of ScenarioVariants."""
    speeds = [f'initial.speed_kn={16.0 + 4.0 * i / n!r}' for i in range(n)]
    loaded, _ = best_of(1, lambda: [load_scenario('run02', None, [o]) for o in speeds[:200]])
    base = ScenarioVariants('run02')
    from herald_sim.config.overrides import parse_overrides
    parsed = [parse_overrides([o]) for o in speeds]
    built, _ = best_of(3, lambda: [base.variant(a) for a in parsed])
    return 1e6 * loaded / 200, 1e6 * built / n


def simulator_steps_per_s():
    """Return Simulator.step calls per second from a Python loop (Run 2)."""
    def loop():
        sim = Simulator(load_scenario('run02'))
        while not sim.finished():
            sim.step()
        return sim.steps
    elapsed, steps = best_of(5, loop)
    return steps / elapsed


PURE = """\
import time
from herald_sim.sweep import batch
from herald_sim.config import load_scenario
packed = batch.pack([load_scenario('run02')], batch.Settings())
best = 1e9
for _ in range(3):
    start = time.perf_counter()
    batch.run_packed(packed)
    best = min(best, time.perf_counter() - start)
print(best)
"""


def pure_python_run02_s():
    """Return the wall time of Run 2 through the kernel's source run as plain Python."""
    env = dict(os.environ, NUMBA_DISABLE_JIT='1')
    out = subprocess.run([sys.executable, '-c', PURE], env=env, capture_output=True,
                         text=True, check=True)
    return float(out.stdout.split()[-1])


def solve_ivp_comparison(repeats):
    """Return (our wall, solve_ivp wall, our heel, its heel) for Run 2 to 38 s."""
    packed = packed_run02(t_end_s=T_COMPARE_S)
    ours, _ = best_of(repeats, lambda: batch.run_packed(packed))
    heel_ours = float(packed.outcomes[0, kernel.O_STATE + kernel.PHI])
    switch_s = float(packed.outcomes[0, kernel.O_INGRESS_STOP])
    scenario = packed.scenarios[0]
    sim = Simulator(scenario)
    params = sim.dynamics.params
    compiled_rhs = kernel.specialised(sim.dynamics.codes).rhs
    inputs = sim.inputs
    out, loads = np.empty(kernel.N_STATE), np.empty(kernel.N_LOADS)

    def rhs(ingress):
        def f(t, y):
            compiled_rhs(y, inputs.rudder_cmd_rad, inputs.throttle, ingress, params, out,
                         loads)
            return out.copy()
        return f

    def reference():
        first = solve_ivp(rhs(inputs.ingress_kg_s), (0.0, switch_s), np.array(sim.state),
                          method='RK45', rtol=1e-8, atol=1e-10)
        second = solve_ivp(rhs(0.0), (switch_s, T_COMPARE_S), first.y[:, -1], method='RK45',
                           rtol=1e-8, atol=1e-10)
        return float(second.y[kernel.PHI, -1])

    theirs, heel_theirs = best_of(max(1, repeats // 3), reference)
    return ours, theirs, heel_ours, heel_theirs


def batch_throughput(n):
    """Return scenario-steps/s of n Run 2 variants: all numba threads, per CPU-s, serial."""
    base = ScenarioVariants('run02')
    speeds = np.linspace(16.0, 20.0, n)
    scenarios = [base.variant_of([f'initial.speed_kn={float(s)!r}']) for s in speeds]
    packed = batch.pack(scenarios, batch.Settings())
    batch.run_packed(packed, threads=0)
    parallel, _ = best_of(3, lambda: batch.run_packed(packed, threads=0))
    cpu = time.process_time()
    batch.run_packed(packed, threads=0)
    cpu = time.process_time() - cpu  # of every thread
    serial, _ = best_of(2, lambda: batch.run_packed(packed))
    steps = steps_of(packed)
    return steps / parallel, steps / cpu, steps / serial


def sweep_file(directory, cases):
    """Write a Run 2 sweep of about ``cases`` cases; return its path and case count."""
    rates = 100 if cases >= 1000 else 10
    speeds = max(1, round(cases / rates))
    path = Path(directory) / 'bench_sweep.yaml'
    path.write_text(f"""\
description: benchmark sweep, Run 2 family
base: run02
axes:
  initial.speed_kn: {{linspace: [16.0, 20.0, {speeds}]}}
  ingress.0.rate_t_s: {{linspace: [6.0, 10.0, {rates}]}}
""")
    return path, speeds * rates


def end_to_end_sweep(cases):
    """Return (wall s, cases, steps/s) of herald-sim sweep in a subprocess."""
    with tempfile.TemporaryDirectory(prefix='bench_sweep_') as work:
        path, count = sweep_file(work, cases)
        out = Path(work) / 'out'
        start = time.perf_counter()
        subprocess.run([sys.executable, '-m', 'herald_sim', 'sweep', str(path), '--out',
                        str(out)], check=True, capture_output=True, text=True)
        wall = time.perf_counter() - start
        info = json.loads((out / 'sweep.json').read_text())
        assert info['counts']['cases'] == count
    return wall, count, info['backend']


def dask_ratio(cases):
    """Return (1-worker wall, 2-worker wall) of a sweep's chunks on a LocalCluster."""
    with tempfile.TemporaryDirectory(prefix='bench_dask_') as work:
        path, count = sweep_file(work, cases)
        plan = plan_of(load_sweep(path))
        ranges = list(batch.chunks(count, 500))
        walls = {}
        for workers in (1, 2):
            backend = DaskBackend('local', workers)
            try:
                backend.client.run(batch.warm_up, False)  # each worker loads the kernel
                start = time.perf_counter()
                backend.run(plan, ranges, lambda *_: None)
                walls[workers] = time.perf_counter() - start
            finally:
                backend.close()
    return walls[1], walls[2], count


WARM = """\
from herald_sim.config import load_scenario
from herald_sim.runtime.offline import run
run(load_scenario('run02'))
"""

COLD = """\
import json, time
from herald_sim.config import load_scenario
from herald_sim.runtime.offline import run
from herald_sim.model.simulation import compile_kernel
from herald_sim.sweep.batch import warm_up
scenario = load_scenario('run02')
figures = {}
calls = (('first', lambda: run(scenario)), ('compile_kernel', lambda: compile_kernel(scenario)),
         ('warm_up', warm_up))
for name, call in calls:
    start, cpu = time.perf_counter(), time.process_time()
    call()
    figures[name] = (time.perf_counter() - start, time.process_time() - cpu)
print(json.dumps(figures))
"""


def compile_and_start_up():
    """Return the cold compile figures (wall s, CPU s) and the warm start-up s."""
    with tempfile.TemporaryDirectory(prefix='bench_numba_cache_') as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        out = subprocess.run([sys.executable, '-c', COLD], env=env, capture_output=True,
                             text=True, check=True)
        cold = json.loads(out.stdout.splitlines()[-1])

        def warm():
            subprocess.run([sys.executable, '-c', WARM], env=env, check=True)
        warm_start, _ = best_of(3, warm)
    return cold, warm_start


def pade_solve_ns(n=200_000):
    """Return ns per 10 x 10 Pade solve in compiled loops: solve_in_place, and LAPACK."""
    import numba
    solve = kernel.solve_in_place

    @numba.njit
    def ours(matrix, vector, a, x, n):
        total = 0.0
        for _ in range(n):
            a[:] = matrix
            x[:] = vector
            solve(a, x)
            total += x[0]
        return total

    @numba.njit
    def lapack(matrix, vector, n):
        total = 0.0
        for _ in range(n):
            total += np.linalg.solve(matrix, vector)[0]
        return total

    rng = np.random.default_rng(19)
    scale = np.array(kernel.JACOBIAN_SCALE)
    matrix = np.eye(kernel.N_STATE) - 0.025 * rng.standard_normal(
        (kernel.N_STATE, kernel.N_STATE)) * np.outer(scale, 1.0 / scale)
    vector = rng.standard_normal(kernel.N_STATE) * scale
    a, x = np.empty_like(matrix), np.empty_like(vector)
    ours(matrix, vector, a, x, 10)
    lapack(matrix, vector, 10)
    mine, _ = best_of(3, lambda: ours(matrix, vector, a, x, n))
    theirs, _ = best_of(3, lambda: lapack(matrix, vector, n))
    return 1e9 * mine / n, 1e9 * theirs / n


PHASE_CASES = (20, 102)
"""A 2,040-case grid: speed x ingress rate (the held-out sweep of issue 18)."""


def sweep_phases():
    """Return the phases of a 2,040-case sweep on 2 workers and the computation in it."""
    from herald_sim.sweep.chunk_task import plan_of, run_chunk
    with tempfile.TemporaryDirectory(prefix='bench_phases_') as work:
        speeds, rates = PHASE_CASES
        path = Path(work) / 'phases.yaml'
        path.write_text(f"""\
base: run02
axes:
  initial.speed_kn: {{linspace: [16.0, 20.0, {speeds}]}}
  ingress.0.rate_t_s: {{linspace: [6.0, 10.0, {rates}]}}
""")
        out = Path(work) / 'out'
        start = time.perf_counter()
        process = subprocess.Popen([sys.executable, '-m', 'herald_sim', 'sweep', str(path),
                                    '--out', str(out), '--workers', '2'],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        _, status, usage = os.wait4(process.pid, 0)
        process.returncode = os.waitstatus_to_exitcode(status)
        wall = time.perf_counter() - start
        assert process.returncode == 0, process.returncode
        parent_cpu = usage.ru_utime + usage.ru_stime  # not its workers' (not waited for)
        info = json.loads((out / 'sweep.json').read_text())
        plan = plan_of(load_sweep(path))
        cpu = time.process_time()
        for first in range(0, speeds * rates, 500):
            run_chunk(plan, first, min(first + 500, speeds * rates))
        computation = (time.process_time() - cpu) / 2
    return wall, info, computation, parent_cpu


def bad_sweep_file_cost():
    """Return (CPU s, peak RSS MB) of herald-sim sweep refusing a bad sweep file."""
    code = """\
import resource, subprocess, sys
subprocess.run([sys.executable, '-m', 'herald_sim', 'sweep', sys.argv[1]],
               capture_output=True)
usage = resource.getrusage(resource.RUSAGE_CHILDREN)
print(usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024)
"""
    with tempfile.TemporaryDirectory(prefix='bench_bad_') as work:
        path = Path(work) / 'bad.yaml'
        path.write_text('base: run02\naxes:\n  initial.speed_kn: {linspace: [10, 20, 1000000]}'
                        '\n  ingress.0.rate_t_s: {linspace: [1, 10, 1000]}\n')
        out = subprocess.run([sys.executable, '-c', code, str(path)], capture_output=True,
                             text=True, check=True)
    cpu, rss = out.stdout.split()
    return float(cpu), float(rss)


START_UP = """\
from concurrent.futures import ProcessPoolExecutor
import json, multiprocessing, os
from pathlib import Path
from herald_sim.sweep.chunk_task import follow_parent, load_kernel
from herald_sim.sweep.worker_server import PRELOAD, WORKER_START


def cpu_s(pid):
    fields = Path(f'/proc/{pid}/stat').read_text().rpartition(')')[2].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK'), int(fields[1])


context = multiprocessing.get_context(WORKER_START)
context.set_forkserver_preload(PRELOAD)
with ProcessPoolExecutor(2, mp_context=context, initializer=follow_parent,
                         initargs=(os.getpid(),)) as pool:
    for future in [pool.submit(os.getpid) for _ in range(2)]:
        future.result()
    usage = [cpu_s(pid) for pid in pool._processes]  # every worker started
    forked = max(cpu for cpu, _ in usage)
    server = cpu_s(usage[0][1])[0]
with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context('spawn')) as pool:
    pool.submit(load_kernel).result()
    spawned = cpu_s(pool.submit(os.getpid).result())[0]
print(json.dumps([forked, spawned, server]))
"""


def worker_start_up():
    """
    Return (forked worker CPU s, spawned worker CPU s, fork server CPU s).

    In a new interpreter (its main module is nothing to import): each of 2 workers of the
    sweep's pool once it has answered (the kernel preloaded in the fork server), and a
    spawned worker that imports and loads the kernel itself, as before the fork server.
    """
    out = subprocess.run([sys.executable, '-c', START_UP], capture_output=True, text=True,
                         check=True)
    forked, spawned, server = json.loads(out.stdout)
    return forked, spawned, server


def phase_figures():
    """Return the sweep-phase figures (section 8 of the docstring)."""
    wall, info, computation, parent_cpu = sweep_phases()
    forked, spawned, server = worker_start_up()
    phases = info['phases_s']
    bad_cpu, bad_rss = bad_sweep_file_cost()
    return {
        'sweep_2040_cases': info['counts']['cases'],
        'sweep_2040_wall_s': figure('sweep_2040_wall_s', wall, 2),
        'sweep_2040_wall_time_s_in_sweep_json': figure('sweep_2040_wall_time_s_in_sweep_json',
                                                       info['wall_time_s'], 2),
        'sweep_2040_phases_s': phases,
        'sweep_2040_computation_s': figure('sweep_2040_computation_s', computation, 2),
        'sweep_2040_fixed_s': figure('sweep_2040_fixed_s', wall - computation, 2),
        'sweep_2040_report_s': figure('sweep_2040_report_s', phases['report_s'], 2),
        'sweep_2040_parent_cpu_s': figure('sweep_2040_parent_cpu_s', parent_cpu, 2),
        'sweep_2040_fixed_cpu_s': figure('sweep_2040_fixed_cpu_s',
                                         parent_cpu + server + 2 * forked, 2),
        'worker_start_up_cpu_s': figure('worker_start_up_cpu_s', forked, 3),
        'spawned_worker_start_up_cpu_s': figure('spawned_worker_start_up_cpu_s', spawned, 3),
        'fork_server_cpu_s': figure('fork_server_cpu_s', server, 3),
        'bad_sweep_file_cpu_s': figure('bad_sweep_file_cpu_s', bad_cpu, 2),
        'bad_sweep_file_rss_mb': figure('bad_sweep_file_rss_mb', bad_rss, 1),
    }


def figure(name, value, digits=3):
    """Return a figure with its target and whether it is met."""
    target = TARGETS.get(name)
    entry = {'value': round(value, digits)}
    if target is not None:
        entry['target'] = ('<= ' if name in ABOVE else '>= ') + f'{target:g}'
        entry['met'] = bool(value <= target if name in ABOVE else value >= target)
    return entry


def main():
    """Run the benchmarks and print the JSON object."""
    parser = argparse.ArgumentParser(description=__doc__.strip().split('\n')[0])
    parser.add_argument('--cases', type=int, default=100_000, help='cases of sweep 5')
    parser.add_argument('--quick', action='store_true', help='fewer repeats and cases')
    parser.add_argument('--phases', action='store_true', help='the sweep phases (9) only')
    args = parser.parse_args()
    if args.phases:
        print(json.dumps(dict(phase_figures(), load_average_1min=round(os.getloadavg()[0], 2))))
        return
    repeats = 3 if args.quick else 10
    batch.warm_up()
    rk4, rk4_cpu, run02_s = single_trajectory((), repeats)
    rk4_box, rk4_box_cpu, _ = single_trajectory(('options.water_formula=box',), repeats)
    load_us, variant_us = scenario_build_us()
    python_s = pure_python_run02_s()
    ours, theirs, heel_ours, heel_theirs = solve_ivp_comparison(repeats)
    parallel, parallel_cpu, serial = batch_throughput(2000 if args.quick else 10_000)
    cases = 10_000 if args.quick else args.cases
    sweep_wall, sweep_cases, backend = end_to_end_sweep(cases)
    dask_1, dask_2, dask_cases = dask_ratio(4000 if args.quick else 20_000)
    cold, warm = compile_and_start_up()
    pade, pade_cpu, _ = single_trajectory((), repeats, 'pade')
    solve_ns, lapack_ns = pade_solve_ns(50_000 if args.quick else 200_000)
    result = {
        'rk4_steps_per_s': figure('rk4_steps_per_s', rk4, 0),
        'rk4_steps_per_s_box': figure('rk4_steps_per_s_box', rk4_box, 0),
        'rk4_steps_per_cpu_s': figure('rk4_steps_per_cpu_s', rk4_cpu, 0),
        'rk4_steps_per_cpu_s_box': figure('rk4_steps_per_cpu_s_box', rk4_box_cpu, 0),
        'load_scenario_us': figure('load_scenario_us', load_us, 1),
        'scenario_variant_us': figure('scenario_variant_us', variant_us, 1),
        'simulator_step_calls_per_s': figure('simulator_step_calls_per_s',
                                             simulator_steps_per_s(), 0),
        'run02_compiled_s': figure('run02_compiled_s', run02_s, 5),
        'run02_python_s': figure('run02_python_s', python_s, 4),
        'compiled_vs_python': figure('compiled_vs_python', python_s / run02_s, 1),
        'run02_to_38s_compiled_s': figure('run02_to_38s_compiled_s', ours, 5),
        'run02_to_38s_solve_ivp_s': figure('run02_to_38s_solve_ivp_s', theirs, 4),
        'speedup_vs_solve_ivp': figure('speedup_vs_solve_ivp', theirs / ours, 1),
        'heel_38s_deg': figure('heel_38s_deg', -math.degrees(heel_ours), 4),
        'heel_38s_difference_deg': figure('heel_38s_difference_deg',
                                          abs(math.degrees(heel_ours - heel_theirs)), 4),
        'batch_scenario_steps_per_s': figure('batch_scenario_steps_per_s', parallel, 0),
        'batch_scenario_steps_per_cpu_s': figure('batch_scenario_steps_per_cpu_s',
                                                 parallel_cpu, 0),
        'batch_serial_scenario_steps_per_s': figure('batch_serial_scenario_steps_per_s',
                                                    serial, 0),
        'batch_parallel_speedup': figure('batch_parallel_speedup', parallel / serial, 2),
        'sweep_cases': sweep_cases,
        'sweep_wall_s': figure('sweep_wall_s', sweep_wall, 1),
        'sweep_backend': backend,
        'dask_cases': dask_cases,
        'dask_1_worker_s': figure('dask_1_worker_s', dask_1, 2),
        'dask_2_workers_s': figure('dask_2_workers_s', dask_2, 2),
        'dask_2_vs_1_workers': figure('dask_2_vs_1_workers', dask_1 / dask_2, 2),
        'first_call_compile_s': figure('first_call_compile_s', cold['first'][0], 1),
        'first_call_compile_cpu_s': figure('first_call_compile_cpu_s', cold['first'][1], 1),
        'compile_kernel_s': figure('compile_kernel_s', cold['compile_kernel'][0], 1),
        'compile_everything_s': figure('compile_everything_s', sum(
            wall for wall, _ in cold.values()), 1),
        'compile_everything_cpu_s': figure('compile_everything_cpu_s', sum(
            cpu for _, cpu in cold.values()), 1),
        'pade_steps_per_s': figure('pade_steps_per_s', pade, 0),
        'pade_steps_per_cpu_s': figure('pade_steps_per_cpu_s', pade_cpu, 0),
        'pade_solve_ns': figure('pade_solve_ns', solve_ns, 1),
        'pade_solve_lapack_ns': figure('pade_solve_lapack_ns', lapack_ns, 1),
        'pade_solve_vs_lapack': figure('pade_solve_vs_lapack', lapack_ns / solve_ns, 2),
        'warm_start_s': figure('warm_start_s', warm, 2),
        **phase_figures(),
        'cpu_count': os.cpu_count(),
        'load_average_1min': round(os.getloadavg()[0], 2),
    }
    print(json.dumps(result))


if __name__ == '__main__':
    main()
