"""sensor_driver: the rig's three ILD1700 lasers (RS422, pyserial) -> /beam/deflection every 15 ms, and
each tick's samples themselves on /beam/deflection_raw.

One port per laser (``ports``, in the order of ``sensors.positions_m``). Every control period the
samples each laser sent during the tick are averaged (2.5 kHz gives about 37 per tick). For the
first ``tare_s`` the readings are the rest position and are published as not valid ("taring");
after that deflection = direction * (distance - rest). A sensor is invalid for a tick when it
sent an error code, sent nothing (stale or stopped), reads out of range, or its port failed.

The raw samples (BeamDeflectionRaw, for `movingmass identify`) are the tick's tared samples at the
lasers' output rate (``sensor_rate_hz``), NaN for an error code and while taring. The lasers run on their
own clocks, so one may send a sample more than another in a tick: the rows align at the tick's end (the
newest sample last) and a sensor short of samples has NaN in the first rows; the stamp is the first
row's, the tick's end less the rows over the rate.

``~/tare`` (std_srvs/Trigger) tares again on demand: each laser's mean distance over the last ``tare_s``
becomes its rest position; refused while a passage is announced or on the beam (from its first gate pulse
to ``controller.preview_settle_s`` after its exit, as /load/passage says), or with too few valid samples.

A managed node (``nodes.base.ManagedRigNode``): ``configure`` opens the ports, ``activate`` starts the ticks
(and the tare at start, again), ``deactivate`` stops publishing and keeps the ports, ``cleanup`` closes them.
"""

from __future__ import annotations

import contextlib
from typing import Any

import numpy as np
from movingmass_interfaces.msg import BeamDeflection, BeamDeflectionRaw, LoadPassage
from std_srvs.srv import Trigger

from movingmass_ros.core.health import ERROR, OK, WARN, Health
from movingmass_ros.core.tare import RestWindow, at_rest
from movingmass_ros.errors import ConfigError, DeviceError
from movingmass_ros.io.ild1700 import ERROR_CODES, RATES_HZ, TickAverager, distance_m
from movingmass_ros.io.serial_lasers import LaserPort
from movingmass_ros.nodes.base import ManagedRigNode
from movingmass_ros.nodes.common import (
    DEFLECTION,
    EVENT_QOS,
    PASSAGE,
    PASSAGE_SOURCES,
    RAW,
    STREAM_QOS,
    now_s,
    run,
    seconds,
    to_time,
)
from movingmass_ros.nodes.intake import Intake


