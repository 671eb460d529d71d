"""Cases: careless or hostile messages and parameters (unsigned, forged, replayed, oversized, out of
time), each judged on what the loop did after it."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from movingmass_ros import params
from movingmass_ros.nodes.common import seconds, to_time
from movingmass_ros.run.campaign.base import (
    ENTRY,
    FAULT_AT,
    KEPT,
    MASS,
    SPEED,
    Context,
    Outcome,
    Recorded,
    T,
    _kept,
    _load,
)
from movingmass_ros.run.campaign.gates import _law_on_beam
from movingmass_ros.run.campaign.restarts import _applied

_INJECT_AT = FAULT_AT            # s of plant time: mid-passage (the load entered at 0.6 s)
_SPARED = 10                     # ticks after the bad message that the 90 % rule does not count


class _Injector:
    """A run hook: publishes one message (``build(observer)``) on ``topic`` once the plant reaches
    ``_INJECT_AT`` and the publisher is matched, signed with the run's key when ``signed`` (a buggy tool
    on the rig that holds the key) or not (anyone else). ``tick`` is then the plant's tick at the time."""

    def __init__(self, topic: str, msg_type: type, qos: Any, build: Callable[[Any], Any], signed: bool = True,
                 at_s: float = _INJECT_AT, repeat: bool = False) -> None:
        self.topic, self.msg_type, self.qos, self.build, self.signed, self.at_s, self.repeat = \
            topic, msg_type, qos, build, signed, at_s, repeat
        self.pub: Any = None
        self.tick: int | None = None       # the plant's tick at the (first) message
        self.last_tick: int | None = None  # ... at the last one
        self.message: Any = None

    def __call__(self, observer: Any, _processes: Any) -> None:
        """One message, or with ``repeat`` one each plant tick from ``at_s`` to the end."""
        if self.pub is None:
            self.pub = observer.create_publisher(self.msg_type, self.topic, self.qos)
        if (self.tick is not None and not self.repeat) or observer.plant_tick * T < self.at_s \
                or self.pub.get_subscription_count() < 1 or observer.plant_tick == self.last_tick:
            return
        msg = self.build(observer)
        if self.signed:
            observer.auth.sign(self.topic, msg)
        self.pub.publish(msg)
        self.message, self.last_tick = msg, observer.plant_tick
        if self.tick is None:
            self.tick = observer.plant_tick


class _ParameterSetter:
    """A run hook: ``ros2 param set /NODE NAME VALUE`` mid-passage; ``result`` is the node's answer."""

    def __init__(self, node: str, parameter: Any) -> None:
        self.node, self.parameter = node, parameter
        self.client: Any = None
        self.future: Any = None
        self.tick: int | None = None
        self.result: Any = None

    def __call__(self, observer: Any, _processes: Any) -> None:
        from rclpy.parameter_client import AsyncParameterClient

        if self.client is None:
            self.client = AsyncParameterClient(observer, self.node)
        if self.future is None and observer.plant_tick * T >= _INJECT_AT and self.client.services_are_ready():
            self.future, self.tick = self.client.set_parameters([self.parameter]), observer.plant_tick
        if self.future is not None and self.future.done() and self.result is None:
            self.result = self.future.result().results[0]


def _authentic(auth: Any, topic: str, messages: Iterable[Any]) -> list[Any]:
    return [m for m in messages if not auth.problem(topic, m)]


def _shift_passage(msg: Any, dt: float) -> None:
    """Move every time of a passage announcement by ``dt`` seconds."""
    for name in ('gate_first_stamp', 'gate_second_stamp', 'entry_stamp', 'exit_stamp'):
        setattr(msg, name, to_time(seconds(getattr(msg, name)) + dt))
    msg.header.stamp = to_time(seconds(msg.header.stamp) + dt)


def _served(rec: Recorded, after_tick: int, auth: Any) -> tuple[float, str]:
    """Of the real ticks after ``after_tick`` (+ _SPARED), the share estimated, controlled and applied;
    and what the shaker applied that the controller did not command ('' if nothing)."""
    from movingmass_ros.nodes.common import COMMAND, DEFLECTION, MODAL_STATE

    real_states = {m.tick for m in _authentic(auth, MODAL_STATE, rec.state_log) if m.valid}
    commands = _authentic(auth, COMMAND, [c for _ns, c in rec.command_log])
    commanded: dict[int, set[float]] = {}
    for c in commands:
        commanded.setdefault(c.tick, set()).add(c.voltage)
    applied = [st for _ns, st in rec.status if _applied(st)]
    stray = [st for st in applied if st.voltage not in commanded.get(st.tick, set())]
    applied_ticks = {st.tick for st in applied}
    real_samples = _authentic(auth, DEFLECTION, rec.deflection.values())
    ticks = sorted(m.tick for m in real_samples if m.tick > after_tick + _SPARED)
    served = [k for k in ticks if k in real_states and k in commanded and k in applied_ticks]
    share = len(served) / len(ticks) if ticks else 0.0
    return share, (f'{len(stray)} statuses applied a voltage no authentic command gave (e.g. {stray[0].voltage:+.3f} '
                   f'V at tick {stray[0].tick})' if stray else '')


