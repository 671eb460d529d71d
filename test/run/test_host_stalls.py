"""The host-stall probe (movingmass_ros/run/host_stalls.py) sees a stall of its core, and only then."""

import math
import os
import signal
import time

import pytest

from movingmass_ros.run.host_stalls import StallProbe, overlaps


def test_overlaps_is_true_only_for_an_interval_that_shares_time_with_a_stall():
    stalls = [(10.0, 10.1), (20.0, 20.5)]
    assert overlaps(stalls, 9.9, 10.0) and overlaps(stalls, 10.05, 10.06) and overlaps(stalls, 20.4, 21.0)
    assert not overlaps(stalls, 10.11, 19.99) and not overlaps(stalls, 0.0, 9.99) and not overlaps([], 0.0, 1e9)


def test_the_probe_notes_a_stall_of_its_core_as_long_as_it_was(tmp_path):
    with StallProbe(tmp_path) as probe:
        deadline = time.monotonic() + 30.0
        while not all(path.exists() for path in probe.files) and probe.running() and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.2)                               # each probe pinned and on SCHED_FIFO, or given up
        if math.isnan(probe.worst_since(0.0)):
            pytest.skip('SCHED_FIFO is not allowed here: no probe runs (steal alone decides reruns)')
        since = time.time()
        os.kill(probe.procs[0].pid, signal.SIGSTOP)   # what a host stall does to a core's probe
        time.sleep(0.1)
        os.kill(probe.procs[0].pid, signal.SIGCONT)
        while probe.worst_since(since) < 0.08 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert 0.08 <= probe.worst_since(since) < 1.0
        stalled = [(a, b) for a, b in probe.stalls() if b >= since]
        assert any(0.08 <= b - a < 1.0 and overlaps([(a, b)], since, time.time()) for a, b in stalled)
        assert probe.worst_since(time.time() + 1.0) == 0.0        # nothing ends in the future
    assert not probe.running()


def test_a_probe_without_a_directory_removes_its_own_when_stopped():
    with StallProbe() as probe:
        assert probe.directory.is_dir()
    assert not probe.directory.exists() and not probe.running()
