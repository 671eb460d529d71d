"""Plans designed in the worker process: the same plans, a law that runs on while one is designed,
and the replay rule that reproduces such a run."""

import os
import signal
import time

import numpy as np
import pytest

from movingmass_ros.core.beam import Load
from movingmass_ros.core.plant import Scenario
from movingmass_ros.core.preview import PreviewDesign
from movingmass_ros.core.preview_law import NO_LOAD, PLAN_PENDING, PlanRequest, PreviewLaw
from movingmass_ros.core.simulate import passages_of, simulate
from movingmass_ros.runtime.plan_worker import WorkerPlanner


@pytest.fixture(scope='module')
def design(cfg):
    return PreviewDesign(cfg)


@pytest.fixture
def planner(cfg):
    worker = WorkerPlanner(cfg)
    yield worker
    worker.close()


def _worker_pid(planner: WorkerPlanner) -> int:
    return planner.pool.submit(os.getpid).result(timeout=60)


def test_the_worker_designs_the_same_plan_as_the_design_itself(design, planner):
    request = PlanRequest((Load(0.45, 0.4, 0.3),), 0.105, (1,))
    planner.submit(request)
    [(got_request, plan, error)] = planner.collect(wait_for=request)
    assert got_request == request and error == ''
    np.testing.assert_array_equal(plan.gains, design.plan(request.loads, request.t0_s).gains)
    assert planner.ready() and _worker_pid(planner) != os.getpid()


def test_the_worker_ignores_a_terminal_interrupt_and_a_killed_worker_is_replaced(planner):
    pid = _worker_pid(planner)
    os.kill(pid, signal.SIGINT)                     # a Ctrl-C reaches the whole process group
    first = PlanRequest((Load(0.3, 0.55, 0.2),), 0.0, (1,))
    planner.submit(first)
    assert planner.collect(wait_for=first)[0][2] == ''
    os.kill(pid, signal.SIGKILL)
    delivered = []
    for i in range(2, 4):                            # the pool may notice the death at this submit or the next
        request = PlanRequest((Load(0.3, 0.55, 0.2),), 0.0, (i,))
        planner.submit(request)
        delivered += planner.collect(wait_for=request)
        if delivered[-1][1] is not None:
            break
    assert delivered[-1][1] is not None and _worker_pid(planner) != pid


def test_close_ends_the_worker(cfg):
    planner = WorkerPlanner(cfg)
    pid = _worker_pid(planner)
    planner.close()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.05)
    pytest.fail(f'worker {pid} still runs after close()')


def test_a_law_runs_on_while_its_plan_is_designed_and_replay_reproduces_it(cfg, design, planner):
    """In real time the plan comes when the worker has it (here ticks are stepped every 5 ms, so it
    comes a few ticks after its first); the law meanwhile runs the empty-beam law and says so. A law
    that designs at once, holding the plan back while the recorded reason says so, gives the same
    commands."""
    sc = Scenario.single(cfg, 0.45, 0.55)
    data = simulate(cfg, sc, 'none', noise_m=1e-6, seed=3)
    announced = passages_of(cfg, sc.loads)
    valid = [True] * len(cfg.sensors.positions_m)
    live = PreviewLaw(cfg, design, planner)
    assert planner.warm.result(timeout=60)
    recorded = []
    for t, w in zip(data.t, data.w, strict=True):
        recorded.append(live.step(float(t), w, valid, [(d, p) for d, p in announced if d <= t], wait=False))
        time.sleep(0.005)
    reasons = [c.reason for c in recorded]
    assert any(r.startswith(PLAN_PENDING) for r in reasons) and '' in reasons   # pending, then the plan
    replay = PreviewLaw(cfg, design)
    for t, w, cmd in zip(data.t, data.w, recorded, strict=True):
        held = cmd.reason == NO_LOAD or cmd.reason.startswith(PLAN_PENDING)
        again = replay.step(float(t), w, valid, [(d, p) for d, p in announced if d <= t], install=not held)
        assert again.voltage == pytest.approx(cmd.voltage, abs=1e-12)
