"""The simulated plant's samples as messages: a tick's deflections (``BeamDeflection``, also the noise-free
truth) and the lasers' samples between two ticks (``BeamDeflectionRaw``)."""

from __future__ import annotations

from collections.abc import Sequence

from builtin_interfaces.msg import Time
from movingmass_interfaces.msg import BeamDeflection, BeamDeflectionRaw

from movingmass_ros.core.arrays import Array


def sample_msg(stamp: Time, tick: int, positions: Sequence[float], w: Array, valid: list[bool]) -> BeamDeflection:
    """The deflections ``w`` (m) of ``tick`` at the sensors at ``positions`` (m), each one sample."""
    msg = BeamDeflection()
    msg.header.stamp = stamp
    msg.header.frame_id = 'beam'
    msg.tick = tick
    msg.sensor_position = list(positions)
    msg.deflection = w.tolist()
    msg.valid = valid
    msg.sample_count = [1] * len(positions)
    return msg


def raw_msg(stamp: Time, tick: int, positions: Sequence[float], w: Array, rate_hz: float) -> BeamDeflectionRaw:
    """The lasers' samples of ``tick``'s interval from ``stamp`` on, ``w`` (samples x sensors, m; NaN: invalid),
    at ``rate_hz``."""
    msg = BeamDeflectionRaw(tick=tick, sample_rate_hz=rate_hz)
    msg.header.stamp = stamp
    msg.header.frame_id = 'beam'
    msg.sensor_position = list(positions)
    msg.deflection = w.ravel().tolist()
    return msg
