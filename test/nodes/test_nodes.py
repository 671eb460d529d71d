"""Node logic: real nodes from the real parameter file, callbacks called directly (no spinning)."""

import math
import threading
import time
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
    NodeReady,
    ShakerCommand,
    ShakerStatus,
    SimStart,
)
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from movingmass_ros import params
from movingmass_ros.auth import Authenticator, load_key
from movingmass_ros.core import shaker
from movingmass_ros.core.estimator import mode_shape_matrix
from movingmass_ros.core.pacing import Phase
from movingmass_ros.nodes.common import (
    COMMAND,
    DEFLECTION,
    EVENT_QOS,
    GATE_PULSE,
    MASS,
    MODAL_STATE,
    PASSAGE,
    START,
    STATUS,
    STREAM_QOS,
    to_time,
)
from movingmass_ros.nodes.controller import ControllerNode
from movingmass_ros.nodes.estimator import EstimatorNode
from movingmass_ros.nodes.light_gate import LightGateNode
from movingmass_ros.nodes.shaker_driver import ShakerDriverNode
from movingmass_ros.nodes.sim_plant import SimPlantNode

pytestmark = pytest.mark.integration     # real nodes in one process, DDS on loopback

RIG = Path(__file__).resolve().parents[2] / 'config' / 'rig.yaml'


@pytest.fixture
def key_file(tmp_path):
    return tmp_path / 'control.key'


@pytest.fixture
def sign(key_file):
    """Signs an injected message as the graph's own nodes do (the test is a tool holding the key)."""
    auth = Authenticator(load_key(str(key_file)))
    return lambda topic, msg: auth.sign(topic, msg)


@pytest.fixture
def context(ros_domain, key_file):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain, args=['--ros-args', '--params-file', str(RIG), '-p',
                                                        f'security.key_file:={key_file}'])
    yield ctx
    rclpy.try_shutdown(context=ctx)


def _set_clock(node, t_s):
    """The sim time of a use_sim_time node, as a /clock message would set it."""
    node._time_source.clock_callback(Clock(clock=to_time(t_s)))


def _callbacks_only(driver):
    """A shaker driver whose statuses are only its answers to the commands a test calls it with: its
    watchdog thread (a test of its own) stopped before it reports anything."""
    driver.watchdog.stop()
    return driver


def _passage(cfg_gates, entry_s, speed, mass, passage_id=1):
    """The LoadPassage the light gate announces for a load that enters at entry_s (decided at gate 2)."""
    t2 = entry_s - cfg_gates.distance_to_beam_m / speed
    msg = LoadPassage(passage_id=passage_id, valid=True, speed=speed, mass=mass, traverse_time=0.6 / speed)
    msg.gate_first_stamp, msg.gate_second_stamp = to_time(t2 - cfg_gates.spacing_m / speed), to_time(t2)
    msg.header.stamp, msg.entry_stamp, msg.exit_stamp = to_time(t2), to_time(entry_s), to_time(entry_s + 0.6 / speed)
    return msg


def _sample(tick, q=(-1e-3, 1e-4, 0.0)):
    w = mode_shape_matrix((0.15, 0.25, 0.35), 0.6, 3) @ np.array(q)
    msg = BeamDeflection(tick=tick, sensor_position=[0.15, 0.25, 0.35], deflection=w.tolist(), valid=[True] * 3,
                         sample_count=[1] * 3)
    msg.header.stamp = to_time(0.015 * tick)
    return msg


def test_estimator_answers_a_repeated_tick_without_stepping_twice(context, sign):
    node = EstimatorNode(context=context)
    node.on_deflection(sign(DEFLECTION, _sample(0)))
    node.on_deflection(sign(DEFLECTION, _sample(1, q=(-2e-3, 1e-4, 0.0))))
    state = node.core.filter.z.copy()
    first = node.last
    node.on_deflection(sign(DEFLECTION, _sample(1, q=(-5e-3, 0.0, 0.0))))   # a resend of tick 1 (content ignored)
    np.testing.assert_array_equal(node.core.filter.z, state)
    assert node.last is first and node.last.tick == 1
    np.testing.assert_allclose(node.last.q, [-2e-3, 1e-4, 0.0], atol=1e-15)
    bad = _sample(2)
    bad.sensor_position = [0.1, 0.2, 0.3]
    node.on_deflection(sign(DEFLECTION, bad))
    assert not node.last.valid and 'differs from the configured' in node.last.status
    node.destroy_node()


def _state(tick, valid=True):
    msg = ModalState(tick=tick, q=[-1e-3, 1e-4, 0.0], q_dot=[-1e-3, 0.0, 0.0], valid=valid, sensor_index=[0, 1, 2])
    msg.header.stamp = to_time(1.0 + 0.015 * tick)
    return msg


