"""The node graph, described once: `movingmass sim-run` starts it here, launch/ starts it on a rig.

Each node's name is also its module (movingmass_ros.nodes.<name>) and its console script
(`ros2 run movingmass_ros <name>`).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rclpy.node import Node


@dataclass(frozen=True)
class GraphNode:
    """A node of the graph; ``sim_time``: it follows /clock when the plant runs in lockstep (the nodes
    that read their clock: timers, watchdogs, log times; the estimator reads none, its states carry
    their samples' stamps, so it does not take the /clock message every tick)."""

    name: str
    sim_time: bool

    @property
    def module(self) -> str:
        return f'movingmass_ros.nodes.{self.name}'

    def node_class(self) -> Callable[..., Node]:
        return node_class(self.name)


def node_class(name: str) -> Callable[..., Node]:
    """The Node subclass of movingmass_ros.nodes.<name> (its NODE_NAME is ``name``)."""
    module = importlib.import_module(f'movingmass_ros.nodes.{name}')
    return next(v for v in vars(module).values()
                if isinstance(v, type) and issubclass(v, Node) and getattr(v, 'NODE_NAME', None) == name)


SIM = (GraphNode('sim_plant', False), GraphNode('estimator', False), GraphNode('light_gate', True),
       GraphNode('controller', True), GraphNode('shaker_driver', True), GraphNode('recorder', True))
"""The simulated rig: sim_plant stands in for the lasers, the light gates and the shaker."""

RIG = (GraphNode('sensor_driver', False), GraphNode('estimator', False), GraphNode('light_gate', False),
       GraphNode('controller', False), GraphNode('shaker_driver', False), GraphNode('recorder', False))
"""The rig: lasers on RS422, gates and amplifier on NI-DAQmx (set the nidaqmx backends in the params)."""

LIVE_VIEW = GraphNode('live_view', False)
"""The live view (optional, in simulation and on the rig): the rig's topics to Foxglove. It takes the wall
clock in lockstep too: a viewer shows the run as it arrives."""


def rig_settings(laser_ports: list[str], gate_counter: str, gate_terminals: list[str], shaker_channel: str,
                 runs_root: str, autostart: bool = True) -> dict[str, dict[str, Any]]:
    """What launch/rig.launch.py sets on top of the parameter file, node by node: the devices (laser ports, the
    DAQ's counter, terminals and analog output, the drivers' nidaqmx backends), where the bags go, autostart.
    Every other setting the rig needs (the recorder's split per passage and pre-trigger) is the file's."""
    return {
        'sensor_driver': {'ports': list(laser_ports), 'autostart': autostart},
        'light_gate': {'backend': 'nidaqmx', 'nidaqmx_counter': gate_counter,
                       'nidaqmx_terminals': list(gate_terminals), 'autostart': autostart},
        'shaker_driver': {'backend': 'nidaqmx', 'nidaqmx_channel': shaker_channel, 'autostart': autostart},
        'recorder': {'root': runs_root},
    }


NODES = sorted({n.name for n in SIM + RIG + (LIVE_VIEW,)})

CONTROL_PATH = ('estimator', 'controller', 'shaker_driver')
"""The nodes between a sample and the shaker voltage: what a container runs by default (in
simulation and the benchmarks; movingmass_ros.nodes.container says why not on the rig)."""
