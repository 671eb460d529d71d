"""Test-wide environment: DDS stays on loopback, every test that starts nodes gets its own domain."""

import contextlib
import fcntl
import itertools
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import pytest
from _pytest.runner import runtestprotocol  # the test protocol, as pytest-rerunfailures calls it

from movingmass_ros.dds import use_profile
from movingmass_ros.run import domains
from movingmass_ros.run.host_stalls import STALL_S, StallProbe

# Before anything imports rclpy: no DDS traffic may leave loopback on these machines.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 200 + 1))
# pytest-xdist workers (make test runs two) take turns in one sequence of domains: gw0 the even, gw1 the odd.
_WORKER = int(os.environ.get('PYTEST_XDIST_WORKER', 'gw0')[2:])
_WORKERS = int(os.environ.get('PYTEST_XDIST_WORKER_COUNT', '1'))
os.environ.setdefault('ROS_LOG_DIR', tempfile.mkdtemp(prefix='movingmass-roslog-'))
# sim-runs of the session share their gain schedules (keyed by the configuration's hash): 2 s each else.
os.environ.setdefault('MOVINGMASS_TEST_SCHEDULE_CACHE', tempfile.mkdtemp(prefix='movingmass-schedules-'))
use_profile(os.environ)      # as every process of the package: config/fastdds.xml

# Shared helpers of the tests (sample messages, the talker process, the host's steal).
sys.path.insert(0, str(Path(__file__).parent / 'support'))
from hang_watch import HangWatch  # noqa: E402  (test/support, just put on the path)
from host_cpu import cpu_times, stolen_share  # noqa: E402

_BASE_DOMAIN = int(os.environ['ROS_DOMAIN_ID'])
_domains = itertools.count()


def _next_domain() -> int:
    """A DDS domain id no other test of this session uses, in any worker (1..232, the range Fast DDS's default
    port map allows; stride 7 is prime to 232, so 232 runs pass before one comes back), and that no other
    process on this machine holds now (``run.domains``: another suite's or sim-run's runs)."""
    for _ in range(232):
        domain = (_BASE_DOMAIN + 7 * (next(_domains) * _WORKERS + _WORKER)) % 232 + 1
        if not domains.in_use(domain):
            return domain
    raise RuntimeError('every DDS domain is in use on this machine')


@contextlib.contextmanager
def _claimed_domain():
    """A domain of this session's sequence, claimed machine-wide while the block runs (another suite that
    draws it skips it)."""
    while True:
        domain = _next_domain()
        if domains.claim(domain):
            break
    try:
        yield domain
    finally:
        domains.release(domain)


def _child_env(domain: int) -> dict[str, str]:
    """What sim-run gives its node processes (loopback discovery, this domain, the DDS profile)."""
    from movingmass_ros.run.launcher import ros_environment

    return ros_environment(domain)


@pytest.fixture(scope='session')
def cfg():
    """The rig's configuration (config/rig.yaml)."""
    from movingmass_ros import params

    return params.load()


@pytest.fixture(scope='session')
def next_domain():
    """A function that gives each run of a fixture that starts many a domain: None, so that each run claims
    a free one of its own (``run.graph.run_graph``: machine-wide, for the run's duration)."""
    return lambda: None


@pytest.fixture
def ros_domain():
    """A DDS domain id of this test alone, claimed machine-wide for the test."""
    with _claimed_domain() as domain:
        yield domain


@pytest.fixture
def ros_env(ros_domain: int) -> dict[str, str]:
    """Environment for child processes that start ROS nodes in this test's domain."""
    return _child_env(ros_domain)


@pytest.fixture(scope='module')
def module_ros_env():
    """Like ros_env, for a module's shared fixtures (a domain of the module alone, claimed for it)."""
    with _claimed_domain() as domain:
        yield _child_env(domain)


def pytest_collection_modifyitems(items):
    """The modules marked slow first (pytest-xdist hands out whole files in this order, see tools/test.sh):
    the longest work starts first and the short files fill in, so neither worker waits for the other."""
    slow = {item.path for item in items if item.get_closest_marker('slow')}
    items.sort(key=lambda item: item.path not in slow)


def pytest_configure(config):
    config.pluginmanager.register(HangWatch(config), 'hang_watch')