def test_controller_follows_passages_modes_and_refuses_bad_parameters(context, sign):
    node = ControllerNode(context=context, parameter_overrides=[Parameter('use_sim_time', value=True)])
    _set_clock(node, 0.95)
    node.on_passage(sign(PASSAGE, _passage(params.load().light_gates, 1.0, 0.55, 0.509)))
    _set_clock(node, 1.15)
    node.on_state(sign(MODAL_STATE, _state(10)))
    cmd = node.last
    assert cmd.mode == ShakerCommand.MODE_TV and cmd.passage_id == 1
    assert cmd.load_position == pytest.approx(0.15 * 0.55)
    np.testing.assert_allclose(cmd.gain, node.loop.laws.law.schedule.gain(0.509, 0.55, 0.15 / (0.6 / 0.55)))
    assert node.set_parameters([Parameter('controller.mode', value='none')])[0].successful
    node.on_state(sign(MODAL_STATE, _state(11)))
    assert node.last.voltage == 0.0 and node.last.mode == ShakerCommand.MODE_NONE
    bad = node.set_parameters([Parameter('controller.mode', value='fast')])[0]
    assert not bad.successful and "controller.mode = 'fast'" in bad.reason
    yaml_off = node.set_parameters([Parameter('controller.mode', value=False)])[0]   # `ros2 param set ... off`
    assert not yaml_off.successful and 'YAML 1.1' in yaml_off.reason and node.mode == 'none'
    frozen = node.set_parameters([Parameter('controller.r_weight', value=1.0)])[0]
    assert not frozen.successful  # read-only: the schedule was built with it
    node.set_parameters([Parameter('controller.mode', value='ti')])
    node.on_state(sign(MODAL_STATE, _state(12, valid=False)))
    assert node.last.voltage == 0.0 and node.last.reason.startswith('state invalid')
    assert node.loop.stats.invalid == 1 and node.loop.stats.missed == 0
    node.on_state(sign(MODAL_STATE, _state(15)))
    assert node.loop.stats.missed == 2   # ticks 13 and 14 never came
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


def test_light_gate_publishes_passages_with_the_announced_mass(context, sign):
    node = LightGateNode(context=context)
    listener = rclpy.create_node('gate_listener', context=context)
    out = []
    listener.create_subscription(LoadPassage, PASSAGE, out.append, EVENT_QOS)
    node.on_mass(LoadMass(passage_id=0, mass=5.0))                 # unsigned (ros2 topic pub): refused
    assert node.mass_intake.refused == 1 and math.isnan(node.next_mass)
    node.on_mass(sign(MASS, LoadMass(passage_id=0, mass=0.371)))
    for gate, t in ((0, 2.0), (1, 2.0 + 0.1 / 0.3)):
        pulse = GatePulse(gate=gate, sequence=1)
        pulse.header.stamp = to_time(t)
        node.on_pulse(sign(GATE_PULSE, pulse))
        node.on_pulse(pulse)  # repeated by a resent tick: ignored
    _receive(context, listener, out, 1)
    assert len(out) == 1 and out[0].valid and out[0].mass == 0.371
    assert out[0].speed == pytest.approx(0.3) and out[0].traverse_time == pytest.approx(2.0)
    reversed_pulse = GatePulse(gate=1, sequence=2)
    reversed_pulse.header.stamp = to_time(5.0)
    node.on_pulse(sign(GATE_PULSE, reversed_pulse))
    _receive(context, listener, out, 2)
    assert len(out) == 2 and not out[-1].valid and 'gate 2 without gate 1' in out[-1].reason
    assert math.isnan(out[-1].mass)
    node.destroy_node()


def test_the_light_gate_is_a_managed_node_that_announces_only_while_active(context, sign):
    """autostart false: unconfigured, not ready, pulses ignored; configured and active: a passage; deactivated:
    a pulse pair is ignored again and a half-seen pair is forgotten (no stale passage on reactivation)."""
    node = LightGateNode(context=context, parameter_overrides=[Parameter('autostart', value=False)])
    listener = rclpy.create_node('gate_listener', context=context)
    out = []
    listener.create_subscription(LoadPassage, PASSAGE, out.append, EVENT_QOS)

    def pulses(t0, gates=(0, 1)):
        for gate in gates:
            pulse = GatePulse(gate=gate, sequence=round(t0))
            pulse.header.stamp = to_time(t0 + gate * 0.1 / 0.3)
            node.on_pulse(sign(GATE_PULSE, pulse))

    assert not node.active and 'active (lifecycle)' in node.inputs.waiting_for()
    pulses(2.0)
    assert node.detector.passages == 0
    node.trigger_configure()
    node.trigger_activate()
    assert node.active and 'active (lifecycle)' not in node.inputs.waiting_for()
    pulses(4.0)
    _receive(context, listener, out, 1)
    assert len(out) == 1 and out[0].valid and out[0].passage_id == 1
    pulses(6.0, gates=(0,))                                   # gate 1 seen, then deactivated
    node.trigger_deactivate()
    pulses(8.0)
    node.trigger_activate()
    pulses(10.0, gates=(1,))                                  # gate 2 alone: rejected, not paired with 6.0
    _receive(context, listener, out, 2)
    assert len(out) == 2 and not out[-1].valid and 'gate 2 without gate 1' in out[-1].reason
    node.destroy_node()
    listener.destroy_node()


def test_the_plant_starts_only_on_an_authentic_start_and_integrates_only_the_latest_status(context, sign):
    """A stray /sim/start (latched, from ros2 topic pub) set the plant going before the graph was ready; a
    genuine status copied off the topic and sent again put an old voltage on the plant."""
    node = SimPlantNode(context=context, parameter_overrides=[Parameter('wait_for_start', value=True)])
    node.on_start(SimStart())
    assert not node.start_signal and node.start_intake.refused == 1
    node.on_start(sign(START, SimStart()))
    assert node.start_signal
    for tick, volts in ((5, 1.5), (3, 2.5)):
        node.on_status(sign(STATUS, ShakerStatus(tick=tick, voltage=volts)))
    assert node.voltage == 1.5 and node.status_intake.refused == 1
    node.on_status(sign(STATUS, ShakerStatus(tick=5, voltage=1.25)))     # the watchdog's status of the same tick
    assert node.voltage == 1.25
    node.destroy_node()


