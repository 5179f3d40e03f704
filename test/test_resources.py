"""Tests for herald_sim.config.resources: where the config directory is found."""

import os
from pathlib import Path
import subprocess
import sys

from herald_sim.config import resources
import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent


def make_ament_prefix(prefix, with_config=True):
    """Lay out an ament prefix holding a herald_sim package (marker + share)."""
    marker_dir = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
    marker_dir.mkdir(parents=True)
    (marker_dir / 'herald_sim').touch()
    share = prefix / 'share' / 'herald_sim'
    share.mkdir(parents=True)
    if with_config:
        (share / 'config' / 'scenarios').mkdir(parents=True)
    return share / 'config'


def make_checkout(root):
    """Lay out a fake source checkout: package.xml, config/, herald_sim/config/."""
    (root / 'herald_sim' / 'config').mkdir(parents=True)
    (root / 'package.xml').write_text('<package/>\n')
    (root / 'config' / 'scenarios').mkdir(parents=True)
    return root / 'config'


@pytest.fixture
def isolated(monkeypatch, tmp_path):
    """Remove every real location: no override, empty ament path, no checkout, empty prefix."""
    monkeypatch.delenv(resources.ENV_VAR, raising=False)
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path / 'no_prefix'))
    monkeypatch.setattr(
        resources, '__file__',
        str(tmp_path / 'nowhere' / 'herald_sim' / 'config' / 'resources.py'))
    monkeypatch.setattr(sys, 'prefix', str(tmp_path / 'no_sys_prefix'))
    return tmp_path


def test_env_override_wins(isolated, monkeypatch):
    make_ament_prefix(isolated / 'prefix')
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(isolated / 'prefix'))
    override = isolated / 'override'
    override.mkdir()
    monkeypatch.setenv(resources.ENV_VAR, str(override))
    assert resources.config_dir() == override.resolve()


def test_env_override_must_exist(isolated, monkeypatch):
    monkeypatch.setenv(resources.ENV_VAR, str(isolated / 'missing'))
    with pytest.raises(FileNotFoundError, match=resources.ENV_VAR):
        resources.config_dir()


def test_empty_env_override_is_ignored(isolated, monkeypatch):
    config = make_ament_prefix(isolated / 'prefix')
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(isolated / 'prefix'))
    monkeypatch.setenv(resources.ENV_VAR, '')
    assert resources.config_dir() == config.resolve()


def test_ament_index_before_source_checkout(isolated, monkeypatch):
    config = make_ament_prefix(isolated / 'prefix')
    checkout = make_checkout(isolated / 'checkout')
    monkeypatch.setattr(
        resources, '__file__', str(checkout.parent / 'herald_sim' / 'config' / 'resources.py'))
    # The first prefix on AMENT_PREFIX_PATH that holds the package wins.
    monkeypatch.setenv(
        'AMENT_PREFIX_PATH', os.pathsep.join([str(isolated / 'empty'), str(isolated / 'prefix')]))
    assert resources.config_dir() == config.resolve()


def test_ament_share_without_config_falls_back_to_checkout(isolated, monkeypatch):
    make_ament_prefix(isolated / 'prefix', with_config=False)
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(isolated / 'prefix'))
    checkout = make_checkout(isolated / 'checkout')
    monkeypatch.setattr(
        resources, '__file__', str(checkout.parent / 'herald_sim' / 'config' / 'resources.py'))
    assert resources.config_dir() == checkout.resolve()


def test_unset_ament_prefix_path_falls_back_to_checkout(isolated, monkeypatch):
    monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)
    checkout = make_checkout(isolated / 'checkout')
    monkeypatch.setattr(
        resources, '__file__', str(checkout.parent / 'herald_sim' / 'config' / 'resources.py'))
    assert resources.config_dir() == checkout.resolve()


def test_no_ament_index_python(isolated, monkeypatch):
    make_ament_prefix(isolated / 'prefix')
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(isolated / 'prefix'))
    monkeypatch.setitem(sys.modules, 'ament_index_python.packages', None)
    checkout = make_checkout(isolated / 'checkout')
    monkeypatch.setattr(
        resources, '__file__', str(checkout.parent / 'herald_sim' / 'config' / 'resources.py'))
    assert resources.config_dir() == checkout.resolve()


def test_config_dir_beside_package_needs_package_xml(isolated, monkeypatch):
    # site-packages/config next to an installed herald_sim is not a checkout.
    site = isolated / 'site-packages'
    (site / 'herald_sim' / 'config').mkdir(parents=True)
    (site / 'config').mkdir()
    monkeypatch.setattr(resources, '__file__',
                        str(site / 'herald_sim' / 'config' / 'resources.py'))
    with pytest.raises(FileNotFoundError):
        resources.config_dir()


