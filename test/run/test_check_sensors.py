"""The lasers on the running graph (the simulated rig in real time, its lasers with offsets and 2 um noise,
no control): `movingmass check-sensors --json` reports each laser's rest at its offset and its noise within
20 % of the configured one; /sim_plant/tare (std_srvs/Trigger, as `ros2 service call` sends it) moves the
published rest position by the offset, to zero; a tare while the load is on the beam is refused, naming it."""

import json
import subprocess
import sys

import numpy as np
import pytest
from std_srvs.srv import Trigger

from movingmass_ros import params
from movingmass_ros.run.graph import run_graph
from movingmass_ros.run.launcher import RunKey
from movingmass_ros.scenario import scenario_from_dict

pytestmark = [pytest.mark.integration, pytest.mark.realtime]

OFFSET = (1e-4, -5e-5, 2e-5)     # m, the simulated lasers' rest errors
NOISE = 2e-6                     # m
ENTRY = 7.0                      # s: the beam is empty until its load's gate pulses, 0.3 s before


def test_check_sensors_reports_offset_and_noise_and_a_tare_removes_the_offset_but_not_with_a_load(ros_env, ros_domain,
                                                                                                  tmp_path):
    cfg = params.load().updated({'simulation.sensor_offset_m': list(OFFSET), 'simulation.sensor_noise_m': NOISE,
                                 'controller.mode': 'none'})
    T = cfg.controller.period_s
    doc = {'loads': [{'mass_kg': 0.371, 'speed_m_s': 0.5, 'entry_s': ENTRY}], 't_after_s': 0.3}
    key = RunKey()
    state: dict = {'tares': []}

    def hook(observer, _processes):
        t = max(observer.deflection, default=0) * T
        state['observer'] = observer
        if 'check' not in state:
            state['check'] = subprocess.Popen(
                [sys.executable, '-m', 'movingmass_ros.cli', 'check-sensors', '--duration', '1.5', '--json',
                 '--set', f'security.key_file={key.path}'], env=ros_env, pass_fds=(key.fd,), stdout=subprocess.PIPE,
                stderr=subprocess.PIPE, text=True)
            state['client'] = observer.create_client(Trigger, '/sim_plant/tare')
            return
        due = (state['check'].poll() is not None and not state['tares']) or (
            t > ENTRY + 0.3 and len(state['tares']) == 1)   # at rest once the check is done; with the load on
        if due and state['client'].service_is_ready():
            state['tares'].append((t, state['client'].call_async(Trigger.Request())))

    try:
        run_graph(cfg, scenario_from_dict(doc, cfg), lockstep=False, domain=ros_domain, run_dir=tmp_path / 'run',
                  key=key, hook=hook)
        out, err = state['check'].communicate(timeout=60)
    finally:
        key.close()
    assert state['check'].returncode == 0, err
    checked = json.loads(out)['sensors']
    for s, offset in zip(checked, OFFSET, strict=True):
        assert abs(s['rest_m'] - offset) < 1.5e-6, (s, offset)
        assert abs(s['noise_std_m'] / NOISE - 1.0) <= 0.2, s
        assert s['valid_fraction'] == 1.0 and abs(s['rate_hz'] * T - 1.0) < 0.1, s

    (t_tare, first), (t_loaded, second) = state['tares']
    assert first.done() and first.result().success, first.result().message if first.done() else 'no answer'
    assert second.done() and not second.result().success, second.result()
    assert 'load 1 (0.371 kg) is announced or on the beam' in second.result().message, second.result().message
    samples = state['observer'].deflection
    mean = {}
    for name, (a, b) in {'before': (1.0, t_tare - 0.1), 'after': (t_tare + 0.2, ENTRY - 0.35)}.items():
        w = np.array([samples[k].deflection for k in samples if a <= k * T <= b])
        assert len(w) > 60, (name, len(w))
        mean[name] = w.mean(axis=0)
    assert np.allclose(mean['after'] - mean['before'], -np.array(OFFSET), atol=1.5e-6), mean
    assert np.allclose(mean['after'], 0.0, atol=1.5e-6), mean
    assert ENTRY < t_loaded < ENTRY + 1.2