def test_the_readiness_board_takes_only_authentic_reports(context, sign):
    """A forged 'ready' for every node released the plant before the controller was."""
    from movingmass_ros.nodes.readiness import GRAPH_READY, ReadinessBoard

    node = SimPlantNode(context=context)
    board = ReadinessBoard(node, node.auth)
    board._on_ready(NodeReady(node='controller', ready=True))
    assert board.not_ready(['controller']) == ['controller'] and board.refused == 1
    board._on_ready(sign(GRAPH_READY, NodeReady(node='controller', ready=True)))
    assert board.not_ready(['controller']) == []
    node.destroy_node()


def test_realtime_plant_publishes_the_ticks_a_late_timer_skipped_in_order(context):
    node = SimPlantNode(context=context, parameter_overrides=[Parameter('clock_mode', value='realtime')])
    sent: list[int] = []
    node.pub_w.publish = lambda msg: sent.append(msg.tick)
    node.pace.phase, node.k = Phase.RUNNING, 0
    period = node.period
    node.t0 = node.get_clock().now().nanoseconds * 1e-9 - 1.1 * period     # on time: tick 1 is due
    node.on_realtime_tick()
    assert sent == [1] and node.pace.late == 0
    node.t0 -= 3.0 * period                  # 4.1 periods since t = 0: tick 2 is 2 periods late, ticks 2-4 due
    node.on_realtime_tick()
    assert sent == [1, 2, 3, 4] and node.k == 4 and node.pace.late == 2
    node.destroy_node()



def test_lockstep_plant_waits_for_the_light_gates_answer_to_a_gate_2_pulse(context, sign):
    """Lockstep: the tick with a gate-2 pulse advances only once the light gate has answered it on
    /load/passage, so a slow gate node cannot announce the load ticks late (machine load would change
    the run)."""
    plant = SimPlantNode(context=context, parameter_overrides=[Parameter('clock_mode', value='lockstep')])
    gate = LightGateNode(context=context)
    deadline = time.monotonic() + 30
    while plant.passage_sub.get_publisher_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.01)         # the graph cache fills from discovery: nothing to wait on in rclpy
    assert plant.passage_sub.get_publisher_count() == 1
    pulses: list[GatePulse] = []
    plant.pub_gate.publish = pulses.append
    plant.pace.phase = Phase.RUNNING
    plant.publish_tick()
    while not any(p.gate == 1 for p in pulses):
        plant.on_status(sign(STATUS, ShakerStatus(tick=plant.k, voltage=0.0, watchdog=ShakerStatus.WATCHDOG_OK)))
        assert plant.k < plant.plant.n_ticks // 2, 'no gate-2 pulse in the scenario'
    tick = plant.k
    plant.on_status(sign(STATUS, ShakerStatus(tick=tick, voltage=0.0, watchdog=ShakerStatus.WATCHDOG_OK)))
    assert plant.k == tick, 'advanced before the light gate answered the gate-2 pulse'
    for pulse in pulses:
        gate.on_pulse(pulse)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(plant)
    deadline = time.monotonic() + 30
    while plant.k == tick and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    executor.remove_node(plant)
    assert plant.k == tick + 1 and plant.pace.missed == 0
    gate.destroy_node()
    plant.destroy_node()


def test_shaker_driver_answers_a_late_command_without_applying_it(context, sign):
    """A command older than the watchdog timeout (a loop running late, a latched backlog) gets a status
    that says so, with the output held; the core's fault bits are the message's."""
    assert (shaker.FAULT_STALE, shaker.FAULT_SATURATED, shaker.FAULT_NONFINITE, shaker.FAULT_BACKEND,
            shaker.FAULT_LATE) == (ShakerStatus.FAULT_STALE_COMMAND, ShakerStatus.FAULT_SATURATED,
                                   ShakerStatus.FAULT_NONFINITE_COMMAND, ShakerStatus.FAULT_BACKEND,
                                   ShakerStatus.FAULT_LATE_COMMAND)
    # A watchdog of 2 s, the late command 5 s old: the fresh command's 1.5 V is still held (not ramping)
    # when the late one is answered, however slowly a loaded machine runs the two calls.
    node = _callbacks_only(ShakerDriverNode(context=context, parameter_overrides=[
        Parameter('watchdog_timeout_s', value=2.0)]))
    sent: list[ShakerStatus] = []
    node.pub.publish = sent.append
    now = node.get_clock().now().nanoseconds * 1e-9
    fresh = ShakerCommand(tick=5, voltage=1.5)
    fresh.header.stamp = to_time(now - 0.004)
    late = ShakerCommand(tick=6, voltage=-3.0)
    late.header.stamp = to_time(now - 5.0)
    node.on_command(sign(COMMAND, fresh))
    node.on_command(sign(COMMAND, late))
    assert [(s.tick, s.voltage, s.watchdog) for s in sent] == [(5, 1.5, 0), (6, 1.5, 0)]
    assert not sent[0].faults and sent[1].faults == ShakerStatus.FAULT_LATE_COMMAND
    assert sent[1].command_age >= 0.5 and sent[1].commanded_voltage == 1.5 and node.ignored == 1
    node.destroy_node()