def test_sys_prefix_share_is_last(isolated, monkeypatch):
    prefix_config = isolated / 'no_sys_prefix' / 'share' / 'herald_sim' / 'config'
    prefix_config.mkdir(parents=True)
    assert resources.config_dir() == prefix_config.resolve()
    checkout = make_checkout(isolated / 'checkout')
    monkeypatch.setattr(
        resources, '__file__', str(checkout.parent / 'herald_sim' / 'config' / 'resources.py'))
    assert resources.config_dir() == checkout.resolve()


def test_not_found_names_every_place(isolated):
    with pytest.raises(FileNotFoundError) as info:
        resources.config_dir()
    message = str(info.value)
    assert resources.ENV_VAR in message
    assert 'ament index' in message
    assert str(isolated / 'nowhere' / 'config') in message
    assert str(isolated / 'no_sys_prefix' / 'share' / 'herald_sim' / 'config') in message


@pytest.fixture
def scenarios(isolated, monkeypatch):
    """Config dir (via the override) with two scenarios."""
    config = isolated / 'cfg'
    (config / 'scenarios').mkdir(parents=True)
    for name in ('run02', 'accident1987'):
        (config / 'scenarios' / (name + '.yaml')).write_text('name: {}\n'.format(name))
    (config / 'scenarios' / 'notes.txt').write_text('not a scenario\n')
    monkeypatch.setenv(resources.ENV_VAR, str(config))
    return config / 'scenarios'


def test_scenario_by_name(scenarios):
    assert resources.scenario_path('run02') == (scenarios / 'run02.yaml').resolve()
    assert resources.scenario_path('run02.yaml') == (scenarios / 'run02.yaml').resolve()


def test_scenario_by_path(scenarios, tmp_path, monkeypatch):
    own = tmp_path / 'elsewhere' / 'my.yaml'
    own.parent.mkdir()
    own.write_text('name: mine\n')
    assert resources.scenario_path(str(own)) == own.resolve()
    monkeypatch.chdir(own.parent)
    assert resources.scenario_path('my.yaml') == own.resolve()


def test_existing_file_path_beats_scenario_name(scenarios, tmp_path, monkeypatch):
    local = tmp_path / 'cwd'
    local.mkdir()
    (local / 'run02').write_text('local file\n')
    monkeypatch.chdir(local)
    assert resources.scenario_path('run02') == (local / 'run02').resolve()


def test_unknown_scenario_lists_available(scenarios):
    with pytest.raises(FileNotFoundError) as info:
        resources.scenario_path('run99')
    message = str(info.value)
    assert 'run99' in message
    assert 'accident1987, run02' in message
    assert 'notes' not in message
    assert resources.scenario_names() == ['accident1987', 'run02']


def test_missing_path_like_argument_is_not_a_name(scenarios):
    with pytest.raises(FileNotFoundError, match='available: accident1987, run02'):
        resources.scenario_path('some/dir/run02.yaml')


def test_scenario_without_config_dir(isolated):
    with pytest.raises(FileNotFoundError):
        resources.scenario_path('run02')


def test_real_checkout_config():
    """In this checkout (editable install, venv prefix has no herald_sim) config/ is found."""
    env = dict(os.environ)
    env.pop(resources.ENV_VAR, None)
    code = 'from herald_sim.config import config_dir; print(config_dir())'
    out = subprocess.run(
        [sys.executable, '-c', code], env=env, cwd=str(REPO_ROOT),
        capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    found = Path(out.stdout.strip())
    # Either the checkout itself or an ament prefix someone put on AMENT_PREFIX_PATH.
    if 'share' not in found.parts:
        assert found == (REPO_ROOT / 'config').resolve()


def test_import_does_not_load_rclpy():
    code = ('import sys, herald_sim.config; '
            'sys.exit(1 if {"rclpy", "matplotlib", "rosbags"} & set(sys.modules) else 0)')
    out = subprocess.run(
        [sys.executable, '-c', code], cwd=str(REPO_ROOT),
        capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr or 'herald_sim.config imported rclpy or plotting'


@pytest.mark.parametrize('given', ['a' * 5000, 'a/' * 3000, 'run\x0002', 'run02\udcff',
                                   '../scenarios/run02', '/etc', ''])
def test_bad_names_are_not_found_without_os_errors(scenarios, given):
    """Over-long, NUL-bearing or path-like names are not found (no ENAMETOOLONG escapes)."""
    with pytest.raises(FileNotFoundError) as info:
        resources.scenario_path(given)
    assert 'available: accident1987, run02' in str(info.value)
    assert 'a' * 41 not in str(info.value)
