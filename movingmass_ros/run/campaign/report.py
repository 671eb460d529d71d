"""Running the cases, their figures and the Markdown page (docs/results/reliability.md)."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from movingmass_ros.errors import ConfigError
from movingmass_ros.run.campaign.base import Context, Outcome
from movingmass_ros.run.campaign.cases import CASES


def run_campaign(work: Path, domains: Callable[[], int | None], names: Sequence[str] | None = None,
                 progress: Callable[[int, int], None] | None = None,
                 schedule_cache: Path | None = None) -> dict[str, Outcome]:
    """Run the cases (all, or those named) in order; their outcomes by name (``Context`` for the rest)."""
    chosen = [c for c in CASES if names is None or c.name in names]
    unknown = set(names or ()) - {c.name for c in CASES}
    if unknown:
        raise ConfigError(f'unknown case {sorted(unknown)[0]!r}: expected one of {", ".join(c.name for c in CASES)}')
    ctx = Context(work, domains, schedule_cache=schedule_cache)
    out = {}
    for i, case in enumerate(chosen):
        ctx.realtime = case.realtime
        try:
            out[case.name] = case.run(ctx)
        except Exception as err:  # a case that crashes is a finding of the campaign, not its end
            out[case.name] = Outcome(f'the case failed: {type(err).__name__}: {err}', False)
        if progress is not None:
            progress(i + 1, len(chosen))
    return out


def figures(outcomes: Mapping[str, Outcome], directory: Path) -> dict[str, Path]:
    """A PNG per case with a trace: the applied voltage, the fault and the load on the beam shaded."""
    from movingmass_ros.analysis.plots import plot_runs  # matplotlib only when figures are asked for

    directory.mkdir(parents=True, exist_ok=True)
    out = {}
    for case in CASES:
        trace = outcomes[case.name].values.get('trace') if case.name in outcomes else None
        if trace and trace['t']:
            out[case.name] = plot_runs({'applied voltage': (trace['t'], trace['u'])}, directory / f'{case.name}.png',
                                       'applied voltage (mV)', title=f'{case.name}: {case.fault}',
                                       xlabel='time since the start of the run (s)', spans=trace['spans'])
    return out


SECURITY = """## DDS security on this machine: not available, so the nodes authenticate their own messages

The Fast DDS of the ROS 2 Jazzy wheels (`ros-fastrtps` 2.14.5, `.venv/lib/libfastrtps.so.2.14.5`) is
built without its security plugins: `nm -D` finds no `SecurityManager`, `PKIDH`, `Permissions` or
`AESGCMGMAC` symbol and no `process_data_message_with_security` (only the `_without_security` path),
and `strings` finds no `dds.sec.` property name (in the pinned wheels). Authentication (PKI-DH), access
control and encryption therefore cannot be configured here, and sros2 is not on PyPI. rclpy 7.1.6
does not give a subscription the publisher's GID either (its message info holds timestamps and
sequence numbers only), so a node cannot tell which publisher sent a message. The defence is the
package's own: every control-path message carries an HMAC-SHA256 tag of its fields made with the
rig's key (`movingmass_ros/auth.py`), checked by its subscriber, plus the tick, stamp and content
checks; the `hostile-*` rows above measure it. On a rig whose ROS 2 install has the plugins, SROS2
enclaves would add encryption; the tags stay useful against a process that runs as the rig's user
without the key file."""


SIZES = """## Message sizes: bounded by the nodes, not by DDS

A reader of Fast DDS 2.14 takes a sample of any size: the package's messages have unbounded fields (every
one a `std_msgs/Header`, whose `frame_id` is an unbounded string, and the arrays), and rmw_fastrtps gives
their readers a history that grows with what comes (`PREALLOCATED_WITH_REALLOC`). The one bound the XML
profile can set is a preallocated history (`<historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>` with
`RMW_FASTRTPS_USE_QOS_FROM_XML=1`): its payload size is the type's fixed part, 27 bytes for ShakerCommand,
so it refuses every command, a normal 84-byte one as well as a 10^6-element one (measured:
`test/test_dds.py`). The bound is therefore the nodes': the estimator, the controller and the shaker driver
take the sample and the command serialized (raw subscriptions) and refuse one longer than the configured
layout can be (4228 bytes for a sample of three sensors) before it is deserialized, so a 19 MB sample costs
them a copy, not the conversion of its 4 x 10^6 elements into Python (35-110 ms a subscriber).

What no node can spare is the flood itself: the 19 MB reach each reader as about 300 UDP datagrams on
loopback, more than a socket's receive buffer holds, and the kernel drops datagrams of the plant's samples
with them (about 400 receive-buffer errors a run, `/proc/net/snmp`); the controller goes without samples
for 50-140 ms. It holds the last voltage for `controller.preview_coast_s`, then ramps to 0 V over
`controller.preview_release_s` (it stepped to 0 V: 100-142 % of no control in 6 of 50 runs), predicts
through the missed ticks when the samples return, and does not count the samples of a backlog delivered
at once as commands the shaker driver failed to answer (that opened the loop). `hostile-sample-huge` under
preview, real time, 32 runs on this machine: 24 within 1.5x the clean peak, the others 1.8-8.5x, at most
54 % of no control. The row therefore asserts never worse than no control and reports the factor, and the
share of the ticks after the sample that were served, without bounding it (the flood can take them out for
up to a second). (A writer heartbeat of 50 ms instead of Fast DDS's 3 s was measured too: 13 and 11 of 16
within 1.5x, with and without; not kept.)"""


def markdown(outcomes: Mapping[str, Outcome], command: str, images: Mapping[str, str] | None = None) -> str:
    """docs/results/reliability.md: the table of the campaign (and its figures, paths relative to the file)."""
    lines = ['# Reliability: the fault campaign', '',
             f'Produced by `{command}` on {time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}: every row is a run of '
             'the real nodes (DDS on loopback, a bag recorded), the fault injected as the second column says, the '
             'last column measured from the recorded bag. A tick is 15 ms. `test/run/test_campaign.py` runs the same '
             'cases and fails unless each meets its expectation.', '',
             '| fault | how injected | expected | measured | met |', '|---|---|---|---|---|']
    for case in CASES:
        if case.name in outcomes:
            o = outcomes[case.name]
            lines.append(f'| {case.fault} | {case.injected} | {case.expected} | {o.measured} | '
                         f'{"yes" if o.ok else "**no**"} |')
    lines += ['', SECURITY, '', SIZES]
    if images:
        lines += ['', '## What the shaker got', '',
                  'The voltage applied to the shaker (its driver\'s status) in the runs above; red: the fault, '
                  'grey: the load on the beam.', '']
        lines += [f'![{name}]({path})' for name, path in images.items()]
    return '\n'.join(lines) + '\n'