def test_shaker_watchdog_ramps_a_held_voltage_to_zero_while_the_executor_is_blocked(context, sign):
    """The watchdog is not a callback of the node's executor: a command of 2 V is applied, then the
    executor is stuck (nothing spins the driver for 0.6 s, as a hanging device write or a huge message
    being taken would hold it). Statuses still come, over DDS: ramping from the command's age of
    ``watchdog_timeout_s`` (50 ms) and 0 V, tripped, by timeout + ramp (80 ms) plus slack for a loaded
    machine."""
    node = ShakerDriverNode(context=context)
    listener = rclpy.create_node('status_listener', context=context)
    got: list[tuple[float, ShakerStatus]] = []
    listener.create_subscription(ShakerStatus, STATUS, lambda m: got.append((time.monotonic(), m)), STREAM_QOS)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(listener)
    done = threading.Event()
    spinner = threading.Thread(target=lambda: [executor.spin_once(timeout_sec=0.02) for _ in iter(done.is_set, True)])
    spinner.start()
    try:
        deadline = time.monotonic() + 10.0
        while node.pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        cmd = ShakerCommand(tick=1, voltage=2.0)
        cmd.header.stamp = node.get_clock().now().to_msg()
        node.on_command(sign(COMMAND, cmd))        # as the executor would, then it blocks
        applied = time.monotonic()
        time.sleep(0.6)
    finally:
        done.set()
        spinner.join()
        executor.remove_node(listener)
    after = [(t - applied, m) for t, m in got if t >= applied and m.tick == 1]
    ramping = [(dt, m.voltage) for dt, m in after if m.watchdog == ShakerStatus.WATCHDOG_RAMPING]
    tripped = [(dt, m.voltage) for dt, m in after if m.watchdog == ShakerStatus.WATCHDOG_TRIPPED]
    assert after and after[0][1].voltage == 2.0 and after[0][1].watchdog == ShakerStatus.WATCHDOG_OK, after[:1]
    assert ramping and all(0.0 < v < 2.0 for _, v in ramping), f'ramp while blocked: {ramping}'
    assert tripped and tripped[0][1] == 0.0 and tripped[0][0] <= 0.3, \
        f'0 V {tripped[0][0] if tripped else None} s after the command (bound 0.3 s; before the watchdog had ' \
        'its own thread: no status at all until the executor ran again)'
    assert node.watchdog is not None and node.watchdog.running
    node.close()
    assert not node.watchdog.running
    node.destroy_node()
    listener.destroy_node()


# ---- careless or hostile messages (issue: one message must not take the shaker) --------------

def test_controller_refuses_impossible_passages_without_crashing_and_counts_them(context, sign):
    node = ControllerNode(context=context, parameter_overrides=[Parameter('use_sim_time', value=True)])
    gates = params.load().light_gates
    _set_clock(node, 0.95)
    zero = _passage(gates, 1.0, 0.55, 0.509)
    zero.speed = 0.0                                   # finding: float division by zero in traverse_s
    negative = _passage(gates, 1.0, 0.55, 0.509, passage_id=2)
    negative.speed = -0.55
    nan_mass = _passage(gates, 1.0, 0.55, float('inf'), passage_id=3)
    past = _passage(gates, 0.6, 0.55, 0.509, passage_id=4)     # decided 0.44 s ago: a wrong time base
    future = _passage(gates, 3.0, 0.55, 0.509, passage_id=5)   # decided 2 s in the future
    unsigned = _passage(gates, 1.0, 0.55, 0.509, passage_id=6)
    for msg in (zero, negative, nan_mass, past, future):
        node.on_passage(sign(PASSAGE, msg))
    node.on_passage(unsigned)
    node.on_passage(sign(PASSAGE, LoadPassage(passage_id=0, valid=False, reason='')))    # rejected, no reason: logged
    assert node.loop.passages == {} and node.passage_intake.refused == 6
    good = sign(PASSAGE, _passage(gates, 1.0, 0.55, 0.509, passage_id=7))
    node.on_passage(good)
    node.on_passage(good)                              # the latched announcement again: nothing new
    reused = sign(PASSAGE, _passage(gates, 1.01, 0.55, 0.3, passage_id=7))
    node.on_passage(reused)                            # the same id with other values: refused
    passages = node.loop.passages
    assert list(passages) == [7] and passages[7].mass_kg == 0.509 and node.passage_intake.refused == 7
    _set_clock(node, 1.15)
    node.on_state(sign(MODAL_STATE, _state(10)))
    assert node.last.mode == ShakerCommand.MODE_TV and node.last.passage_id == 7
    node.publish_diagnostics()
    node.destroy_node()


def test_controller_refuses_states_that_would_stop_the_real_stream_or_do_not_fit_the_model(context, sign):
    node = ControllerNode(context=context, parameter_overrides=[Parameter('use_sim_time', value=True)])
    _set_clock(node, 1.15)
    node.on_state(sign(MODAL_STATE, _state(10)))
    high = sign(MODAL_STATE, _state(10**12))
    high.header.stamp = to_time(1.0 + 0.015 * 11)
    node.on_state(high)                                # a tick far ahead of its stamp: refused
    short = _state(11)
    short.q = [0.0]
    node.on_state(sign(MODAL_STATE, short))           # one mode where the model has three: refused
    node.on_state(_state(11))                          # not authenticated: refused
    assert node.last.tick == 10 and node.state_intake.refused == 3
    _set_clock(node, 1.18)
    for k in (11, 12):                                 # the real stream goes on
        node.on_state(sign(MODAL_STATE, _state(k)))
        assert node.last.tick == k
    node.destroy_node()


def test_a_controller_callback_that_fails_commands_zero_volts_for_its_tick(context, sign):
    node = ControllerNode(context=context)
    sent: list[ShakerCommand] = []
    node.pub.publish = sent.append
    callback = node.failures.wrap(node.on_state, node.on_state_failed)
    node.loop.laws.law.step = lambda *a: 1 / 0
    state = _state(3)
    state.header.stamp = node.get_clock().now().to_msg()
    callback(sign(MODAL_STATE, state))
    assert node.failures.count == 1 and sent[-1].voltage == 0.0 and sent[-1].tick == 3
    assert 'ZeroDivisionError' in sent[-1].reason
    node.destroy_node()


