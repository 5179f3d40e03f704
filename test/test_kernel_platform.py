"""
The compiled kernel on its platform: plain Python, a read-only install, its option codes.

* With ``NUMBA_DISABLE_JIT=1`` the same source runs as plain Python and the model tests
  pass: the subset ``PURE_PYTHON_SUBSET`` (the calibration runs, statics, options, the
  box deck, Hirano's steady turn, symmetry and convergence, the issue 11 baseline, and
  the batch driver's command ticks, heel pause and error fallback), run in a
  subprocess.
* A read-only install (no writable ``__pycache__`` beside the package, no writable user
  cache, no NUMBA_CACHE_DIR) still runs: the kernel's cache goes to a private temporary
  directory, where a second process finds it; with that blocked too the kernel is
  compiled without a cache, with one warning.
* The kernel's integer codes cover exactly the options' choices and the integrators.
* The functions of the per-step path are inlined into the run loop (numba's
  ``forceinline``, pinned by what it does, not by numba's version).
"""

import os
from pathlib import Path
import shutil
import subprocess
import sys

from herald_sim.config import CHOICES
from herald_sim.model import kernel
from herald_sim.model.integrators import INTEGRATORS
from herald_sim.model.particulars import ModelOptions
import pytest

REPO = Path(__file__).resolve().parent.parent
PURE_PYTHON_SUBSET = (
    'test/test_reference_runs.py', 'test/test_model_options.py',
    'test/test_model_statics.py', 'test/test_statics.py', 'test/test_box_deck.py',
    'test/test_hirano.py', 'test/test_symmetry_convergence.py',
    'test/test_baseline_issue11.py',
    'test/test_batch.py::test_command_ticks_are_the_players',
    'test/test_batch.py::test_heel_pause_of_a_constructed_series',
    'test/test_batch.py::test_a_run_that_turns_non_finite_gets_the_run_loops_error')


def test_option_codes_cover_the_choices():
    """Every choice of every option has a kernel code, and nothing else does."""
    assert set(kernel.CHOICE_CODES) == set(CHOICES)
    for name, choices in CHOICES.items():
        assert sorted(kernel.CHOICE_CODES[name]) == sorted(choices), name
        assert sorted(kernel.CHOICE_CODES[name].values()) == list(range(len(choices)))
    assert set(kernel.INTEGRATOR_CODES) == set(INTEGRATORS)
    flags = {f for f in ModelOptions.__dataclass_fields__
             if isinstance(getattr(ModelOptions(), f), bool)}
    in_parameters = {'shallow_water', 'jzz_scales_with_izz'}  # dynamics.model_parameters
    assert (flags - in_parameters) | set(CHOICES) | {'freeze_turning'} == set(
        kernel.OPTION_CODES)
    assert len(kernel.PARAMETERS) == len(set(kernel.PARAMETERS)) == kernel.N_PARAMETERS


@pytest.mark.slow
def test_model_tests_pass_as_plain_python():
    """The model tests pass with the kernel uncompiled (NUMBA_DISABLE_JIT=1)."""
    env = dict(os.environ, NUMBA_DISABLE_JIT='1')
    check = subprocess.run(
        [sys.executable, '-c', 'from herald_sim.model import kernel; '
         "print(hasattr(kernel.gz_arm, 'py_func'))"], env=env, capture_output=True, text=True,
        timeout=120, cwd=str(REPO))
    assert check.stdout.strip() == 'False', check.stderr  # a plain function, not compiled
    out = subprocess.run(
        [sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider', '-x',
         *PURE_PYTHON_SUBSET], env=env, capture_output=True, text=True, timeout=1200,
        cwd=str(REPO))
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-2000:]
    assert ' passed' in out.stdout and 'failed' not in out.stdout


CHILD = """\
import warnings
warnings.simplefilter('always')
from herald_sim.config import load_scenario
from herald_sim.model import jit, kernel
from herald_sim.model.dynamics import model_parameters
from herald_sim.runtime.offline import run
scenario = load_scenario('run02')
traj = run(scenario)
import numba
advance = kernel.specialised(model_parameters(scenario.config)[1]).advance
print(round(traj.capsize_time_s, 3), numba.config.CACHE_DIR or '-',
      sum(advance.stats.cache_hits.values()),
      sum(advance.stats.cache_misses.values()), jit.__file__)
"""


def read_only_copy(tmp_path):
    """Return a copy of the package where no __pycache__ can be made (a file is in the way)."""
    root = tmp_path / 'install'
    shutil.copytree(REPO / 'herald_sim', root / 'herald_sim',
                    ignore=shutil.ignore_patterns('__pycache__', '*.pyc'))
    for directory in [root, *root.rglob('*')]:
        if directory.is_dir():
            (directory / '__pycache__').write_text('not a directory\n')
    for path in root.rglob('*'):  # read-only too (root ignores the modes; files do not)
        path.chmod(0o444 if path.is_file() else 0o555)
    return root


