"""
Shared fixtures: private ROS domains, node processes, a probe node, and cached runs.

pytest finds them here by name; no test imports them.
"""

import fcntl
import os
from pathlib import Path
import signal
import subprocess
import time
from typing import Callable, Iterator

from herald_sim.ros.replay import NodeProcesses, private_domain, ros_environment
from herald_sim.sweep.batch import warm_up
from herald_sim_testing.domain_node import DomainNode
import pytest
import rclpy

DISCOVERY_TIMEOUT_S = 10.0


def pytest_configure(config) -> None:
    """
    Give this process (and so every child it starts) Python's own SIGINT handler.

    A suite started in the background of a script (``bash scripts/test.sh &``) inherits
    SIGINT ignored, and an ignored signal passes to every child: the tests that stop a
    sweep or a node with Ctrl-C would test nothing but that inheritance.
    """
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture
def domain_id(monkeypatch) -> Iterator[int]:
    """
    Return a ROS_DOMAIN_ID reserved for this test on this host; keep DDS on this host.

    Reserved (``domain_coordinator``, as ``herald-sim replay --isolated`` does), not drawn
    at random: two pytest workers, or a test and an isolated replay, in one domain see
    each other's nodes (a foreign /clock, a second simulator).
    """
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    with private_domain() as reserved:
        yield reserved


@pytest.fixture
def context(domain_id: int) -> Iterator[rclpy.Context]:
    """Return an rclpy context of the test's private domain (shut down after)."""
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        yield context
    finally:
        rclpy.shutdown(context=context)


@pytest.fixture
def nodes(domain_id: int) -> Iterator[NodeProcesses]:
    """Node processes in the test's domain, stopped and reaped when the test ends."""
    with NodeProcesses(ros_environment(domain_id)) as processes:
        yield processes


class Probe(DomainNode):
    """A node of the test process in the test's domain, failing the test on a timeout."""

    def __init__(self, domain_id: int) -> None:
        super().__init__('test_probe', domain_id)

    def spin_until(self, done: Callable[[], bool], timeout_s: float = DISCOVERY_TIMEOUT_S,
                   what: str = 'the condition') -> None:
        """Spin until ``done()``; fail the test after ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while not done():
            if time.monotonic() > deadline:
                pytest.fail(f'timed out after {timeout_s} s waiting for {what}')
            self.executor.spin_once(timeout_sec=0.05)

    def call(self, client, request, timeout_s: float = DISCOVERY_TIMEOUT_S):
        """Call a service (waiting for it first) and return the response."""
        self.spin_until(client.service_is_ready, timeout_s, f'service {client.srv_name}')
        future = client.call_async(request)
        self.spin_until(future.done, timeout_s, f'the answer of {client.srv_name}')
        return future.result()


@pytest.fixture
def probe(domain_id: int) -> Iterator[Probe]:
    """Return a probe node in the test's domain (destroyed after the test)."""
    node = Probe(domain_id)
    try:
        yield node
    finally:
        node.close()


SMALL_DISK_SIZE = '1500k'


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """Return a small file system (a 1.5 MB tmpfs, root only), unmounted after the test."""
    disk = tmp_path / 'disk'
    disk.mkdir()
    mount = ['mount', '-t', 'tmpfs', '-o', f'size={SMALL_DISK_SIZE}', 'tmpfs', str(disk)]
    if os.geteuid() != 0 or subprocess.run(mount, capture_output=True).returncode != 0:
        pytest.skip('mounting a tmpfs needs root (the RLIMIT_FSIZE test covers the rest)')
    try:
        yield disk
    finally:
        subprocess.run(['umount', str(disk)], check=True)


@pytest.fixture(scope='session', autouse=True)
def compiled_kernel(tmp_path_factory) -> None:
    """
    Compile the model kernel once for the whole test run, before the first test.

    numba caches it beside the package: the first worker process compiles while the
    others wait on a lock, then load the cache.
    """
    lock = tmp_path_factory.getbasetemp().parent / 'herald_kernel.lock'
    with open(lock, 'w') as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        warm_up()