def test_estimator_refuses_a_sample_with_a_tick_far_ahead_and_keeps_estimating_the_real_stream(context, sign):
    node = EstimatorNode(context=context)
    for k in range(3):
        node.on_deflection(sign(DEFLECTION, _sample(k)))
    bogus = _sample(3)
    bogus.tick = 10**12                                 # finding: every real sample was dropped after it
    node.on_deflection(sign(DEFLECTION, bogus))
    lengths = _sample(3)
    lengths.valid = [True]
    node.on_deflection(sign(DEFLECTION, lengths))       # arrays of different lengths: refused, no exception
    node.on_deflection(_sample(3))                      # not authenticated
    assert node.last.tick == 2 and node.intake.refused == 3 and node.failures.count == 0
    for k in range(3, 6):
        node.on_deflection(sign(DEFLECTION, _sample(k)))
        assert node.last.tick == k and node.last.valid
    assert node.last.refused_samples == 3
    node.destroy_node()


def test_shaker_driver_applies_only_the_controllers_commands_and_never_adopts_a_bogus_tick(context, sign):
    # A watchdog of 2 s: the 0.5 V of the first command is still held when the late one is answered however
    # slowly this loaded machine runs the calls in between (with the 50 ms default they once took 112 ms, and
    # the held output had ramped to 0 V); the late command is 5 s old, late against it.
    node = _callbacks_only(ShakerDriverNode(context=context, parameter_overrides=[
        Parameter('watchdog_timeout_s', value=2.0)]))
    sent: list[ShakerStatus] = []
    node.pub.publish = sent.append
    def command(tick, voltage, age=0.004):
        """Stamped ``age`` s before now (when made: a loaded machine adds no age)."""
        cmd = ShakerCommand(tick=tick, voltage=voltage)
        cmd.header.stamp = to_time(node.get_clock().now().nanoseconds * 1e-9 - age)
        return cmd

    node.on_command(sign(COMMAND, command(100, 0.5)))
    node.on_command(command(101, 4.0))                          # unauthenticated: not applied, not answered
    node.on_command(sign(COMMAND, command(100 + 105, 4.0)))     # finding: tick ~ now + 105, 4 V applied
    node.on_command(sign(COMMAND, command(10**12, 4.0)))
    node.on_command(sign(COMMAND, command(10**12 + 1, 4.0, age=5.0)))   # late: answered, tick not adopted
    future = command(101, 4.0, age=-1.0)
    node.on_command(sign(COMMAND, future))                      # stamped ahead of the clock
    assert [s.voltage for s in sent] == [0.5, 0.5] and sent[1].faults == ShakerStatus.FAULT_LATE_COMMAND
    assert node.intake.refused == 4 and node.tick == 100
    node.on_command(sign(COMMAND, command(101, -0.25, age=0.003)))     # the real stream goes on
    assert sent[-1].voltage == -0.25 and sent[-1].tick == 101 and sent[-1].refused_commands == 4
    refused = node.set_parameters([Parameter('use_sim_time', value=True)])[0]
    assert not refused.successful and 'use_sim_time cannot change' in refused.reason
    assert not node.set_parameters([Parameter('watchdog_timeout_s', value=10.0)])[0].successful
    node.destroy_node()


def test_light_gate_keeps_the_real_pulse_after_a_stray_one_with_its_sequence_number(context, sign):
    node = LightGateNode(context=context)
    listener = rclpy.create_node('gate_listener', context=context)
    out = []
    listener.create_subscription(LoadPassage, PASSAGE, out.append, EVENT_QOS)
    stray = GatePulse(gate=0, sequence=2)
    stray.header.stamp = to_time(1.0)
    node.on_pulse(stray)                                        # unauthenticated: refused
    node.on_pulse(sign(GATE_PULSE, stray))                      # a tool with the key: a pulse like any other
    for gate, t in ((0, 2.0), (1, 2.0 + 0.1 / 0.3)):
        pulse = GatePulse(gate=gate, sequence=2)
        pulse.header.stamp = to_time(t)
        node.on_pulse(sign(GATE_PULSE, pulse))                  # finding: discarded as a repeat of the stray one
    ahead = GatePulse(gate=0, sequence=3)
    ahead.header.stamp = node.get_clock().now().to_msg()
    ahead.header.stamp.sec += 5
    node.on_pulse(sign(GATE_PULSE, ahead))
    node.on_mass(LoadMass(passage_id=0, mass=float('nan')))
    node.on_mass(LoadMass(passage_id=0, mass=-1.0))
    assert node.pulse_intake.refused == 2 and node.mass_intake.refused == 2
    _receive(context, listener, out, 2)
    accepted = [p for p in out if p.valid]
    assert len(accepted) == 1 and accepted[0].speed == pytest.approx(0.3)
    assert any('gate 1 twice' in p.reason for p in out if not p.valid)     # the stray one is what is rejected
    node.destroy_node()


