"""The Foxglove layout (analysis/foxglove_layout.py, config/movingmass.layout.json): the shipped file is the one
of config/rig.yaml, every path it reads exists in the messages the live view forwards and the bags hold, and
its beam-shape script, run by Node.js, draws the same w(x) as the model's mode shapes."""

import json
import re
import shutil
import subprocess

import numpy as np
import pytest
from movingmass_interfaces.msg import ModalState

from movingmass_ros import params
from movingmass_ros.analysis.foxglove_layout import SHAPE_POINTS, SHAPE_TOPIC, layout_json, message_paths, shape_script
from movingmass_ros.core.beam import BeamModel
from movingmass_ros.nodes.live_view import FORWARDED
from movingmass_ros.nodes.recording import RECORDED
from movingmass_ros.paths import share_dir

CONFIG_DIR = share_dir() / 'config'
LAYOUT = CONFIG_DIR / 'movingmass.layout.json'


def test_the_shipped_layout_is_the_one_of_the_rig_file():
    """Regenerate with: movingmass layout -o config/movingmass.layout.json"""
    assert LAYOUT.read_text() == layout_json(params.load(CONFIG_DIR / 'rig.yaml'))


def _fields(cls: type) -> dict[str, str]:
    return cls.get_fields_and_field_types()


def test_every_path_of_the_layout_reads_a_forwarded_topic_and_a_field_its_message_has():
    document = json.loads(LAYOUT.read_text())
    paths = sorted(set(message_paths(document)))
    checked = []
    for path in paths:
        topic, _, rest = path.partition('.')
        if topic == SHAPE_TOPIC:
            assert re.fullmatch(r'(x_m|w_m)\[:\]', rest), path     # the script's output: {x_m, w_m}
            continue
        assert topic in FORWARDED, f'{path}: {topic} is not forwarded by the live view'
        if rest:
            field = re.match(r'[a-z_]+', rest).group(0)
            assert field in _fields(FORWARDED[topic][0]), f'{path}: no field {field} in {FORWARDED[topic][1]}'
        checked.append(path)
    bagged = [p for p in checked if p.partition('.')[0] in RECORDED]
    print(f'{len(paths)} paths; {len(checked)} on forwarded topics with their fields, {len(bagged)} of them in the '
          f'bags too (/diagnostics is live only)')
    assert {p.partition('.')[0] for p in checked} - set(RECORDED) == {'/diagnostics'}
    assert len(checked) >= 8


@pytest.mark.skipif(shutil.which('node') is None, reason='Node.js is not installed (it runs the layout\'s script)')
def test_the_beam_shape_script_draws_the_modal_sum_of_the_model(cfg, tmp_path):
    q = [1.2e-4, -3.0e-5, 7.0e-6]
    script = tmp_path / 'shape.mjs'
    calls = [f'console.log(JSON.stringify(script({{message: {{valid: {v}, q: {q}}}}}) ?? null));'
             for v in ('true', 'false')]
    script.write_text(shape_script(cfg) + '\n'.join(calls) + '\n')
    run = subprocess.run(['node', str(script)], capture_output=True, text=True, timeout=60, check=True)
    out = run.stdout.split('\n')
    shape, invalid = json.loads(out[0]), json.loads(out[1])
    x = np.linspace(0.0, cfg.beam.length_m, SHAPE_POINTS)
    expected = BeamModel.controller_model(cfg).psi(x)[:, :len(q)] @ np.array(q)
    error = np.max(np.abs(np.array(shape['w_m']) - expected))
    print(f'w(x) at {len(x)} points: max |script - model| = {error:.2e} m (peak {np.max(np.abs(expected)):.2e} m); '
          f'an invalid state draws nothing')
    assert np.allclose(shape['x_m'], x, rtol=0, atol=1e-15)
    assert error <= 1e-15
    assert invalid is None
    assert ModalState.get_fields_and_field_types()['q'] == 'sequence<double>'
