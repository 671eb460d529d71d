"""Starting the simulated graph here, where ros2 launch is not available: a process per node, or
all nodes in this process on one executor.

Every run gets its own DDS domain (unless one is given) and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST:
no DDS traffic leaves loopback. The run directory holds the effective parameter file, the scenario
and one log per node; the run's key is in memory only (RunKey).
"""

from __future__ import annotations

import os
import secrets
import signal
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from movingmass_ros import params
from movingmass_ros.auth import KEY_BYTES
from movingmass_ros.core.plant import Scenario
from movingmass_ros.dds import use_profile
from movingmass_ros.errors import MovingMassError
from movingmass_ros.graph import GraphNode
from movingmass_ros.params import RigConfig
from movingmass_ros.runtime.node_server import ForkedNode, NodeServer
from movingmass_ros.runtime.prctl import PDEATHSIG, prctl
from movingmass_ros.scenario import scenario_to_dict


class RunError(MovingMassError, RuntimeError):
    """The graph could not be started or a node died."""


def ros_environment(domain_id: int) -> dict[str, str]:
    """The environment of the run's processes: loopback discovery, the run's own domain."""
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['PYTHONUNBUFFERED'] = '1'
    use_profile(env)
    # The matrices are small: BLAS threads only cost time here, and OpenBLAS's idle threads spin,
    # so five node processes on two cores would starve each other.
    env['OPENBLAS_NUM_THREADS'] = env['OMP_NUM_THREADS'] = '1'
    return env


@dataclass
class RunFiles:
    """The files of a run in ``directory``: parameters, scenario, the truth overlay, logs (the key is not among
    them: RunKey)."""

    directory: Path
    params_file: Path = field(init=False)
    scenario_file: Path = field(init=False)
    truth_file: Path = field(init=False)

    def __post_init__(self) -> None:
        self.directory.mkdir(parents=True, exist_ok=True)
        self.params_file = self.directory / 'params.yaml'
        self.scenario_file = self.directory / 'scenario.yaml'
        self.truth_file = self.directory / 'truth.yaml'

    def log(self, node: str) -> Path:
        return self.directory / f'{node}.log'


def write_run_files(files: RunFiles, cfg: RigConfig, scenario: Scenario, graph: Sequence[GraphNode],
                    lockstep: bool, node_settings: Mapping[str, Mapping[str, Any]]) -> None:
    """The run's parameter file (the effective configuration and each node's settings) and scenario."""
    files.scenario_file.write_text(yaml.safe_dump(scenario_to_dict(scenario, cfg), sort_keys=False))
    sections: dict[str, dict[str, Any]] = {}
    for node in graph:
        section = dict(node_settings.get(node.name, {}))
        section['use_sim_time'] = bool(lockstep and node.sim_time)
        sections[node.name] = section
    sections.setdefault('sim_plant', {})['scenario_file'] = str(files.scenario_file)
    files.params_file.write_text(yaml.safe_dump(params.parameter_file(cfg, sections), sort_keys=False))


class RunKey:
    """A run's own control-path key, held in memory only: an anonymous file (memfd) that this process and
    the node processes it starts (which inherit its descriptor) read as ``security.key_file`` =
    ``/proc/self/fd/N``. It never reaches a disk, and it is gone once the last process holding it ends,
    however the run ends (a crash or SIGKILL included)."""

    def __init__(self) -> None:
        self.fd = os.memfd_create('movingmass-control-key')
        os.write(self.fd, secrets.token_bytes(KEY_BYTES))
        self.path = f'/proc/self/fd/{self.fd}'

    def close(self) -> None:
        """Close this process's descriptor (the key ends with the last child that holds it)."""
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1


def _die_with_parent() -> None:
    """In the child, before exec: SIGTERM when the launching process dies (killed sim-run: no orphans)."""
    prctl(PDEATHSIG, signal.SIGTERM)


CONTAINER = 'container'
"""The name of the process that runs the composed nodes (its log is container.log)."""


class Processes:
    """The graph as child processes: started, watched, stopped (SIGINT, then SIGTERM, then SIGKILL).

    A process per node, except the nodes named in ``compose``: one process (movingmass_ros.nodes.container)
    runs them all, and is named ``CONTAINER`` here (kill, restart, logs)."""

    def __init__(self, graph: Sequence[GraphNode], files: RunFiles, env: Mapping[str, str],
                 compose: Sequence[str] = (), pass_fds: Sequence[int] = (), server: NodeServer | None = None) -> None:
        self.children: dict[str, subprocess.Popen[bytes] | ForkedNode] = {}
        self.server = server                # forks the processes (runtime.node_server); None: spawned
        self.groups = {node.name: [node.module] for node in graph if node.name not in compose}
        composed = [node.name for node in graph if node.name in compose]
        if composed:
            self.groups[CONTAINER] = ['movingmass_ros.nodes.container', *composed]
        self.files = files
        self.env = dict(env)
        self.killed: set[str] = set()       # stopped on purpose (a fault injected): not an error
        self.pass_fds = tuple(pass_fds)     # inherited by every child (the run's key)
        for name in self.groups:
            self._spawn(name, 'wb')

    def _spawn(self, name: str, mode: str) -> None:
        module, *args = self.groups[name]
        ros_args = ['--ros-args', '--params-file', str(self.files.params_file)]
        with self.files.log(name).open(mode) as log:
            if self.server is not None:
                self.children[name] = self.server.start(module, [module, *args, *ros_args], self.env, log.fileno(),
                                                        self.pass_fds, name)
            else:
                self.children[name] = subprocess.Popen([sys.executable, '-m', module, *args, *ros_args], env=self.env,
                                                       stdout=log, stderr=subprocess.STDOUT,
                                                       preexec_fn=_die_with_parent, pass_fds=self.pass_fds)

    def pid(self, name: str) -> int:
        return self.children[name].pid

    def kill(self, name: str, sig: int = signal.SIGKILL) -> None:
        """Stop one node on purpose (``check`` does not count it as a failure)."""
        self.killed.add(name)
        self.children[name].send_signal(sig)
        self.children[name].wait(timeout=10)

    def restart(self, name: str) -> None:
        """Start a killed node again (its log is continued)."""
        self.killed.discard(name)
        self._spawn(name, 'ab')

    def check(self, optional: Sequence[str] = ()) -> list[str]:
        """The ``optional`` nodes that exited (the loop runs on without them).

        Raises:
            RunError: another node exited (named, with the last line of its log).
        """
        gone = []
        for name, proc in self.children.items():
            if proc.poll() is not None:
                if name in optional:
                    gone.append(name)
                    continue
                if name in self.killed:
                    continue
                lines = self.files.log(name).read_text(errors='replace').strip().splitlines()
                last = lines[-1] if lines else '(no output)'
                raise RunError(f'node {name} exited with code {proc.returncode}: {last}')
        return gone

    def stop(self, timeout_s: float = 10.0) -> dict[str, int]:
        """Stop every child; their exit codes."""
        for proc in self.children.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        deadline = time.monotonic() + timeout_s
        for sig in (signal.SIGTERM, signal.SIGKILL):
            for proc in self.children.values():
                try:
                    proc.wait(timeout=max(0.1, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    proc.send_signal(sig)
            deadline = time.monotonic() + 3.0
        return {name: proc.wait() for name, proc in self.children.items()}