def test_controller_in_preview_answers_samples_with_the_preview_law_and_its_plan(context, sign):
    """Mode preview: the node runs core.preview_law on the samples (not the estimator's states), has its
    worker process plan the announced load from the next tick (on simulated time the tick waits for
    it), and its filter takes the applied voltage from the status."""
    node = ControllerNode(context=context, parameter_overrides=[Parameter('use_sim_time', value=True),
                                                                Parameter('controller.mode', value='preview')])
    sent: list[ShakerCommand] = []
    node.pub.publish = sent.append
    gates = params.load().light_gates
    _set_clock(node, 0.0)
    node.on_sample(sign(DEFLECTION, _sample(0, q=(0.0, 0.0, 0.0))))
    node.on_state(sign(MODAL_STATE, _state(0)))                 # states are not answered in preview
    assert len(sent) == 1 and sent[0].mode == ShakerCommand.MODE_PREVIEW and sent[0].reason == 'no load announced'
    assert ('preview plan worker' in node.inputs.waiting_for()) != node.worker.worker.ready()   # the graph waits for it
    assert node.worker.worker.warm.result(timeout=60) and 'preview plan worker' not in node.inputs.waiting_for()
    passage = _passage(gates, 0.1, 0.55, 0.509)                  # decided at 0.009 s, during tick 0
    _set_clock(node, 0.01)
    node.on_passage(sign(PASSAGE, passage))
    awaited = node.loop.laws.preview.awaited
    assert awaited is not None and awaited.t0_s == pytest.approx(0.03)   # tick 2
    status = ShakerStatus(tick=0, voltage=0.0, watchdog=ShakerStatus.WATCHDOG_OK)
    node.on_status(sign(STATUS, status))
    for k in (1, 2, 3):
        _set_clock(node, 0.015 * k)
        node.on_sample(sign(DEFLECTION, _sample(k, q=(0.0, 0.0, 0.0))))
    assert [c.tick for c in sent] == [0, 1, 2, 3]
    assert sent[1].reason == 'no load announced' and sent[2].reason == '' and sent[3].reason == ''
    assert sent[3].voltage != 0.0                               # the feedforward pushes before the entry
    node.close()
    node.destroy_node()


def test_controller_refuses_preview_after_a_no_control_passage_its_model_does_not_explain(context, sign):
    """Mode none: a passage whose 0.25 m laser reads with the wrong sign (the truth plant's samples, 1 um
    noise) is judged by the model check at its end; then, in preview, the next passage gets no plan but the
    post-passage law (ti: the empty-beam law), the reason in its commands."""
    from movingmass_ros.core.plant import Scenario
    from movingmass_ros.core.simulate import simulate

    cfg = params.load()
    node = ControllerNode(context=context, parameter_overrides=[Parameter('use_sim_time', value=True),
                                                                Parameter('controller.mode', value='none')])
    sent: list[ShakerCommand] = []
    node.pub.publish = sent.append
    scenario = Scenario.single(cfg, 0.371, 0.45)
    run = simulate(cfg, scenario, 'none', noise_m=1e-6, seed=2)
    entry = scenario.loads[0].entry_s
    decided = entry - cfg.light_gates.distance_to_beam_m / 0.45
    for k, t in enumerate(run.t):
        _set_clock(node, float(t))
        if t - 0.015 < decided <= t:
            node.on_passage(sign(PASSAGE, _passage(cfg.light_gates, entry, 0.45, 0.371)))
        sample = _sample(k)
        sample.deflection = [run.w[k, 0], -run.w[k, 1], run.w[k, 2]]
        sample.header.stamp = to_time(float(t))
        node.on_sample(sign(DEFLECTION, sample))
        state = _state(k)
        state.header.stamp = to_time(float(t))
        node.on_state(sign(MODAL_STATE, state))
    refusal = node.loop.watch.model_check.refusal
    assert refusal.startswith('model check') and 'at 0.25 m' in refusal
    node.set_parameters([Parameter('controller.mode', value='preview')])
    k0 = len(run.t)
    entry2 = 0.015 * k0 + 0.4
    decided2 = entry2 - cfg.light_gates.distance_to_beam_m / 0.45
    for k in range(k0, k0 + 60):
        _set_clock(node, 0.015 * k)
        if 0.015 * (k - 1) < decided2 <= 0.015 * k:
            node.on_passage(sign(PASSAGE, _passage(cfg.light_gates, entry2, 0.45, 0.371, passage_id=2)))
        sample = _sample(k, q=(0.0, 0.0, 0.0))
        sample.header.stamp = to_time(0.015 * k)
        node.on_sample(sign(DEFLECTION, sample))
        answer = ShakerStatus(tick=k, voltage=sent[-1].voltage, watchdog=ShakerStatus.WATCHDOG_OK)
        answer.header.stamp = sample.header.stamp
        node.on_status(sign(STATUS, answer))
    preview = [c for c in sent if 0.015 * c.tick >= entry2]
    assert preview and all(c.reason.startswith('model check') and c.reason.endswith('ti instead') for c in preview), \
        preview[-1].reason
    node.close()
    node.destroy_node()


def test_controller_in_mode_excite_plays_the_test_signal_and_refuses_it_with_a_load(context, sign):
    """Mode excite (set at run time, as `ros2 param set` does): the commands are the signal of
    core.excitation from the tick the mode starts, with MODE_EXCITE; a passage announced ramps them to 0 V
    with the reason."""
    from movingmass_ros.core.excitation import signal

    cfg = params.load()
    node = ControllerNode(context=context, parameter_overrides=[Parameter('use_sim_time', value=True),
                                                                Parameter('controller.mode', value='none')])
    sent: list[ShakerCommand] = []
    node.pub.publish = sent.append
    node.set_parameters([Parameter('controller.mode', value='excite')])
    for k in range(200):
        t = 1.0 + 0.015 * k
        _set_clock(node, t)
        if k == 150:                                             # decided now: the load enters 0.11 s later
            node.on_passage(sign(PASSAGE, _passage(cfg.light_gates, t + cfg.light_gates.distance_to_beam_m / 0.45,
                                                   0.45, 0.371)))
        state = _state(k)
        state.header.stamp = to_time(t)
        node.on_state(sign(MODAL_STATE, state))
    u = signal(cfg)
    played = [c.voltage for c in sent[:150]]
    assert np.allclose(played, u[:150]) and {c.mode for c in sent[1:150]} == {ShakerCommand.MODE_EXCITE}
    assert all(c.requested_mode == ShakerCommand.MODE_EXCITE for c in sent)
    after = sent[151:]
    assert after[0].reason.startswith('excitation refused: passage 1') and after[-1].voltage == 0.0, after[0].reason
    node.close()
    node.destroy_node()


