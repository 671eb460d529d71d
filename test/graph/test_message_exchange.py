"""Two nodes in two processes exchange every custom message over DDS at 66.7 Hz."""

import itertools
import statistics
import subprocess
import sys
import time
from pathlib import Path

import movingmass_interfaces.msg as mmsg
import pytest
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sample_messages import MESSAGE_TYPES, sample, tick_of  # test/conftest.py puts test/support on the path

pytestmark = pytest.mark.integration

TICKS = 200
PERIOD_S = 0.015


@pytest.mark.realtime
def test_every_message_arrives_intact_at_66_hz(ros_env, ros_domain):
    assert len(MESSAGE_TYPES) >= 10, MESSAGE_TYPES
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    node = Node('graph_test_listener', context=context)
    received = {t: [] for t in MESSAGE_TYPES}
    arrival = {t: [] for t in MESSAGE_TYPES}
    qos = QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE)

    def on_message(type_name):
        def callback(msg):
            received[type_name].append(msg)
            arrival[type_name].append(time.monotonic())
        return callback

    subs = [node.create_subscription(getattr(mmsg, t), f'/graph_test/{t}', on_message(t), qos)
            for t in MESSAGE_TYPES]
    talker = subprocess.Popen(
        [sys.executable, str(Path(__file__).parents[1] / 'support' / 'talker.py'), '--ros-args', '-p',
         f'ticks:={TICKS}'],
        env=ros_env)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        deadline = time.monotonic() + 60.0  # discovery takes 0.03-3 s; 200 ticks take 3 s
        while any(len(r) < TICKS for r in received.values()) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
            assert talker.poll() is None or talker.returncode == 0, 'talker died'
    finally:
        for s in subs:
            node.destroy_subscription(s)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        try:
            talker.wait(timeout=20)
        except subprocess.TimeoutExpired:
            talker.kill()
            raise

    for type_name in MESSAGE_TYPES:
        msgs = received[type_name]
        assert len(msgs) == TICKS, f'{type_name}: {len(msgs)} of {TICKS} arrived'
        assert [tick_of(m) for m in msgs] == list(range(TICKS)), f'{type_name}: lost or reordered'
        for k, msg in enumerate(msgs):
            expected = sample(type_name, k)
            expected.header.stamp = msg.header.stamp
            assert msg == expected, f'{type_name} tick {k}: {msg} != {expected}'
        # Stamps come from the talker's 15 ms timer; it is absolutely scheduled, so the mean period is
        # exact even when single periods jitter by several ms on a loaded machine.
        stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in msgs]
        periods = [b - a for a, b in itertools.pairwise(stamps)]
        assert min(periods) > 0
        assert statistics.fmean(periods) == pytest.approx(PERIOD_S, rel=0.02)
        rx = arrival[type_name]
        assert (rx[-1] - rx[0]) / (TICKS - 1) == pytest.approx(PERIOD_S, rel=0.05)
