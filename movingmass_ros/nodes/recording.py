"""What the recorder writes besides the messages: the topics it records and how, the bags' names, and the
run's metadata (a bag's MCAP metadata record and the latched /run_info).

A bag is named ``<UTC time>_<mass>kg_<speed>mps_<mode>`` (a passage, or a session of one load),
``<UTC time>_session_<mode>`` or ``<UTC time>_excitation``; a name taken already gets ``_2``, ``_3``, ...
"""

from __future__ import annotations

import math
import subprocess
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import yaml
from movingmass_interfaces.msg import (
    BeamDeflection,
    BeamDeflectionRaw,
    ControllerDiagnostics,
    GatePulse,
    LoadMass,
    LoadPassage,
    ModalState,
    RunInfo,
    SeriesPlan,
    ShakerCommand,
    ShakerStatus,
)
from rosgraph_msgs.msg import Clock as ClockMsg

from movingmass_ros import __version__, params
from movingmass_ros.nodes.common import (
    COMMAND,
    DEFLECTION,
    DIAGNOSTICS,
    EVENT_QOS,
    GATE_PULSE,
    MASS,
    MODAL_STATE,
    PASSAGE,
    RAW,
    RECORDER_STATUS,
    RUN_INFO,
    SERIES,
    STATUS,
    STREAM_QOS,
    TRUTH,
)
from movingmass_ros.params import RigConfig

# What is recorded: topic -> (message class, type name, QoS the publishers offer).
RECORDED: dict[str, tuple[type, str, Any]] = {
    DEFLECTION: (BeamDeflection, 'movingmass_interfaces/msg/BeamDeflection', STREAM_QOS),
    TRUTH: (BeamDeflection, 'movingmass_interfaces/msg/BeamDeflection', STREAM_QOS),
    RAW: (BeamDeflectionRaw, 'movingmass_interfaces/msg/BeamDeflectionRaw', STREAM_QOS),
    MODAL_STATE: (ModalState, 'movingmass_interfaces/msg/ModalState', STREAM_QOS),
    COMMAND: (ShakerCommand, 'movingmass_interfaces/msg/ShakerCommand', STREAM_QOS),
    STATUS: (ShakerStatus, 'movingmass_interfaces/msg/ShakerStatus', STREAM_QOS),
    DIAGNOSTICS: (ControllerDiagnostics, 'movingmass_interfaces/msg/ControllerDiagnostics', STREAM_QOS),
    GATE_PULSE: (GatePulse, 'movingmass_interfaces/msg/GatePulse', STREAM_QOS),
    PASSAGE: (LoadPassage, 'movingmass_interfaces/msg/LoadPassage', EVENT_QOS),
    MASS: (LoadMass, 'movingmass_interfaces/msg/LoadMass', EVENT_QOS),
    SERIES: (SeriesPlan, 'movingmass_interfaces/msg/SeriesPlan', EVENT_QOS),
    '/clock': (ClockMsg, 'rosgraph_msgs/msg/Clock', 10),
}
# The recorder's own topics, written into its bags too.
OWN: dict[str, tuple[str, Any]] = {
    RECORDER_STATUS: ('movingmass_interfaces/msg/RecorderStatus', STREAM_QOS),
    RUN_INFO: ('movingmass_interfaces/msg/RunInfo', EVENT_QOS),
}
TICKED = (DEFLECTION, TRUTH, MODAL_STATE, COMMAND, STATUS)
# The inputs the recorder reports ready on: what every graph has, simulated or not (the others are
# recorded when present).
NEEDED = (DEFLECTION, MODAL_STATE, COMMAND, STATUS, DIAGNOSTICS, PASSAGE)
STATUS_PERIOD_S = 0.25
EXCITE_CODE = params.MODES.index('excite')


def _qos_dict(qos: Any) -> dict[str, Any]:
    """The keys of a QoS profile (or history depth) that differ from rosbag2's defaults."""
    if isinstance(qos, int):
        return {'depth': qos}
    return {'history': qos.history.name.lower(), 'depth': qos.depth, 'reliability': qos.reliability.name.lower(),
            'durability': qos.durability.name.lower()}


def bag_topics() -> list[tuple[str, str, list[dict[str, Any]]]]:
    """(topic, type name, offered QoS) of every topic a bag holds."""
    topics = [(topic, msgtype, [_qos_dict(qos)]) for topic, (_cls, msgtype, qos) in RECORDED.items()]
    return topics + [(topic, msgtype, [_qos_dict(qos)]) for topic, (msgtype, qos) in OWN.items()]


def git_revision() -> str:
    """The source tree's git commit, 'unknown' outside a git checkout."""
    try:
        res = subprocess.run(['git', 'rev-parse', 'HEAD'], cwd=Path(__file__).resolve().parent, capture_output=True,
                             text=True, timeout=5, check=False)
        return res.stdout.strip() if res.returncode == 0 else 'unknown'
    except OSError:
        return 'unknown'


def utc_stamp() -> str:
    """Now, UTC, as the bags' names and metadata write it."""
    return datetime.now(timezone.utc).strftime('%Y%m%dT%H%M%SZ')


def passage_name(mass_kg: float, speed_m_s: float, mode: str) -> str:
    """The name of a bag of one load (NaN mass: unknown; NaN speed: the gates rejected it) run in ``mode``."""
    m = f'{mass_kg:.3f}kg' if math.isfinite(mass_kg) else 'unknown-kg'
    v = f'{speed_m_s:.3f}mps' if math.isfinite(speed_m_s) else 'rejected'
    return f'{utc_stamp()}_{m}_{v}_{mode}'


def session_name(scenario_yaml: str, mode: str) -> str:
    """The name of a session's bag: its load's, if the scenario has one load."""
    loads = (yaml.safe_load(scenario_yaml) or {}).get('loads', []) if scenario_yaml else []
    if len(loads) == 1:
        return passage_name(loads[0]['mass_kg'], loads[0]['speed_m_s'], mode)
    return f'{utc_stamp()}_session_{mode}'


def excitation_name() -> str:
    """The name of an excitation's bag."""
    return f'{utc_stamp()}_excitation'


def unique_dir(root: Path, name: str) -> Path:
    """``root / name``, or with ``_2``, ``_3``, ... if that exists."""
    path, n = root / name, 2
    while path.exists():
        path, n = root / f'{name}_{n}', n + 1
    return path


def run_info(run_id: str, cfg: RigConfig, revision: str, scenario_yaml: str) -> RunInfo:
    """The run's /run_info: its parameters (``cfg``), their schedule's digest and schema version, the package's
    version and git revision, the scenario (stamp left to the caller)."""
    return RunInfo(run_id=run_id, package_version=__version__, git_revision=revision,
                   schedule_hash=cfg.schedule_digest(), schema_version=params.SCHEMA_VERSION,
                   parameters_yaml=yaml.safe_dump(params.parameter_file(cfg), sort_keys=False),
                   scenario_yaml=scenario_yaml)


def bag_metadata_of(info: RunInfo, truth_yaml: str, series: dict[str, str] | None) -> dict[str, str]:
    """A bag's metadata record: the run info's fields, the simulated rig's truth, the start (UTC) and the
    series step it records (if any)."""
    return {'run_id': info.run_id, 'package_version': info.package_version, 'git_revision': info.git_revision,
            'schedule_hash': info.schedule_hash, 'schema_version': str(info.schema_version),
            'parameters_yaml': info.parameters_yaml, 'scenario_yaml': info.scenario_yaml, 'truth_yaml': truth_yaml,
            'started_utc': utc_stamp(), **(series or {})}