def test_controller_in_preview_opens_the_loop_when_the_driver_stops_confirming_its_commands(context, sign):
    """A driver that answers no command for three samples (starved, or refusing them as late): the law
    would wind up on commands it takes for applied, so the loop opens and ramps to 0 V; answered
    commands keep it closed. On simulated time a status that comes after the next sample is answered in
    time (lockstep: the plant sends that sample once the status reached it, which may overtake the
    status on its way here; seen on a loaded machine, the loop opened in a lockstep passage)."""
    node = ControllerNode(context=context, parameter_overrides=[Parameter('use_sim_time', value=True),
                                                                Parameter('controller.mode', value='preview')])
    sent: list[ShakerCommand] = []
    node.pub.publish = sent.append
    for k in range(6):                                            # each status after the next sample: closed
        _set_clock(node, 0.015 * k)
        node.on_sample(sign(DEFLECTION, _sample(k, q=(0.0, 0.0, 0.0))))
        if k > 0:
            node.on_status(sign(STATUS, ShakerStatus(tick=k - 1, voltage=0.0, watchdog=ShakerStatus.WATCHDOG_OK)))
    for k in range(6, 11):                                        # not answered from tick 5 on
        _set_clock(node, 0.015 * k)
        node.on_sample(sign(DEFLECTION, _sample(k, q=(0.0, 0.0, 0.0))))
    reasons = [c.reason for c in sent]
    assert not any(r.startswith('the shaker driver') for r in reasons[:9])
    assert reasons[9].startswith('the shaker driver confirmed none of the last 3 commands') and sent[9].mode == 0
    node.close()
    node.destroy_node()


def test_controller_in_preview_keeps_the_loop_closed_through_a_backlog_of_samples_delivered_at_once(context, sign):
    """Samples held up in transport (a flood of the loopback's receive buffers) and delivered together: the
    driver cannot answer a command before the next sample of the backlog, so those samples judge nothing
    (the campaign's 19 MB sample: the loop opened after three of them, 9x the clean peak, 57 % of no
    control). Samples a tick apart with no answers still open it."""
    node = ControllerNode(context=context, parameter_overrides=[Parameter('use_sim_time', value=True),
                                                                Parameter('controller.mode', value='preview')])
    sent: list[ShakerCommand] = []
    node.pub.publish = sent.append
    for k in range(4):                                            # answered: closed
        _set_clock(node, 0.015 * k)
        node.on_sample(sign(DEFLECTION, _sample(k, q=(0.0, 0.0, 0.0))))
        node.on_status(sign(STATUS, ShakerStatus(tick=k, voltage=0.0, watchdog=ShakerStatus.WATCHDOG_OK)))
    _set_clock(node, 0.015 * 9)                                   # ticks 4-8 come 80 ms late, within 1 ms
    for k in range(4, 9):
        node.on_sample(sign(DEFLECTION, _sample(k, q=(0.0, 0.0, 0.0))))
    for k in range(4, 9):
        node.on_status(sign(STATUS, ShakerStatus(tick=k, voltage=0.0, watchdog=ShakerStatus.WATCHDOG_OK)))
    assert len(sent) == 9 and not any(c.reason.startswith('the shaker driver') for c in sent), \
        [c.reason for c in sent]
    for k in range(9, 14):                                        # a tick apart, unanswered: opened
        _set_clock(node, 0.015 * (k + 1))
        node.on_sample(sign(DEFLECTION, _sample(k, q=(0.0, 0.0, 0.0))))
    opened = [c.tick for c in sent if c.reason.startswith('the shaker driver confirmed none of the last 3')]
    assert opened and opened[0] == 13, opened       # on simulated time a command counts as unanswered a sample later
    node.close()
    node.destroy_node()


def test_controller_in_preview_still_opens_the_loop_after_the_tick_stream_restarted_lower(context, sign):
    """A sample stream that restarts at tick 0 (its source restarted; the intake re-bases on it): the
    driver's answers to the old, higher ticks do not answer the new commands."""
    node = ControllerNode(context=context, parameter_overrides=[Parameter('use_sim_time', value=True),
                                                                Parameter('controller.mode', value='preview')])
    sent: list[ShakerCommand] = []
    node.pub.publish = sent.append
    for k in range(100, 106):                                     # answered: closed
        _set_clock(node, 0.015 * k)
        node.on_sample(sign(DEFLECTION, _sample(k, q=(0.0, 0.0, 0.0))))
        node.on_status(sign(STATUS, ShakerStatus(tick=k, voltage=0.0, watchdog=ShakerStatus.WATCHDOG_OK)))
    before = len(sent)
    for j in range(10):                                           # ticks from 0, stamps going on; no answer
        _set_clock(node, 0.015 * (106 + j))
        msg = _sample(j, q=(0.0, 0.0, 0.0))
        msg.header.stamp = to_time(0.015 * (106 + j))
        node.on_sample(sign(DEFLECTION, msg))
    restarted = sent[before:]
    assert restarted and restarted[0].tick < 100                  # the intake followed the new stream
    assert any(c.reason.startswith('the shaker driver confirmed none of the last 3 commands') for c in restarted)
    node.close()
    node.destroy_node()