class SensorDriverNode(ManagedRigNode):
    """The ``sensor_driver`` node (the module docstring says what it does)."""

    NODE_NAME = 'sensor_driver'
    CONTROL_PATH = True       # SCHED_FIFO at scheduling.fifo_priority (runtime/realtime.py)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        cfg, settings = self.cfg, self.settings
        self.positions = list(cfg.sensors.positions_m)
        n = len(self.positions)
        for key in ('ports', 'direction'):
            if len(settings[key]) != n:
                raise ConfigError(f'sensor_driver.{key} = {list(settings[key])}: expected {n} entries, one per sensor')
        if settings['sensor_rate_hz'] not in RATES_HZ:
            raise ConfigError(f'sensor_driver.sensor_rate_hz = {settings["sensor_rate_hz"]}: expected one of '
                              f'{", ".join(f"{r:g}" for r in RATES_HZ)}')
        self.range_m = settings['measuring_range_m']
        self.ports: list[LaserPort] = []                     # opened by configure
        self.averagers = [TickAverager(self.range_m, d, settings['range_margin_m']) for d in settings['direction']]
        self.tare_ticks = max(1, round(settings['tare_s'] / cfg.controller.period_s))
        self.tare_samples: list[list[float]] = [[] for _ in range(n)]
        self.tick = 0
        self.window = [[0, 0] for _ in range(n)]    # per sensor: valid and all readings since the last report
        self.rate_hz = settings['sensor_rate_hz']
        self.rest = RestWindow(n, max(1, round(settings['tare_s'] * self.rate_hz)))   # distances, m
        self.loads: list[tuple[str, float, float]] = []     # passages announced: (name, from, until), s
        self.passage_intake = Intake(self, PASSAGE, self.auth, PASSAGE_SOURCES)
        self.create_subscription(LoadPassage, PASSAGE, self.failures.wrap(self.on_passage), EVENT_QOS)
        self.create_service(Trigger, '~/tare', self.on_tare)
        self.pub = self.create_publisher(BeamDeflection, DEFLECTION, STREAM_QOS)
        self.pub_raw = self.create_publisher(BeamDeflectionRaw, RAW, STREAM_QOS)
        self.ticker = self.create_timer(cfg.controller.period_s, self.on_tick, autostart=False)
        self.get_logger().info(f'lasers on {list(settings["ports"])} at {settings["baud"]} baud, MR '
                               f'{self.range_m * 1e3:g} mm; taring for {settings["tare_s"]:g} s once active. This '
                               f'driver only reads the lasers: set their output rate to sensor_rate_hz '
                               f'({settings["sensor_rate_hz"]:g} Hz) and their averaging on the lasers themselves')
        self.autostart()

    def open(self) -> str:
        try:
            self.ports = [LaserPort(port, self.settings['baud']) for port in self.settings['ports']]
        except DeviceError as err:
            self.close_device()
            return str(err)
        return ''

    def start(self) -> None:
        self.tick = 0                                    # a tare first, then deflections
        self.tare_samples = [[] for _ in self.positions]
        self.ticker.reset()

    def stop(self) -> None:
        self.ticker.cancel()

    def close_device(self) -> None:
        for port in self.ports:
            with contextlib.suppress(DeviceError):
                port.close()
        self.ports = []

    def on_tick(self) -> None:
        msg = BeamDeflection()
        msg.header.stamp = self.get_clock().now().to_msg()   # end of the averaging window
        msg.header.frame_id = 'beam'
        msg.tick = self.tick
        msg.sensor_position = self.positions
        taring = self.tick < self.tare_ticks
        raw: list[list[float]] = []
        for i, (port, avg) in enumerate(zip(self.ports, self.averagers, strict=True)):
            values = port.drain()
            raw.append(avg.samples(values))
            distances = [distance_m(v, self.range_m) for v in values if v not in ERROR_CODES]
            if taring:
                self.tare_samples[i] += distances
            avg.add(values)
            reading = avg.take()
            if port.error:
                reading_valid, reason = False, port.error
            else:
                reading_valid, reason = reading.valid and not taring, reading.reason or ('taring' if taring else '')
            msg.deflection.append(reading.deflection_m if reading_valid else float('nan'))
            msg.valid.append(reading_valid)
            msg.sample_count.append(reading.samples)
            if port.error or not distances or len(distances) < len(values):
                self.rest.drop(i)            # a tick with an error code or nothing: the rest window starts again
            else:
                self.rest.add(i, distances)
            self.window[i][0] += reading_valid
            self.window[i][1] += 1
            if reason and not taring:
                self.get_logger().warning(f'sensor {i} ({self.positions[i]} m): {reason}', throttle_duration_sec=1.0)
        if self.tick == self.tare_ticks - 1:
            self._set_tare()
        self.pub.publish(self.auth.sign(DEFLECTION, msg))
        self.pub_raw.publish(self._raw(msg, raw))
        self.tick += 1

    def on_passage(self, msg: LoadPassage) -> None:
        if self.passage_intake.authentic(msg) and msg.valid:
            start = seconds(msg.gate_first_stamp)
            self.loads = [*self.loads[-9:], (f'passage {msg.passage_id} ({msg.mass:g} kg)', start,
                                             seconds(msg.exit_stamp) + self.cfg.controller.preview_settle_s)]

    def on_tare(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """~/tare: each laser's mean distance over the last tare_s is its rest position from now."""
        rest, why = at_rest(self.rest, self.loads, self.settings['tare_s'], now_s(self))
        if not why:
            for i, samples in enumerate(self.rest.recent):
                self.averagers[i].set_tare(list(samples))
        response.success = not why
        response.message = why or 'rest at ' + ', '.join(f'{r * 1e3:.4f}' for r in rest) + ' mm'
        self.say(('warning' if why else 'info', f'tare: {response.message}'))
        return response

    def health(self) -> Health:
        """Each laser's valid fraction since the last report, the port errors, taring."""
        fractions = [valid / count if count else 0.0 for valid, count in self.window]
        ticks = self.window[0][1] if self.window else 0
        self.window = [[0, 0] for _ in self.window]
        values = {f'sensor {i} valid': f'{f:.3f}' for i, f in enumerate(fractions)}
        values |= {'ticks/s': str(ticks), 'sensor rate [Hz]': f'{self.rate_hz:g}'}
        errors = [f'sensor {i}: {port.error}' for i, port in enumerate(self.ports) if port.error]
        if errors:
            return Health(ERROR, '; '.join(errors), values)
        if self.tick < self.tare_ticks:
            return Health(OK, 'taring', values)
        if min(fractions, default=0.0) < 1.0:
            return Health(WARN, f'invalid readings: the worst sensor {min(fractions):.1%} valid', values)
        return Health(OK, 'every reading valid', values)

    def hardware_id(self) -> str:
        return 'ILD1700 on ' + ', '.join(self.settings['ports'])

    def _raw(self, tick: BeamDeflection, samples: list[list[float]]) -> BeamDeflectionRaw:
        """The tick's samples per sensor as rows aligned at the tick's end (module docstring)."""
        rows = max((len(s) for s in samples), default=0)
        block = np.full((rows, len(samples)), np.nan)
        for i, s in enumerate(samples):
            if s:
                block[rows - len(s):, i] = s
        end = tick.header.stamp.sec + 1e-9 * tick.header.stamp.nanosec
        msg = BeamDeflectionRaw(tick=tick.tick, sample_rate_hz=self.rate_hz)
        msg.header.stamp = to_time(end - rows / self.rate_hz)
        msg.header.frame_id = 'beam'
        msg.sensor_position = self.positions
        msg.deflection = block.ravel().tolist()
        return msg

    def _set_tare(self) -> None:
        for i, samples in enumerate(self.tare_samples):
            if samples:
                self.averagers[i].set_tare(samples)
                rest = self.averagers[i].tare_m or 0.0
                self.get_logger().info(f'sensor {i}: rest at {rest * 1e3:.4f} mm '
                                       f'({len(samples)} samples)')
            else:
                self.get_logger().error(f'sensor {i} ({self.positions[i]} m): no samples while taring; '
                                        'it stays invalid')

    def close(self) -> None:
        self.stop()
        self.close_device()


def main(args: list[str] | None = None) -> int:
    """The console script (``ros2 run movingmass_ros sensor_driver``); the exit code."""
    return run(SensorDriverNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