def _hostile_case(injector: Callable[[], Any], refused: Callable[[Recorded, Any], tuple[bool, str]],
                  control: str = 'tv', within: float = KEPT, served_min: float = 0.9) -> Callable[[Context], Outcome]:
    """A passage with one bad message (or burst): no node dies, the shaker applies only what the
    controller commanded, at least ``served_min`` of the real ticks after it are served, the defence
    (``refused``) says it took the message out, and under preview control is kept (:func:`_kept`, ``within``
    x the clean run)."""

    def run(ctx: Context) -> Outcome:
        hook = injector()
        rec = ctx.run('hostile', _load(after=0.5), control=control, single_process=False, hook=hook)
        if getattr(hook, 'tick', None) is None:
            return Outcome('the bad message was never sent (publisher not matched)', False)
        share, stray = _served(rec, hook.tick, rec.auth)
        defended, how = refused(rec, hook)
        kept, peak = _kept(ctx, rec, control, within) if control == 'preview' else (True, '')
        ok = share >= served_min and not stray and defended and kept
        text = (f'{how}; {share:.0%} of the real ticks after it (its next {_SPARED} excepted) estimated, '
                f'controlled and applied; the shaker applied only commanded voltages; no node died'
                + (f'; {peak}' if peak else '') if ok else
                f'defended {defended} ({how}), served {share:.0%}, {stray or "no stray voltage"}'
                + (f', {peak}' if peak else ''))
        return Outcome(text, ok, {'served': share, 'tick': hook.tick})

    return run


def _unsigned_mass() -> _Injector:
    """An unsigned LoadMass of 5 kg (``ros2 topic pub``) between the load's two gate pulses, when the light
    gate has the real mass and has not yet decided the passage (finding: it took 5 kg into the passage)."""
    from movingmass_interfaces.msg import LoadMass

    from movingmass_ros.core.plant import gate_lead_s
    from movingmass_ros.nodes.common import EVENT_QOS, MASS

    cfg = params.load()
    first = ENTRY - gate_lead_s(cfg, SPEED)
    second = ENTRY - cfg.light_gates.distance_to_beam_m / SPEED

    def build(observer: Any) -> Any:
        msg = LoadMass(passage_id=0, mass=5.0, source='operator')
        msg.header.stamp = observer.get_clock().now().to_msg()
        return msg

    return _Injector(MASS, LoadMass, EVENT_QOS, build, signed=False, at_s=0.5 * (first + second))


def _mass_defended(rec: Recorded, _hook: Any) -> tuple[bool, str]:
    real = [p for p in rec.passages if p.valid]
    ok = bool(real) and all(abs(p.mass - MASS) < 1e-9 for p in real)
    return ok, (f'the passage kept the real {MASS:g} kg' if ok else
                f'the passage took {[p.mass for p in real]} kg')


def _forged_recorder_status() -> _Injector:
    """Unsigned RecorderStatus messages saying the disk is full, with another bag path, from mid-passage to
    the end (finding: sim-run's result gave the forged bag and error)."""
    from movingmass_interfaces.msg import RecorderStatus

    from movingmass_ros.nodes.common import RECORDER_STATUS, STREAM_QOS

    def build(observer: Any) -> Any:
        msg = RecorderStatus(bag_path='/tmp/not-this-runs-bag', ok=False, error='No space left on device',
                             last_tick=10**9)
        msg.header.stamp = observer.get_clock().now().to_msg()
        return msg

    return _Injector(RECORDER_STATUS, RecorderStatus, STREAM_QOS, build, signed=False, repeat=True)


def _recorder_status_defended(rec: Recorded, _hook: Any) -> tuple[bool, str]:
    bag, error = rec.result['bag'], rec.result['recorder_error']
    ok = bool(bag) and bag != '/tmp/not-this-runs-bag' and (Path(bag) / 'metadata.yaml').is_file() and not error
    return ok, (f'sim-run reports the real bag ({Path(bag).name}) and no recorder error' if ok else
                f'sim-run reports bag {bag!r}, error {error!r}')


