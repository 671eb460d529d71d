"""Node logic: real nodes from the real parameter file, callbacks called directly (no spinning)."""

import math
from pathlib import Path

import numpy as np
import pytest
import rclpy
from movingmass_interfaces.msg import (
    BeamDeflection,
    GatePulse,
    LoadMass,
    LoadPassage,
    ModalState,
    ShakerCommand,
    ShakerStatus,
)
from rclpy.parameter import Parameter

from movingmass_ros.core import shaker
from movingmass_ros.core.estimator import mode_shape_matrix
from movingmass_ros.nodes.common import EVENT_QOS, PASSAGE, to_time
from movingmass_ros.nodes.controller import ControllerNode
from movingmass_ros.nodes.estimator import EstimatorNode
from movingmass_ros.nodes.light_gate import LightGateNode
from movingmass_ros.nodes.shaker_driver import ShakerDriverNode
from movingmass_ros.nodes.sim_plant import SimPlantNode

RIG = Path(__file__).resolve().parents[2] / 'config' / 'rig.yaml'


@pytest.fixture
def context(ros_domain):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain, args=['--ros-args', '--params-file', str(RIG)])
    yield ctx
    rclpy.try_shutdown(context=ctx)


def _sample(tick, q=(-1e-3, 1e-4, 0.0)):
    w = mode_shape_matrix((0.15, 0.25, 0.35), 0.6, 3) @ np.array(q)
    msg = BeamDeflection(tick=tick, sensor_position=[0.15, 0.25, 0.35], deflection=w.tolist(), valid=[True] * 3,
                         sample_count=[1] * 3)
    msg.header.stamp = to_time(0.015 * tick)
    return msg


def test_estimator_answers_a_repeated_tick_without_stepping_twice(context):
    node = EstimatorNode(context=context)
    node.on_deflection(_sample(0))
    node.on_deflection(_sample(1, q=(-2e-3, 1e-4, 0.0)))
    state = node.core.filter.z.copy()
    first = node.last
    node.on_deflection(_sample(1, q=(-5e-3, 0.0, 0.0)))   # a resend of tick 1 (content ignored)
    np.testing.assert_array_equal(node.core.filter.z, state)
    assert node.last is first and node.last.tick == 1
    np.testing.assert_allclose(node.last.q, [-2e-3, 1e-4, 0.0], atol=1e-15)
    bad = _sample(2)
    bad.sensor_position = [0.1, 0.2, 0.3]
    node.on_deflection(bad)
    assert not node.last.valid and 'differs from the configured' in node.last.status
    node.destroy_node()


def _state(tick, valid=True):
    msg = ModalState(tick=tick, q=[-1e-3, 1e-4, 0.0], q_dot=[-1e-3, 0.0, 0.0], valid=valid, sensor_index=[0, 1, 2])
    msg.header.stamp = to_time(1.0 + 0.015 * tick)
    return msg


def test_controller_follows_passages_modes_and_refuses_bad_parameters(context):
    node = ControllerNode(context=context, parameter_overrides=[Parameter('use_sim_time', value=True)])
    passage = LoadPassage(passage_id=1, valid=True, speed=0.55, mass=0.509, traverse_time=0.6 / 0.55)
    passage.entry_stamp = to_time(1.0)
    node.on_passage(passage)
    node.on_state(_state(10))
    cmd = node.last
    assert cmd.mode == ShakerCommand.MODE_TV and cmd.passage_id == 1
    assert cmd.load_position == pytest.approx(0.15 * 0.55)
    np.testing.assert_allclose(cmd.gain, node.law.schedule.gain(0.509, 0.55, 0.15 / (0.6 / 0.55)))
    assert node.set_parameters([Parameter('controller.mode', value='off')])[0].successful
    node.on_state(_state(11))
    assert node.last.voltage == 0.0 and node.last.mode == ShakerCommand.MODE_OFF
    bad = node.set_parameters([Parameter('controller.mode', value='fast')])[0]
    assert not bad.successful and "controller.mode = 'fast'" in bad.reason
    frozen = node.set_parameters([Parameter('controller.r_weight', value=1.0)])[0]
    assert not frozen.successful  # read-only: the schedule was built with it
    node.set_parameters([Parameter('controller.mode', value='ti')])
    node.on_state(_state(12, valid=False))
    assert node.last.voltage == 0.0 and node.last.reason.startswith('state invalid')
    assert node.stats.invalid == 1 and node.stats.missed == 0
    node.on_state(_state(15))
    assert node.stats.missed == 2   # ticks 13 and 14 never came
    node.destroy_node()