def test_shaker_driver_follows_the_real_stream_after_a_late_command_and_a_stale_zero(context, sign):
    """Found by the campaign: a command that came late (not adopted), then the controller's stale 0 V (the
    last state's tick, stamped when sent), then the real stream again: every real command is applied."""
    node = _callbacks_only(ShakerDriverNode(context=context))
    sent: list[ShakerStatus] = []
    node.pub.publish = sent.append
    def command(tick, voltage, age_s, stale=False):
        """A command stamped age_s before now (ages, not times: a loaded machine adds none to them)."""
        cmd = ShakerCommand(tick=tick, voltage=voltage, stale=stale)
        cmd.header.stamp = to_time(node.get_clock().now().nanoseconds * 1e-9 - age_s)
        return sign(COMMAND, cmd)

    node.on_command(command(136, 0.4, 0.004))                         # on time
    time.sleep(0.1)                                                    # the loop stalls
    node.on_command(command(137, 0.5, 0.089))                         # 89 ms old: answered, not applied
    node.on_command(command(137, 0.0, 0.0, stale=True))                # 0 V for want of a state, sent now
    node.on_command(command(146, 0.7, 0.004))                         # the real stream, 9 ticks on
    assert [s.voltage for s in sent] == [0.4, 0.0, 0.0, 0.7] and node.intake.refused == 0   # (watchdog: 0 V by then)
    node.destroy_node()


def test_a_mode_that_yaml_made_a_boolean_is_refused_at_start_with_the_reason(ros_domain, key_file):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain, args=['--ros-args', '--params-file', str(RIG), '-p',
                                                        f'security.key_file:={key_file}', '-p', 'controller.mode:=off'])
    try:
        with pytest.raises(params.ConfigError, match=r'controller.mode = False: a boolean.*YAML 1\.1'):
            ControllerNode(context=ctx)
    finally:
        rclpy.try_shutdown(context=ctx)


def test_an_oversized_command_or_sample_is_refused_on_its_size_before_any_tag_is_computed(context, monkeypatch):
    """A 10^6-element gain or deflection with a wrong tag: refused by the size check, the HMAC over its million
    elements never computed (it took the shaker driver 146-337 ms, past its watchdog)."""
    huge = 1_000_000
    for node, topic, msg, handler in (
            (ShakerDriverNode(context=context), COMMAND,
             ShakerCommand(tick=3, voltage=4.0, gain=[1.0] * huge, auth=list(range(16))), 'on_command'),
            (EstimatorNode(context=context), DEFLECTION,
             BeamDeflection(tick=3, sensor_position=[0.25] * huge, deflection=[0.0] * huge, valid=[True] * huge,
                            sample_count=[1] * huge, auth=list(range(16))), 'on_deflection')):
        tags: list[str] = []
        monkeypatch.setattr(node.auth, 'problem', lambda t, _m, seen=tags: seen.append(t) or 'checked')
        msg.header.stamp = node.get_clock().now().to_msg()
        getattr(node, handler)(msg)
        refused = node.intake.refused
        assert refused == 1 and tags == [], (topic, refused, tags)
        node.destroy_node()


def test_an_oversized_message_off_the_wire_is_refused_on_its_serialized_size_and_never_deserialized(
        context, sign, monkeypatch):
    """Over DDS: a 10^6-element sample (19 MB serialized) to the estimator and the controller, and a
    10^6-element command to the shaker driver, are refused on their serialized size before rclpy converts
    their elements into Python (a 19 MB sample cost each subscriber 35-110 ms to deserialize); a signed
    message of the configured layout after it is taken as before."""
    from rclpy.serialization import serialize_message

    from movingmass_ros.nodes import intake

    deserialized: list[int] = []
    real = intake.deserialize_message
    monkeypatch.setattr(intake, 'deserialize_message',
                        lambda data, cls: deserialized.append(len(data)) or real(data, cls))
    huge = 1_000_000
    big_sample = BeamDeflection(tick=3, sensor_position=[0.25] * huge, deflection=[0.0] * huge, valid=[True] * huge,
                                sample_count=[1] * huge, auth=list(range(16)))
    big_command = ShakerCommand(tick=3, voltage=4.0, gain=[1.0] * huge, auth=list(range(16)))
    command = ShakerCommand(tick=3, voltage=0.5, gain=[0.0] * 7)
    for make, topic, cls, big, small in (       # the driver first: the controller's own commands must not reach it
            (ShakerDriverNode, COMMAND, ShakerCommand, big_command, command),
            (EstimatorNode, DEFLECTION, BeamDeflection, big_sample, _sample(3)),
            (ControllerNode, DEFLECTION, BeamDeflection, big_sample, _sample(3))):
        node = make(context=context)
        intake_of = node.sample_intake if isinstance(node, ControllerNode) else node.intake
        deserialized.clear()
        stamp = node.get_clock().now().to_msg()
        big.header.stamp = small.header.stamp = stamp
        small = sign(topic, small)
        pub = node.create_publisher(cls, topic, STREAM_QOS)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        for msg in (big, small):
            before = len(deserialized) + intake_of.refused
            pub.publish(msg)
            deadline = time.monotonic() + 30.0
            while len(deserialized) + intake_of.refused == before and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)
        executor.remove_node(node)
        size = len(serialize_message(big))
        assert intake_of.refused == 1 and deserialized == [len(serialize_message(small))], (
            topic, type(node).__name__, intake_of.refused, deserialized, size)
        assert size > 8e6 and intake_of.max_bytes < 10_000, (size, intake_of.max_bytes)
        if isinstance(node, ShakerDriverNode):
            _callbacks_only(node)
        node.destroy_node()