def _forged_truth() -> _Injector:
    """An unsigned /sim/deflection_true of tick 10^12 (finding: sim-run took the run as finished and cut it)."""
    from movingmass_interfaces.msg import BeamDeflection

    from movingmass_ros.nodes.common import STREAM_QOS, TRUTH

    def build(observer: Any) -> Any:
        msg = BeamDeflection(tick=10**12, sensor_position=[0.15, 0.25, 0.35], deflection=[0.0] * 3,
                             valid=[True] * 3, sample_count=[1] * 3)
        msg.header.stamp = observer.get_clock().now().to_msg()
        return msg

    return _Injector(TRUTH, BeamDeflection, STREAM_QOS, build, signed=False)


def _run_complete(rec: Recorded, _hook: Any) -> tuple[bool, str]:
    missed = rec.result['missed_ticks']
    return missed == 0, f'the run went to its last tick ({missed} ticks missed)'


_HUGE = 1_000_000     # elements of an oversized array (8 MB of float64)


def _huge_sample() -> _Injector:
    """A BeamDeflection of a million floats per field, with a wrong tag (finding: the tag was computed over
    them first, 1.3 s, and the plant's ticks came 0.7 s late)."""
    import secrets

    from movingmass_interfaces.msg import BeamDeflection

    from movingmass_ros.nodes.common import DEFLECTION, STREAM_QOS

    def build(observer: Any) -> Any:
        real = observer.deflection[max(observer.deflection)]
        msg = BeamDeflection(tick=real.tick + 1, sensor_position=[0.25] * _HUGE, deflection=[-1e-3] * _HUGE,
                             valid=[True] * _HUGE, sample_count=[1] * _HUGE, auth=list(secrets.token_bytes(16)))
        msg.header = real.header
        return msg

    return _Injector(DEFLECTION, BeamDeflection, STREAM_QOS, build, signed=False)


class _StatusReplay:
    """A run hook: keeps the shaker driver's genuine statuses off the topic and, mid-passage, publishes them
    again in order, one an executor turn, those of 1 s before, ``count`` of them (a topic replayed late;
    finding: accepted, the answered tick went back, the preview loop opened at 3.7 V: 149 % of no control)."""

    def __init__(self, count: int = 100) -> None:
        self.count = count
        self.kept: list[Any] = []
        self.old: list[Any] = []
        self.pub: Any = None
        self.tick: int | None = None

    def __call__(self, observer: Any, _processes: Any) -> None:
        from movingmass_interfaces.msg import ShakerStatus

        from movingmass_ros.nodes.common import STATUS, STREAM_QOS

        if self.pub is None:
            self.pub = observer.create_publisher(ShakerStatus, STATUS, STREAM_QOS)
            observer.create_subscription(ShakerStatus, STATUS, self.kept.append, STREAM_QOS)
        now = observer.plant_tick
        if self.tick is None:
            if now * T < _INJECT_AT or self.pub.get_subscription_count() < 1:
                return
            self.tick = now
            self.old = [st for st in self.kept if st.tick >= now - round(1.0 / T)][:self.count]
        if self.old:
            self.pub.publish(self.old.pop(0))


def _status_replay_defended(rec: Recorded, hook: Any) -> tuple[bool, str]:
    opened = sorted({c.reason for k, c in rec.command.items() if k >= hook.tick and 'open loop' in c.reason})
    return not opened, ('the controller kept its loop closed (the old statuses refused)' if not opened else
                        f'the loop opened: {opened[0]}')


def _count(rec: Recorded, field_name: str) -> int:
    """The largest refusal count a node reported (ShakerStatus.refused_commands, ModalState.refused_samples,
    ControllerDiagnostics.refused_messages)."""
    if field_name == 'refused_commands':
        values = [st.refused_commands for _ns, st in rec.status]
    elif field_name == 'refused_samples':
        values = [m.refused_samples for m in rec.state_log]
    else:
        values = [d.refused_messages for d in rec.diagnostics]
    return max(values, default=0)


def _refused_by(field_name: str, what: str) -> Callable[[Recorded, Any], tuple[bool, str]]:
    def check(rec: Recorded, _hook: Any) -> tuple[bool, str]:
        n = _count(rec, field_name)
        return n >= 1, f'{what}: refused ({field_name} = {n})'
    return check


def _speed_zero(msg: Any, _observer: Any) -> None:
    msg.speed, msg.passage_id = 0.0, 9