def _receive(context, node, out, count):
    """Spin a listener in the same context until ``count`` messages are in ``out``."""
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    for _ in range(200):
        if len(out) >= count:
            break
        executor.spin_once(timeout_sec=0.05)
    executor.remove_node(node)


def test_light_gate_publishes_passages_with_the_announced_mass(context):
    node = LightGateNode(context=context)
    listener = rclpy.create_node('gate_listener', context=context)
    out = []
    listener.create_subscription(LoadPassage, PASSAGE, out.append, EVENT_QOS)
    node.on_mass(LoadMass(passage_id=0, mass=0.371))
    for gate, t in ((0, 2.0), (1, 2.0 + 0.1 / 0.3)):
        pulse = GatePulse(gate=gate, sequence=1)
        pulse.header.stamp = to_time(t)
        node.on_pulse(pulse)
        node.on_pulse(pulse)  # repeated by a resent tick: ignored
    _receive(context, listener, out, 1)
    assert len(out) == 1 and out[0].valid and out[0].mass == 0.371
    assert out[0].speed == pytest.approx(0.3) and out[0].traverse_time == pytest.approx(2.0)
    reversed_pulse = GatePulse(gate=1, sequence=2)
    reversed_pulse.header.stamp = to_time(5.0)
    node.on_pulse(reversed_pulse)
    _receive(context, listener, out, 2)
    assert len(out) == 2 and not out[-1].valid and 'gate 2 without gate 1' in out[-1].reason
    assert math.isnan(out[-1].mass)
    node.destroy_node()


def test_realtime_plant_publishes_the_ticks_a_late_timer_skipped_in_order(context):
    node = SimPlantNode(context=context, parameter_overrides=[Parameter('clock_mode', value='realtime')])
    sent: list[int] = []
    node.pub_w.publish = lambda msg: sent.append(msg.tick)
    node.state, node.k = 'running', 0
    period = node.period
    node.t0 = node.get_clock().now().nanoseconds * 1e-9 - 1.1 * period     # on time: tick 1 is due
    node.on_realtime_tick()
    assert sent == [1] and node.late == 0
    node.t0 -= 3.0 * period                  # 4.1 periods since t = 0: tick 2 is 2 periods late, ticks 2-4 due
    node.on_realtime_tick()
    assert sent == [1, 2, 3, 4] and node.k == 4 and node.late == 2
    node.destroy_node()



def test_shaker_driver_answers_a_late_command_without_applying_it(context):
    """A command older than the watchdog timeout (a loop running late, a latched backlog) gets a status
    that says so, with the output held; the core's fault bits are the message's."""
    assert (shaker.FAULT_STALE, shaker.FAULT_SATURATED, shaker.FAULT_NONFINITE, shaker.FAULT_BACKEND,
            shaker.FAULT_LATE) == (ShakerStatus.FAULT_STALE_COMMAND, ShakerStatus.FAULT_SATURATED,
                                   ShakerStatus.FAULT_NONFINITE_COMMAND, ShakerStatus.FAULT_BACKEND,
                                   ShakerStatus.FAULT_LATE_COMMAND)
    node = ShakerDriverNode(context=context)
    sent: list[ShakerStatus] = []
    node.pub.publish = sent.append
    now = node.get_clock().now().nanoseconds * 1e-9
    fresh = ShakerCommand(tick=5, voltage=1.5)
    fresh.header.stamp = to_time(now - 0.004)
    late = ShakerCommand(tick=6, voltage=-3.0)
    late.header.stamp = to_time(now - 0.5)
    node.on_command(fresh)
    node.on_command(late)
    assert [(s.tick, s.voltage, s.watchdog) for s in sent] == [(5, 1.5, 0), (6, 1.5, 0)]
    assert not sent[0].faults and sent[1].faults == ShakerStatus.FAULT_LATE_COMMAND
    assert sent[1].command_age >= 0.5 and sent[1].commanded_voltage == 1.5 and node.ignored == 1
    node.destroy_node()
