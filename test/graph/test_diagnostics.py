"""/diagnostics from the running graph: every node reports one status a second with its key values; when the
sensor stream stops, the estimator's status turns ERROR within a second and STALE once the stream is gone,
and the controller says why it commands 0 V. The simulated graph runs in real time (a stopped stream needs
the wall clock); this process listens beside the graph's own observer."""

import itertools
import math
import statistics
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from movingmass_interfaces.msg import BeamDeflection

from movingmass_ros import params
from movingmass_ros.core.health import STREAM_ERROR_TICKS, STREAM_STALE_S
from movingmass_ros.nodes.common import DEFLECTION, STREAM_QOS
from movingmass_ros.run.graph import run_graph
from movingmass_ros.scenario import scenario_from_dict

pytestmark = [pytest.mark.integration, pytest.mark.realtime]

STOP_AT_S = 1.0          # the lasers stop for good at this scenario time
NODES = {'sim_plant', 'estimator', 'controller', 'shaker_driver', 'light_gate', 'recorder'}
KEYS = {'controller': {'mode', 'missed deadlines', 'plan worker'}, 'shaker_driver': {'voltage [V]', 'watchdog'},
        'recorder': {'bag', 'messages dropped', 'free disk [bytes]'}, 'estimator': {'samples/s', 'refused samples'},
        'sim_plant': {'phase', 'late ticks'}, 'light_gate': {'passages', 'rejected'}}


def _run(cfg, ros_domain, tmp_path):
    doc = {'loads': [{'mass_kg': 0.371, 'speed_m_s': 0.5, 'entry_s': 0.5}], 't_after_s': 4.0,
           'faults': {'sensors': [{'kind': 'stop', 'start_s': STOP_AT_S, 'duration_s': math.inf}]}}
    statuses: list[tuple[float, DiagnosticStatus]] = []
    samples: list[float] = []
    subscriptions: list = []

    def hook(observer, _processes):
        if not subscriptions:
            subscriptions.append(observer.create_subscription(
                DiagnosticArray, '/diagnostics',
                lambda msg: statuses.extend((time.monotonic(), s) for s in msg.status), 50))
            subscriptions.append(observer.create_subscription(
                BeamDeflection, DEFLECTION, lambda _msg: samples.append(time.monotonic()), STREAM_QOS))

    run_graph(cfg, scenario_from_dict(doc, cfg), lockstep=False, domain=ros_domain, run_dir=tmp_path / 'run',
              record_root=tmp_path / 'bags', hook=hook)
    return statuses, samples


def test_every_node_reports_a_status_a_second_and_a_stopped_stream_turns_the_estimator_error_then_stale(
        ros_domain, tmp_path):
    cfg = params.load()
    statuses, samples = _run(cfg, ros_domain, tmp_path)
    by_node: dict[str, list[tuple[float, DiagnosticStatus]]] = {}
    for t, s in statuses:
        by_node.setdefault(s.name, []).append((t, s))
    assert set(by_node) >= NODES, sorted(by_node)
    for name in NODES:
        times = [t for t, _s in by_node[name]]
        period = statistics.median(b - a for a, b in itertools.pairwise(times))
        assert 0.9 <= period <= 1.1, (name, period)                     # 1 Hz, as diagnostic_updater
        keys = set().union(*({kv.key for kv in s.values} for _t, s in by_node[name]))
        assert KEYS[name] <= keys and 'failed callbacks' in keys, (name, sorted(keys))
        assert all(s.hardware_id for _t, s in by_node[name]), name
    assert samples, 'no sample reached this process'
    last = max(samples)
    estimator = [(t - last, s.level[0], s.message) for t, s in by_node['estimator']]
    assert any(level == DiagnosticStatus.OK[0] for age, level, _m in estimator if age < 0), estimator
    error_from = STREAM_ERROR_TICKS * cfg.controller.period_s + 0.05     # the status's own age rule, with slack
    errors = [age for age, level, _m in estimator if level == DiagnosticStatus.ERROR[0]]
    assert errors and min(errors) <= 1.0 + error_from, estimator               # ERROR within a second
    assert all(level == DiagnosticStatus.ERROR[0] for age, level, _m in estimator
               if error_from < age < STREAM_STALE_S - 0.05), estimator
    stale = [(age, m) for age, level, m in estimator if level == DiagnosticStatus.STALE[0] and age > 0]
    assert stale and min(age for age, _m in stale) >= STREAM_STALE_S - 0.05, estimator
    assert all(m.startswith('no sample for') for _age, m in stale), stale
    controller = [(t - last, s.level[0], s.message) for t, s in by_node['controller'] if t - last > 1.0]
    said = [level == DiagnosticStatus.ERROR[0] and 'no modal state' in m for _age, level, m in controller]
    assert said and all(said), controller