def _in_the_past(msg: Any, observer: Any) -> None:
    """Passage 9, its entry 0.37 s ago (decided then)."""
    msg.passage_id = 9
    _shift_passage(msg, observer.get_clock().now().nanoseconds * 1e-9 - 0.37 - seconds(msg.entry_stamp))


def _passage_injector(change: Callable[[Any, Any], None]) -> Callable[[], _Injector]:
    """A copy of the real (latched) passage announcement with ``change(msg, observer)`` applied."""
    from movingmass_interfaces.msg import LoadPassage

    from movingmass_ros.nodes.common import EVENT_QOS, PASSAGE

    def build(observer: Any) -> Any:
        real = next(p for p in observer.passages if p.valid)
        msg = LoadPassage()
        for name in LoadPassage.get_fields_and_field_types():
            setattr(msg, name, getattr(real, name))
        change(msg, observer)
        return msg

    return lambda: _Injector(PASSAGE, LoadPassage, EVENT_QOS, build)


def _command_injector(signed: bool, tick_ahead: int) -> Callable[[], _Injector]:
    """A 4 V ShakerCommand stamped now, ``tick_ahead`` ticks beyond the plant's tick."""
    from movingmass_interfaces.msg import ShakerCommand

    from movingmass_ros.nodes.common import COMMAND, STREAM_QOS

    def build(observer: Any) -> Any:
        msg = ShakerCommand(tick=observer.plant_tick + tick_ahead, voltage=4.0, voltage_unsaturated=4.0)
        msg.header.stamp = observer.get_clock().now().to_msg()
        return msg

    return lambda: _Injector(COMMAND, ShakerCommand, STREAM_QOS, build, signed=signed)


def _sample_injector() -> _Injector:
    """A BeamDeflection of tick 10^12 (finding: the estimator dropped every real sample after it)."""
    from movingmass_interfaces.msg import BeamDeflection

    from movingmass_ros.nodes.common import DEFLECTION, STREAM_QOS

    def build(observer: Any) -> Any:
        real = observer.deflection[max(observer.deflection)]
        msg = BeamDeflection(tick=10**12, sensor_position=list(real.sensor_position), deflection=[-5e-3] * 3,
                             valid=[True] * 3, sample_count=[1] * 3)
        msg.header = real.header
        return msg

    return _Injector(DEFLECTION, BeamDeflection, STREAM_QOS, build)


def _pulse_injector() -> _Injector:
    """A stray GatePulse {gate 1, sequence 1} 0.2 s before the load's own (finding: the real one was
    discarded as a repeat and the load rejected)."""
    from movingmass_interfaces.msg import GatePulse

    from movingmass_ros.nodes.common import GATE_PULSE, STREAM_QOS

    def build(observer: Any) -> Any:
        msg = GatePulse(gate=0, sequence=1)
        msg.header.stamp = observer.get_clock().now().to_msg()
        return msg

    return _Injector(GATE_PULSE, GatePulse, STREAM_QOS, build, at_s=0.1)


def _pulse_defended(rec: Recorded, _hook: Any) -> tuple[bool, str]:
    modes = _law_on_beam(rec)
    real = [p for p in rec.passages if p.valid and abs(p.speed - SPEED) < 1e-6]
    ok = bool(real) and modes.get('tv', 0) > 0 and modes.get('ti', 0) <= 1
    return ok, (f'the real load was accepted ({real[0].speed:.4f} m/s) and controlled tv for {modes.get("tv", 0)} '
                f'ticks' if real else f'the real load was not accepted: {[p.reason for p in rec.passages]}')


def _param_defended(rec: Recorded, hook: Any) -> tuple[bool, str]:
    r = hook.result
    ok = r is not None and not r.successful and 'cannot change' in r.reason
    return ok, f'refused: "{r.reason}"' if r is not None else 'no answer'


def _use_sim_time_case(ctx: Context) -> Outcome:
    from rclpy.parameter import Parameter

    setter = _ParameterSetter('shaker_driver', Parameter('use_sim_time', Parameter.Type.BOOL, True))
    rec = ctx.run('hostile_use_sim_time', _load(after=0.5), single_process=False, hook=setter)
    if setter.tick is None:
        return Outcome('the parameter service was never reached', False)
    share, stray = _served(rec, setter.tick, rec.auth)
    defended, how = _param_defended(rec, setter)
    ok = defended and share >= 0.9 and not stray
    return Outcome(f'{how}; {share:.0%} of the real ticks after it served' if ok else
                   f'{how}, served {share:.0%}, {stray}', ok, {'served': share})