def run_installed(root, home, temporary):
    """Run Run 2 from the copy with HOME and TMPDIR as given and no NUMBA_CACHE_DIR."""
    env = {k: v for k, v in os.environ.items() if not k.startswith('NUMBA_')}
    env.update(PYTHONPATH=str(root), HOME=str(home), TMPDIR=str(temporary),
               XDG_CACHE_HOME=str(home / '.cache'),
               HERALD_SIM_CONFIG_DIR=str(REPO / 'config'))
    out = subprocess.run([sys.executable, '-c', CHILD], env=env, capture_output=True,
                         text=True, timeout=600, cwd=str(root))
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout.split(), out.stderr


@pytest.mark.slow
def test_a_read_only_install_caches_the_kernel_elsewhere_or_not_at_all(tmp_path):
    """No writable location of numba's own: a private temp cache, else none (a warning)."""
    root = read_only_copy(tmp_path)
    home = tmp_path / 'home'
    home.mkdir()
    (home / '.cache').write_text('not a directory\n')  # no user-wide cache either
    temporary = tmp_path / 'tmp'
    temporary.mkdir()
    first, _ = run_installed(root, home, temporary)
    assert first[0] == '39.091'  # Run 2's capsize time (MODEL.md §9: 39.1 s)
    assert first[4].startswith(str(root))
    assert first[1] == str(temporary / f'herald_sim-numba-{os.getuid()}')
    assert list(Path(first[1]).rglob('kernel.advance__options_*.nbi'))
    second, _ = run_installed(root, home, temporary)
    assert second[0] == first[0] and int(second[2]) > 0 and second[3] == '0'  # loaded
    blocked = tmp_path / 'blocked'
    blocked.mkdir()
    (blocked / f'herald_sim-numba-{os.getuid()}').write_text('not a directory\n')
    third, warnings = run_installed(root, home, blocked)
    assert third[0] == first[0] and third[2] == '0'
    assert warnings.count('no writable numba cache directory') == 1


COMPILED_AFTER = """
import sys
from herald_sim.config import load_scenario
from herald_sim.model import kernel
from herald_sim.model.jit import jit_enabled
from herald_sim.model.simulation import compile_kernel, Simulator
from herald_sim.runtime.offline import run
if not jit_enabled():
    sys.exit('numba is not active')
def signatures():
    functions = {name: getattr(kernel, name) for name in dir(kernel)}
    for codes, compiled in kernel.SPECIALISATIONS.items():
        functions.update({(name, codes): f for name, f in compiled._asdict().items()})
    return {name: len(f.signatures) for name, f in functions.items()
            if hasattr(f, 'signatures')}
compile_kernel(load_scenario('run02'))
before = signatures()
for integrator in ('rk4', 'pade'):
    run(load_scenario('accident1987'), 0.05, integrator)
sim = Simulator(load_scenario('run04'), 0.02)
sim.set_rudder_command(0.3)
sim.set_throttle(-0.5)
sim.step()
sim.loads()
print(sorted(str(name) for name, count in signatures().items()
             if count != before.get(name)), len(kernel.SPECIALISATIONS))
"""


def test_compile_kernel_leaves_nothing_for_a_run_to_compile():
    """
    After ``compile_kernel`` a live run compiles nothing more (sim_node calls it first).

    In a fresh process: the kernel's dispatchers gain no signature from whole runs with
    both integrators, commands and loads (a first start on a new install compiles for
    up to a minute, which must not happen mid-run).
    """
    result = subprocess.run([sys.executable, '-c', COMPILED_AFTER], capture_output=True,
                            text=True, timeout=600, cwd=REPO)
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.split() == ['[]', '1']  # one option set, compiled before


INLINED_CALLS = """
import re
from herald_sim.model import jit, kernel
jit.NUMBA.config.CACHE_DIR = {cache!r}
from herald_sim.config import load_scenario
from herald_sim.sweep import batch
packed = batch.pack([load_scenario('run02')], batch.Settings())
batch.run_packed(packed)
compiled, _ = packed.option_sets[0]
llvm = next(iter(compiled.run_case.inspect_llvm().values()))
own = re.search(r'define [^\\n]*run_case__options[^\\n]*\\n(.*?)\\n}}\\n', llvm, re.S).group(1)
callees = re.findall(r'call [^@\\n]*@"?_ZN10herald_sim5model6kernel\\d+(\\w+?)__options', own)
print(' '.join(sorted(set(callees) & kernel.INLINED)))
print(own.count('call '))
"""


@pytest.mark.slow
def test_the_run_loop_calls_none_of_the_inlined_functions(tmp_path):
    """
    The compiled run loop (``run_case``, compiled afresh) calls none of ``INLINED``.

    numba's ``forceinline`` (``jit.INLINE_OPTIONS``) must still inline: an upgrade that
    ignored the option would slow every run by a fifth without an error.
    """
    result = subprocess.run([sys.executable, '-c', INLINED_CALLS.format(cache=str(tmp_path))],
                            capture_output=True, text=True, timeout=600, cwd=REPO)
    assert result.returncode == 0, result.stderr[-2000:]
    called, calls = result.stdout.split('\n')[:2]
    assert called == ''
    assert int(calls) > 0  # the regular expression found the run loop's own body
