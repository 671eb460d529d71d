"""The campaign's table: every case with its fault, what is injected and what is expected."""

from __future__ import annotations

import math

from movingmass_ros.run.campaign.base import Case
from movingmass_ros.run.campaign.gates import _gate_case, _model_error_case, _schedule_case
from movingmass_ros.run.campaign.hostile import (
    _command_injector,
    _forged_recorder_status,
    _forged_truth,
    _hostile_case,
    _huge_sample,
    _in_the_past,
    _mass_defended,
    _passage_injector,
    _pulse_defended,
    _pulse_injector,
    _recorder_status_defended,
    _refused_by,
    _run_complete,
    _sample_injector,
    _speed_zero,
    _status_replay_defended,
    _StatusReplay,
    _unsigned_mass,
    _use_sim_time_case,
)
from movingmass_ros.run.campaign.operations import (
    _config_case,
    _cpu_loaded,
    _recorder_disk_full,
    _recorder_killed,
    _recorder_unwritable,
)
from movingmass_ros.run.campaign.restarts import _controller_killed, _shaker_restarted
from movingmass_ros.run.campaign.sensors import _sensor_case, _stop_case, _stop_under_preview

CASES: tuple[Case, ...] = (
    Case('sensor-nan-1', 'a sensor reads NaN, 1 tick', 'scenario fault `nan` on sensor 1 (0.25 m), valid flag set',
         'sensor dropped, 2 sensors give q1, q2 (the states fed back): control goes on',
         _sensor_case('nan', 1, [1], degrade=True)),
    Case('sensor-out-of-range-10', 'a sensor reads 50 mm, 10 ticks', 'fault `out_of_range` on sensor 2 (0.35 m)',
         'beyond estimator.max_deflection_m: dropped, control goes on with 2 sensors',
         _sensor_case('out_of_range', 10, [2], degrade=True)),
    Case('sensor-inf-10', 'two sensors read +inf, 10 ticks', 'fault `inf` on sensors 0, 1',
         'one sensor cannot give q2: state invalid, 0 V within 2 ticks, control again once valid',
         _sensor_case('inf', 10, [0, 1], degrade=False)),
    Case('sensor-error-forever', 'every sensor reports an error code, for ever', 'fault `error` (invalid, NaN)',
         'state invalid: 0 V within 2 ticks, to the end', _sensor_case('error', math.inf, [], degrade=False)),
    Case('sensor-stop-1', 'the deflection stream stops, 1 tick', 'fault `stop`, real time',
         'the gap is bridged by interpolation, control goes on', _stop_case(1), realtime=True),
    Case('sensor-stop-10', 'the deflection stream stops, 10 ticks', 'fault `stop`, real time',
         'controller: no state for 30 ms, 0 V within 2 ticks (beyond the last sample\'s pipeline latency); control '
         'again after the filter re-settles',
         _stop_case(10), realtime=True),
    Case('sensor-stop-forever', 'the deflection stream stops for ever', 'fault `stop`, real time',
         '0 V within 2 ticks (beyond the last sample\'s pipeline latency), every tick to the end',
         _stop_case(math.inf), realtime=True),
    Case('sensor-stop-forever-preview', 'the deflection stream stops for ever under preview', 'fault `stop` '
         'mid-passage, real time, preview', 'the last voltage held for the coast, then ramped to 0 V over the release '
         '(before: a step to 0 V, 138 % of no control); the beam below no control\'s peak',
         _stop_under_preview, realtime=True),
    Case('gate-drop-first', 'gate 1 pulse missing', 'fault `drop_first`',
         'rejected ("gate 2 without gate 1"); the fallback law (ti), no tv time base',
         _gate_case('drop_first', reject='gate 2 without gate 1')),
    Case('gate-drop-second', 'gate 2 pulse missing', 'fault `drop_second`', 'rejected after the timeout; ti',
         _gate_case('drop_second', reject='no gate 2 pulse')),
    Case('gate-reverse', 'pulses reversed', 'fault `reverse`', 'rejected; ti', _gate_case('reverse', reject='gate')),
    Case('gate-double', 'gate 1 triggers twice (a bounce)', 'fault `double`, 5 ms apart',
         'the bounce is rejected, the passage keeps the first pulse: tv', _gate_case('double')),
    Case('gate-speed', 'implausible speed (pulses 3x too close)', 'fault `speed`, factor 3 (1.65 m/s)',
         'rejected (outside 0.15-1.5 m/s); ti', _gate_case('speed', 3.0, reject='outside')),
    Case('mass-outside-schedule', 'a 0.8 kg load (schedule 0.261-0.509 kg)', 'scenario mass 0.8 kg',
         'tv refused with the reason, ti', _schedule_case(0.8, {}, 'outside the gain schedule')),
    Case('mass-unstable', 'an 8 kg load, schedule up to 8 kg', 'controller.schedule_masses_kg [0.25, 0.55, 4, 8]; '
         'estimator.max_deflection_m 0.05', 'the guard predicts the scheduled loop unstable: tv refused, ti',
         _schedule_case(8.0, {'controller.schedule_masses_kg': [0.25, 0.55, 4.0, 8.0],
                              'estimator.max_deflection_m': 0.05}, 'predicted unstable')),
    Case('model-shaker-weak', 'a shaker half as strong as the model', 'truth shaker.force_constant x0.5, preview',
         'it pushes against its limit and the loop is kept: every sensor below 40 % of no control (before: the '
         'saturation rule opened it, 104 %)', _model_error_case({'shaker.force_constant': 2.3}, {}, 40.0)),
    Case('model-shaker-strong', 'a shaker three times as strong as the model', 'truth shaker.force_constant x3, '
         'preview', 'the loop holds it (the rate weight gives it the gain margin): every sensor below 40 % of no '
         'control (before: 315 %, then opened by the deflection guard near 90 %)',
         _model_error_case({'shaker.force_constant': 13.8}, {}, 40.0)),
    Case('model-voltage-limit-2v', 'a 2 V voltage limit (the plan wants 2.5 V)', 'shaker.voltage_limit_v 2.0, '
         'preview', 'the push held at 2 V, never beyond: every sensor below 40 % of no control (before: 103.6 % at '
         '0.25 m)',
         _model_error_case({}, {'shaker.voltage_limit_v': 2.0}, 40.0)),
    Case('controller-killed', 'the controller is killed mid-passage, restarted', 'SIGKILL 1 s after entry, real '
         'time, 0.1 m/s, then a new process (schedule from the cache)', 'watchdog 0 V within timeout + ramp; the new '
         'controller commands again while the load is on the beam, without a jump (tv once the latched passage '
         'arrives)',
         _controller_killed, realtime=True),
    Case('shaker-restarted', 'the shaker driver is killed mid-passage, restarted', 'SIGKILL, real time, then a '
         'new process', 'the new driver applies none of the latched (old) commands, only fresh ones; no jump',
         _shaker_restarted, realtime=True),
    Case('hostile-passage-speed-zero', 'a passage announced with speed 0', 'LoadPassage (signed) speed 0, '
         'mid-passage', 'refused by the controller (it crashed on a division by zero); control goes on',
         _hostile_case(_passage_injector(_speed_zero),
                       _refused_by('refused_messages', 'the passage')), realtime=True),
    Case('hostile-passage-past', 'a passage whose entry is in the past', 'LoadPassage (signed), entry 0.37 s ago, '
         'decided then', 'refused (a wrong time base before); control goes on',
         _hostile_case(_passage_injector(_in_the_past), _refused_by('refused_messages', 'the passage')), realtime=True),
    Case('hostile-passage-reused-id', 'the real passage id announced again with other values', 'LoadPassage '
         '(signed), id 1, mass 0.261 kg', 'refused; the real passage keeps its values',
         _hostile_case(_passage_injector(lambda m, _o: setattr(m, 'mass', 0.261)),
                       _refused_by('refused_messages', 'the passage')), realtime=True),
    Case('hostile-command-high-tick', 'a 4 V shaker command with a tick 105 ahead', 'ShakerCommand (signed) '
         'tick + 105, stamped now', 'refused (before: applied, then the real commands ignored 1.7 s)',
         _hostile_case(_command_injector(True, 105), _refused_by('refused_commands', 'the command')), realtime=True),
    Case('hostile-command-unauthenticated', 'a 4 V shaker command from another process', 'ShakerCommand without '
         'the key (ros2 topic pub), the next tick', 'refused: only the controller\'s commands are applied',
         _hostile_case(_command_injector(False, 1), _refused_by('refused_commands', 'the command')), realtime=True),
    Case('hostile-sample-high-tick', 'a deflection sample with tick 10^12', 'BeamDeflection (signed), tick 10^12',
         'refused (before: no modal state for the rest of the run)', _hostile_case(
             _sample_injector, _refused_by('refused_samples', 'the sample')), realtime=True),
    Case('hostile-pulse-before-load', 'a stray gate pulse with the load\'s sequence number', 'GatePulse (signed) '
         '{gate 1, sequence 1} at 0.1 s', 'the real pulses still make the passage (before: rejected)',
         _hostile_case(_pulse_injector, _pulse_defended), realtime=True),
    Case('hostile-mass-unsigned', 'an unsigned 5 kg mass between the gate pulses', 'LoadMass without the key '
         '(ros2 topic pub), preview', 'refused by the light gate: the passage keeps the real mass (before: 5 kg, '
         'preview planned for it, 17.7x the clean peak)', _hostile_case(_unsigned_mass, _mass_defended, 'preview'),
         realtime=True),
    Case('hostile-recorder-status-forged', 'a forged recorder status: disk full, another bag', 'RecorderStatus '
         'without the key', 'sim-run reports the real bag and no error (before: the forged ones)',
         _hostile_case(_forged_recorder_status, _recorder_status_defended)),
    Case('hostile-truth-high-tick', 'a forged noise-free sample of tick 10^12', '/sim/deflection_true without the '
         'key, real time', 'the run goes to its last tick (before: cut 1 s later)',
         _hostile_case(_forged_truth, _run_complete), realtime=True),
    Case('hostile-sample-huge', 'a deflection sample of a million floats, wrong tag', 'BeamDeflection 4 x 10^6 '
         'elements (19 MB), preview', 'refused on its serialized size, never deserialized (before: the tag first, '
         '1.3 s; the plant\'s ticks 0.7 s late); control kept, never worse than no control (its flood of the '
         'loopback: see "Message sizes")',
         # its 19 MB overflow the loopback's receive buffers: the ticks after it can be lost for up to a second,
         # far more than 10 % of them; the row asserts the defence and never worse than no control, and reports
         # the share served
         _hostile_case(_huge_sample, _refused_by('refused_samples', 'the sample'), 'preview', math.inf, 0.0),
         realtime=True),
    Case('hostile-status-replayed', 'genuine shaker statuses sent again 1 s late', '100 ShakerStatus copied off '
         'the topic, in order, preview', 'refused by the controller and the plant: the loop stays closed, control kept '
         '(before: opened at 3.7 V, 149 % of no control)', _hostile_case(_StatusReplay, _status_replay_defended,
                                                                          'preview'), realtime=True),
    Case('hostile-use-sim-time', '`ros2 param set /shaker_driver use_sim_time true`', 'parameter service, '
         'mid-passage', 'refused with the reason (before: accepted, the watchdog froze)', _use_sim_time_case,
         realtime=True),
    Case('config-missing', 'a key missing', '`beam.length_m` deleted from the parameter file',
         'the node refuses to start, one line naming the key', _config_case(
             lambda p: p['beam'].pop('length_m'), 'beam.length_m')),
    Case('config-type', 'a wrong type', '`controller.r_weight: "small"`', 'refuses, one line',
         _config_case(lambda p: p['controller'].update(r_weight='small'), 'controller.r_weight', 'controller')),
    Case('config-integers', 'integers where floats are expected', '`controller.q_weights: [1000, 100, 10]`',
         'refuses, one line saying to write a decimal point', _config_case(
             lambda p: p['controller'].update(q_weights=[1000, 100, 10]), 'controller.q_weights',
             says='decimal point')),
    Case('config-length', 'a weight vector of the wrong length', '`controller.q_weights: [1000.0, 100.0]` (3 '
         'modes)', 'refuses, one line', _config_case(
             lambda p: p['controller'].update(q_weights=[1000.0, 100.0]), 'controller.q_weights')),
    Case('config-negative', 'a negative length', '`beam.length_m: -0.6`', 'refuses, one line',
         _config_case(lambda p: p['beam'].update(length_m=-0.6), 'beam.length_m')),
    Case('config-singular', 'sensors that make Psi singular', 'two sensors at 0.15 m',
         'refuses, one line with the condition number',
         _config_case(lambda p: p['sensors'].update(positions_m=[0.15, 0.15, 0.35]), 'sensors.positions_m')),
    Case('config-actuator-node', 'actuator at a node of a controlled mode', '`shaker.position_m: 0.3` (mode 2 node)',
         'refuses, one line', _config_case(lambda p: p['shaker'].update(position_m=0.3), 'shaker.position_m',
                                           'controller')),
    Case('recorder-killed', 'the recorder is killed', 'SIGKILL at tick 150, real time', 'the loop runs on; '
         '`bag recover` keeps all but at most the last 1 s', _recorder_killed, realtime=True),
    Case('recorder-disk-full', 'the disk fills up', 'RLIMIT_FSIZE on the recorder at tick 60, real time',
         'reported on the diagnostics and in the log; the loop runs on', _recorder_disk_full, realtime=True),
    Case('recorder-unwritable', 'the bag directory cannot be created', 'runs root below a regular file',
         'reported; the loop runs on', _recorder_unwritable),
    Case('cpu-loaded', 'both cores busy with other work', 'two spinning processes during a real-time run',
         'SCHED_FIFO control path: every command at the shaker within its 50 ms watchdog (p99) but those the '
         'host delayed (a stall probe per core), no sample lost (where FIFO is not allowed: the late commands '
         'counted)', _cpu_loaded, realtime=True),
)
