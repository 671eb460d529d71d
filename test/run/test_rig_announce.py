"""`movingmass announce` in a real-time graph whose light gates see nothing of the load (its first pulse
dropped: the gates reject the passage): a tv and a preview passage announced by the command (a process of
its own beside the graph, with the run's key) give the peaks of the same passage announced by the gates,
within 1 % of no control at every sensor. A second announce whose load would share the beam with the first is refused;
a hand-typed (unsigned) passage is refused by the controller and changes nothing."""

import subprocess
import sys

import pytest
from movingmass_interfaces.msg import LoadPassage

from movingmass_ros import params
from movingmass_ros.nodes.common import EVENT_QOS, PASSAGE, seconds, to_time
from movingmass_ros.run.graph import run_graph
from movingmass_ros.run.launcher import RunKey
from movingmass_ros.scenario import scenario_from_dict

pytestmark = [pytest.mark.integration, pytest.mark.realtime]

MASS, SPEED, ENTRY = 0.371, 0.5, 6.0     # the entry leaves the commands (two at once, beside the graph) time to join
GATED_ENTRY = 1.2     # the gated references need no time before the load: on the same tick grid (6.0 s = 400 ticks)
AFTER = 1.0


def _doc(gates: bool):
    doc = {'loads': [{'mass_kg': MASS, 'speed_m_s': SPEED, 'entry_s': GATED_ENTRY if gates else ENTRY}],
           't_after_s': AFTER}
    if not gates:
        doc['faults'] = {'gates': [{'load': 0, 'kind': 'drop_first'}]}
    return doc


def _announced_run(cfg, control, ros_env, ros_domain, tmp_path, forge=False):
    """The run with the command announcing the load, the commands' outputs (first, second) and the passages the
    controller refused (its diagnostics)."""
    key = RunKey()
    procs: list[subprocess.Popen] = []
    observers = []

    def announce(*extra):
        return subprocess.Popen([sys.executable, '-m', 'movingmass_ros.cli', 'announce', '--mass', str(MASS),
                                 '--speed', str(SPEED), '--set', f'security.key_file={key.path}', *extra],
                                env=ros_env, pass_fds=(key.fd,), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)

    def hook(observer, _processes):
        observers[:] = [observer]
        if not procs and observer.deflection:
            k = min(observer.deflection)
            t0 = seconds(observer.deflection[k].header.stamp) - k * cfg.controller.period_s
            procs.append(announce('--entry-at', f'{t0 + ENTRY:.6f}'))
            procs.append(announce('--entry-at', f'{t0 + ENTRY + 0.5:.6f}'))   # would share the beam with it
            if forge:              # hand-typed: right timing, a mass ten times the ball's, no tag
                lead = cfg.light_gates.distance_to_beam_m / SPEED
                msg = LoadPassage(passage_id=7, valid=True, speed=SPEED, mass=10 * MASS,
                                  traverse_time=cfg.beam.length_m / SPEED)
                msg.header.stamp = msg.gate_second_stamp = observer.get_clock().now().to_msg()
                now = seconds(msg.header.stamp)
                msg.gate_first_stamp = to_time(now - cfg.light_gates.spacing_m / SPEED)
                msg.entry_stamp = to_time(now + lead)
                msg.exit_stamp = to_time(now + lead + cfg.beam.length_m / SPEED)
                observer.create_publisher(LoadPassage, PASSAGE, EVENT_QOS).publish(msg)

    try:
        result = run_graph(cfg.updated({'controller.mode': control}), scenario_from_dict(_doc(False), cfg),
                           lockstep=False, domain=ros_domain, run_dir=tmp_path / control, key=key, hook=hook)
        outs = [(*p.communicate(timeout=60), p.returncode) for p in procs]
    finally:
        key.close()
    refused = max((d.refused_messages for d in observers[0].diagnostics), default=0) if observers else 0
    used = {c.passage_id for c in observers[0].command.values() if c.passage_id} if observers else set()
    return result, outs, refused, used


def _gated_peak(cfg, control, ros_domain, tmp_path):
    return run_graph(cfg.updated({'controller.mode': control}), scenario_from_dict(_doc(True), cfg),
                     lockstep=False, domain=ros_domain, run_dir=tmp_path / f'{control}_gated')['peak_deflection']


def test_announced_tv_and_preview_passages_run_as_with_the_gates(ros_env, ros_domain, tmp_path):
    cfg = params.load()
    none = _gated_peak(cfg, 'none', ros_domain, tmp_path)
    for control in ('tv', 'preview'):
        result, outs, refused, used = _announced_run(cfg, control, ros_env, ros_domain, tmp_path,
                                                     forge=control == 'tv')
        (out1, err1, rc1), (out2, err2, rc2) = outs
        assert rc1 == 0 and 'announced: 0.371 kg at 0.500 m/s' in out1, (control, out1, err1)
        assert rc2 == 2 and 'would be on the beam with it' in err2, (control, out2, err2)
        gated = _gated_peak(cfg, control, ros_domain, tmp_path)
        off = {x: abs(result['peak_deflection'][x] - gated[x]) / none[x] for x in none}
        assert max(off.values()) <= 0.01, (control, off, result['peak_deflection'], gated, none)
        announced = int(out1.split('passage ')[1].split()[0])
        assert used == {announced}, (control, used, announced)    # the law ran on the announced passage alone
        assert control != 'preview' or max(gated[x] / none[x] for x in none) < 0.5, (gated, none)
        assert refused >= (1 if control == 'tv' else 0), (control, refused)       # the hand-typed one