RERUN_STEAL = 0.05
"""A real-time test that fails while the host took at least this share of the CPU time (steal) runs once
more. Idle, the host takes 0-3 % here; every real-time failure on this machine without a cause in the
package came with 12-41 % (docs/roscli.md). A defect fails the second run too; the first is reported.

The same when the host stalled a core for STALL_S (5 ms) or more during the test (movingmass_ros/run/host_stalls.py:
a SCHED_FIFO probe per core woke that late; idle, at most 2.7 ms in 90 s). A third of a tick: the tightest
deadline (0 V within 2 ticks of a stopped stream, 1.3-1.6 ticks measured) has 6-10 ms of margin, and the
100 ms stalls that the host takes on a busy machine add only about 1 % of steal to a test of minutes."""

_probe: list[StallProbe] = []


def _stall_probe() -> StallProbe:
    """The session's probe, started by the first real-time test (phase 1 has none)."""
    if not _probe:
        _probe.append(StallProbe())
    return _probe[0]


def pytest_unconfigure(config):
    for probe in _probe:
        probe.stop()


def _host_stalled(stolen: float, stall_s: float) -> str:
    """Why a failed real-time test runs again ('' if it does not)."""
    if stolen >= RERUN_STEAL:
        return f'{100 * stolen:.0f} % of the CPU time stolen by the host: run again'
    if stall_s >= STALL_S:
        return f'the host stalled a core for {stall_s * 1e3:.0f} ms ({100 * stolen:.1f} % steal): run again'
    return ''


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_protocol(item, nextitem):
    """Run a ``realtime`` test; once more if it failed while the host stole RERUN_STEAL or more of the CPU
    or stalled a core for STALL_S or more."""
    if item.get_closest_marker('realtime') is None:
        return None
    probe = _stall_probe()
    item.ihook.pytest_runtest_logstart(nodeid=item.nodeid, location=item.location)
    before, since = cpu_times(), time.time()
    reports = runtestprotocol(item, nextitem=nextitem, log=False)
    why = _host_stalled(stolen_share(before), probe.worst_since(since))
    if any(r.failed for r in reports) and why:
        for r in reports:
            if r.failed:
                r.outcome = 'rerun'
                r.sections.append(('host', why))
            item.ihook.pytest_runtest_logreport(report=r)
        reports = runtestprotocol(item, nextitem=nextitem, log=False)
    for r in reports:
        item.ihook.pytest_runtest_logreport(report=r)
    item.ihook.pytest_runtest_logfinish(nodeid=item.nodeid, location=item.location)
    return True


def pytest_report_teststatus(report):
    if report.outcome == 'rerun':
        return 'rerun', 'R', ('RERUN', {'yellow': True})
    return None


def pytest_terminal_summary(terminalreporter):
    """Each real-time test that ran again: what its first run measured, and what the host did."""
    reruns = terminalreporter.stats.get('rerun', [])
    if reruns:
        terminalreporter.section('real-time tests run again after a host stall')
        for r in reruns:
            host = dict(r.sections).get('host', '')
            first = next((line for line in r.longreprtext.splitlines() if line.startswith('E ')), '')
            terminalreporter.line(f'{r.nodeid}: {host}; first run: {first[1:].strip()[:300]}')


def _made_once(tmp_path_factory, name: str, make):
    """A session fixture's value made once for every xdist worker of the run: the first to ask makes it
    (``make(directory)``, JSON-able) under a lock, the others read it from the workers' shared base directory."""
    base = tmp_path_factory.getbasetemp()
    if 'PYTEST_XDIST_WORKER' in os.environ:
        base = base.parent                   # pytest-N/, the parent of every worker's popen-gwK/
    done = base / f'{name}.json'
    with (base / f'{name}.lock').open('w') as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if done.exists():
            return json.loads(done.read_text())
        value = make(base / name)
        done.write_text(json.dumps(value))
        return value


@pytest.fixture(scope='session')
def recorded_runs(tmp_path_factory) -> dict[str, dict]:
    """Recorded sim-runs (lockstep) of 0.509 kg at 0.55 m/s under no control, time-invariant, time-varying
    and preview control: mode -> sim-run's JSON result (its 'bag' is the bag). Made once per make test,
    whichever worker asks first. The nodes share one process (a third of the CPU of a process each, and
    test_sim_run shows both give the same run); the series tests record with a process per node."""
    from cli_runs import sim_run

    def record(directory: Path) -> dict[str, dict]:
        env = _child_env(_next_domain())
        runs = {c: sim_run(env, directory / 'runs', '--mass', '0.509', '--speed', '0.55', '--control', c,
                        '--single-process')
                for c in ('none', 'ti', 'tv', 'preview')}
        for run in runs.values():
            assert run['recorder_error'] == '' and run['missed_ticks'] == 0
        return runs

    return _made_once(tmp_path_factory, 'recorded_runs', record)
