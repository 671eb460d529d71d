"""The lasers checked on a running graph: for ``duration_s`` of /beam/deflection, each sensor's rest
position (the mean of its valid readings), noise (their standard deviation: on a beam at rest, the
lasers' noise), valid fraction and the samples' rate. Only authenticated samples count.

It joins the graph's DDS domain as the node ``check_sensors`` and waits until a source publishes the
samples (no sleeps); the window starts at the first sample stamped after it joined.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
import rclpy
from movingmass_interfaces.msg import BeamDeflection
from rclpy.node import Node
from rclpy.parameter import Parameter

from movingmass_ros.nodes.common import DEFLECTION, STREAM_QOS, authenticator, now_s, seconds
from movingmass_ros.params import RigConfig
from movingmass_ros.run.rig_client import joined, spin_until


class SampleTaker(Node):
    """Takes the authentic samples stamped from ``since_s`` on."""

    def __init__(self, cfg: RigConfig, context: rclpy.Context, sim_time: bool) -> None:
        super().__init__('check_sensors', context=context,
                         parameter_overrides=[Parameter('use_sim_time', Parameter.Type.BOOL, sim_time)])
        self.auth = authenticator(cfg)
        self.since_s = math.inf
        self.samples: list[BeamDeflection] = []
        self.refused = 0
        self.sub = self.create_subscription(BeamDeflection, DEFLECTION, self.on_sample, STREAM_QOS)

    def on_sample(self, msg: BeamDeflection) -> None:
        if self.auth.problem(DEFLECTION, msg):
            self.refused += 1
        elif seconds(msg.header.stamp) >= self.since_s:
            self.samples.append(msg)


def sensor_stats(samples: list[BeamDeflection], duration_s: float) -> list[dict[str, Any]]:
    """Per sensor: position (m), rest (m), noise std (m), valid fraction, samples per second."""
    if not samples:
        return []
    w = np.array([s.deflection for s in samples], dtype=float)
    ok = np.array([s.valid for s in samples], dtype=bool) & np.isfinite(w)
    out = []
    for i, x in enumerate(samples[0].sensor_position):
        v = w[ok[:, i], i]
        out.append({'position_m': float(x), 'rest_m': float(v.mean()) if v.size else math.nan,
                    'noise_std_m': float(v.std(ddof=1)) if v.size > 1 else math.nan,
                    'valid_fraction': float(ok[:, i].mean()), 'rate_hz': len(samples) / duration_s})
    return out


def check_sensors(cfg: RigConfig, duration_s: float, sim_time: bool = False, timeout_s: float = 30.0
                  ) -> dict[str, Any]:
    """The keys of `movingmass check-sensors --json` (module docstring).

    Raises:
        RunError: no source publishes the samples within ``timeout_s``, or none came in the window.
    """
    with joined(lambda context: SampleTaker(cfg, context, sim_time)) as (node, executor):
        spin_until(executor, lambda: node.sub.get_publisher_count() >= 1, time.monotonic() + timeout_s,
                   f'a node publishing {DEFLECTION}: is the graph up in this ROS_DOMAIN_ID?')
        node.since_s = now_s(node)
        end = node.since_s + duration_s
        spin_until(executor, lambda: bool(node.samples) and seconds(node.samples[-1].header.stamp) >= end,
                   time.monotonic() + duration_s + timeout_s, f'{duration_s:g} s of {DEFLECTION} (the stream stopped?)')
        taken = [s for s in node.samples if seconds(s.header.stamp) < end]
    return {'duration_s': duration_s, 'samples': len(taken), 'refused': node.refused,
            'sensors': sensor_stats(taken, duration_s)}
