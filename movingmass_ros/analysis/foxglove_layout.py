"""The Foxglove layout of the rig (config/movingmass.layout.json, `movingmass layout`): one layout for a live
run (the live view) and for a bag, since both carry the same topics with the same message definitions.

Panels: the deflection at each sensor; the beam's shape along its length, drawn from the modal state
w(x) = sum_i q_i sin(i pi x / L) by a user script of the layout (it runs in Foxglove, on a live run and on
a bag alike); the shaker voltage (commanded, and the law's before saturation) and the law applied against
the one requested; the passages the light gates announced; every node's /diagnostics. The beam's length,
the sensor positions and the voltage limit are the configuration's (a rig with other values makes its own:
`movingmass layout --params FILE`).
"""

from __future__ import annotations

import json
from collections.abc import Iterator

import foxglove.layouts as fl

from movingmass_ros.nodes.base import DIAGNOSTICS as ROS_DIAGNOSTICS
from movingmass_ros.nodes.common import COMMAND, DEFLECTION, MODAL_STATE, PASSAGE
from movingmass_ros.params import RigConfig

SHAPE_TOPIC = '/movingmass/beam_shape'
"""The user script's output (in Foxglove only, never on the ROS graph)."""
SHAPE_POINTS = 61
"""Points along the beam the shape is drawn at (1 cm apart on the 0.6 m beam)."""

_SHAPE_SCRIPT = """// The beam's deflection w(x) = sum_i q_i sin(i pi x / L) from the modal state (ModalState.msg).
export const inputs = ["{modal_state}"];
export const output = "{shape_topic}";

const LENGTH_M = {length_m!r};
const POINTS = {points};

export default function script(event) {{
  const state = event.message;
  if (!state.valid) {{
    return undefined;
  }}
  const x_m = [];
  const w_m = [];
  for (let j = 0; j < POINTS; j++) {{
    const x = (LENGTH_M * j) / (POINTS - 1);
    let w = 0;
    for (let i = 0; i < state.q.length; i++) {{
      w += state.q[i] * Math.sin(((i + 1) * Math.PI * x) / LENGTH_M);
    }}
    x_m.push(x);
    w_m.push(w);
  }}
  return {{ x_m, w_m }};
}}
"""


def shape_script(cfg: RigConfig) -> str:
    """The user script that draws the beam's shape (JavaScript, which Foxglove's TypeScript compiler takes)."""
    return _SHAPE_SCRIPT.format(modal_state=MODAL_STATE, shape_topic=SHAPE_TOPIC, length_m=cfg.beam.length_m,
                                points=SHAPE_POINTS)


def layout(cfg: RigConfig) -> fl.Layout:
    """The rig's layout for ``cfg`` (beam length, sensor positions, voltage limit)."""
    u_max = cfg.shaker.voltage_limit_v
    deflection = fl.PlotPanel(title='Deflection at the sensors (m, positive up)', config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=f'{DEFLECTION}.deflection[{i}]', label=f'w({x:g} m)',
                             timestamp_method='headerStamp')
               for i, x in enumerate(cfg.sensors.positions_m)],
        y_axis_label='m', show_legend=True))
    shape = fl.PlotPanel(title='Beam shape from the modal state (m)', config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=f'{SHAPE_TOPIC}.w_m[:]', x_value_path=f'{SHAPE_TOPIC}.x_m[:]', label='w(x)')],
        x_axis_val='currentCustom', min_x_value=0.0, max_x_value=cfg.beam.length_m,
        x_axis_label='x along the beam (m)', y_axis_label='m'))
    voltage = fl.PlotPanel(title=f'Shaker voltage (V, limit +-{u_max:g} V)', config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=f'{COMMAND}.voltage', label='commanded', timestamp_method='headerStamp'),
               fl.PlotSeries(value=f'{COMMAND}.voltage_unsaturated', label='law before saturation',
                             timestamp_method='headerStamp')],
        min_y_value=-u_max, max_y_value=u_max, y_axis_label='V', show_legend=True))
    mode = fl.StateTransitionsPanel(title='Control law: applied and requested (0 none, 1 ti, 2 tv, 3 preview, '
                                          '4 excite)', config=fl.StateTransitionsConfig(
        paths=[fl.StateTransitionsSeries(value=f'{COMMAND}.mode', label='applied'),
               fl.StateTransitionsSeries(value=f'{COMMAND}.requested_mode', label='requested')]))
    passages = fl.RawMessagesPanel(title='Passages (light gates)', config=fl.RawMessagesConfig(topic_path=PASSAGE))
    health = fl.DiagnosticsSummaryPanel(title='Nodes (/diagnostics)', config=fl.DiagnosticsSummaryConfig(
        topic_to_render=ROS_DIAGNOSTICS, sort_by_level=True))
    return fl.Layout(
        content=fl.SplitContainer(direction='column', items=[
            fl.SplitItem(proportion=2, content=fl.SplitContainer(direction='row', items=[
                fl.SplitItem(content=deflection), fl.SplitItem(content=shape)])),
            fl.SplitItem(proportion=1.5, content=fl.SplitContainer(direction='row', items=[
                fl.SplitItem(content=voltage), fl.SplitItem(content=mode)])),
            fl.SplitItem(proportion=1.5, content=fl.SplitContainer(direction='row', items=[
                fl.SplitItem(content=passages), fl.SplitItem(content=health)])),
        ]),
        user_scripts={'beam_shape': fl.UserScript(name='Beam shape', source_code=shape_script(cfg))})


def layout_json(cfg: RigConfig) -> str:
    """The layout as the file Foxglove imports ("Import from file"), indented for a reader of the diff."""
    return json.dumps(json.loads(layout(cfg).to_json()), indent=2) + '\n'


def message_paths(document: dict) -> Iterator[str]:
    """Every message path a layout document's panels read ('/topic.field[...]...', or a bare topic)."""
    def walk(node: object, key: str = '') -> Iterator[str]:
        if isinstance(node, dict):
            for k, v in node.items():
                yield from walk(v, k)
        elif isinstance(node, list):
            for v in node:
                yield from walk(v, key)
        elif isinstance(node, str) and key in ('value', 'xValuePath', 'topicPath', 'topicToRender'):
            yield node
    yield from walk(document.get('content', {}))
