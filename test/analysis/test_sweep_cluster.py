"""`movingmass sweep --scheduler` on a real Dask cluster on loopback: a `dask scheduler` and two `dask worker`
processes started here, as a lab would start them on its machines. The rows are byte for byte those of
`--jobs 2`, and a worker killed in the middle of a sweep loses no row (the scheduler runs its tasks again)."""

import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from cli_runs import movingmass  # test/conftest.py puts test/support on the path

from movingmass_ros import params
from movingmass_ros.analysis.sweep import Grid, sweep

pytestmark = pytest.mark.integration
distributed = pytest.importorskip('distributed', reason='dask.distributed is not installed')

DASK = str(Path(sys.executable).parent / 'dask')
GRID_ARGS = ('--mass', '0.261', '0.509', '--speed', '0.3', '0.55', '--control', 'none', 'tv', 'preview',
             '--belief-mass-error', '-0.2', '0.2', '--no-figures')
# Twelve groups (3 masses x 2 speeds x 2 seeds would be 6): enough that one worker is still busy when the
# first result is back and its process is killed.
KILL_GRID = Grid(masses_kg=(0.261, 0.371, 0.509), speeds_m_s=(0.3, 0.55), controls=('tv', 'preview'),
                 mass_errors=(0.0,), speed_errors=(0.0,), sets=(('controller.r_weight', (1e-4, 2e-4)),),
                 seeds=1, noise_m=1e-6)


@pytest.fixture
def cluster(tmp_path):
    """(the scheduler's address, the two worker processes); all stopped at the end."""
    file = tmp_path / 'scheduler.json'
    procs = [subprocess.Popen([DASK, 'scheduler', '--host', '127.0.0.1', '--port', '0', '--no-dashboard',
                               '--scheduler-file', str(file)], stdout=subprocess.DEVNULL,
                              stderr=(tmp_path / 'scheduler.log').open('w'))]
    try:
        for i in range(2):       # no nanny: the worker is the process (killed, it is gone, not restarted)
            procs.append(subprocess.Popen([DASK, 'worker', '--scheduler-file', str(file), '--nthreads', '1',
                                           '--no-nanny', '--no-dashboard', '--name', f'w{i}'],
                                          stdout=subprocess.DEVNULL, stderr=(tmp_path / f'w{i}.log').open('w')))
        with distributed.Client(scheduler_file=str(file), timeout='60s') as client:
            client.wait_for_workers(2, timeout=120)      # registered: no sleep
            address = client.scheduler.address
        yield address, procs[1:]
    finally:       # the workers first: a worker whose scheduler is gone waits 40 s on its connections to close
        for group in (procs[1:], procs[:1]):
            for proc in group:
                proc.send_signal(signal.SIGTERM)
            for proc in group:
                try:
                    proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    proc.kill()


def test_the_cluster_gives_the_rows_of_local_processes_byte_for_byte(cluster, tmp_path, ros_env):
    address, _workers = cluster
    started = time.monotonic()
    movingmass(ros_env, 'sweep', *GRID_ARGS, '--scheduler', address, '--out', tmp_path / 'cluster')
    on_cluster = time.monotonic() - started
    movingmass(ros_env, 'sweep', *GRID_ARGS, '--jobs', '2', '--out', tmp_path / 'local')
    csv = (tmp_path / 'cluster' / 'sweep.csv').read_bytes()
    summary = json.loads((tmp_path / 'cluster' / 'sweep.json').read_text())
    rows = csv.count(b'\n') - 1
    print(f'{summary["passages"]} passages, {rows} rows on the cluster at {address} in '
          f'{on_cluster:.1f} s (the workers import the package on their first task); sweep.csv identical to '
          f'--jobs 2: {csv == (tmp_path / "local" / "sweep.csv").read_bytes()}')
    assert csv == (tmp_path / 'local' / 'sweep.csv').read_bytes()
    assert summary['scheduler'] == address


def _same(a, b) -> bool:
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))


def test_a_worker_killed_mid_sweep_loses_no_row(cluster):
    address, workers = cluster
    cfg = params.load()
    killed: list[tuple[int, int]] = []

    def kill_one(done, total, _what):
        if not killed:           # the first result is back: the other tasks are queued or running
            workers[0].kill()
            killed.append((done, total))

    result = sweep(cfg, KILL_GRID, scheduler=address, progress=kill_one)
    reference = sweep(cfg, KILL_GRID, jobs=2)
    print(f'worker w0 killed (exit {workers[0].wait(timeout=30)}) after {killed[0][0]} of {killed[0][1]} passages; '
          f'{len(result.rows)} rows of {len(reference.rows)}, each equal to the local sweep\'s')
    assert workers[0].returncode == -signal.SIGKILL
    assert len(result.rows) == len(reference.rows) == 12 * 2
    for row, expected in zip(result.rows, reference.rows, strict=True):
        assert row.keys() == expected.keys()
        assert all(_same(row[k], expected[k]) or row[k] == expected[k] for k in row), (row, expected)
