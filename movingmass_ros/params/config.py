"""The typed configuration: one frozen dataclass per group of parameters, and :class:`RigConfig`."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from typing import Any


@dataclass(frozen=True)
class BeamParams:
    """The ``beam.*`` parameters, typed (units in the names; docs/parameters.md)."""

    length_m: float
    mass_per_length_kg_m: float
    flexural_rigidity_n_m2: float
    damping_ratio: float
    gravity_m_s2: float


@dataclass(frozen=True)
class SensorParams:
    """The ``sensors.*`` parameters, typed (units in the names; docs/parameters.md)."""

    positions_m: tuple[float, ...]
    evaluation_position_m: float


@dataclass(frozen=True)
class ShakerParams:
    """The ``shaker.*`` parameters, typed (units in the names; docs/parameters.md)."""

    position_m: float
    stiffness_n_m: float
    damping_n_s_m: float
    passive_stiffness_n_m: float
    force_constant: float
    pole_rad_s: float
    input_gain: float
    voltage_limit_v: float
    powered: bool


@dataclass(frozen=True)
class ControllerParams:
    """The ``controller.*`` parameters, typed (units in the names; docs/parameters.md)."""

    period_s: float
    n_modes: int
    q_weights: tuple[float, ...]
    qdot_weights: tuple[float, ...]
    z_weight: float
    r_weight: float
    terminal_weight: str
    states: tuple[str, ...]
    design: str
    mode: str
    post_passage: str
    schedule_masses_kg: tuple[float, ...]
    schedule_mass_tolerance: float
    schedule_speeds_m_s: tuple[float, ...]
    schedule_points: int
    final_tick: str
    delay_s: float
    preview_sensor_weights: tuple[float, ...]
    preview_beam_weight: float
    preview_qdot_weight: float
    preview_r_weight: float
    preview_rate_weight: float
    preview_weights_gain_n_per_v: float
    gain_mass_kg: float
    mass_id_prior_kg: float
    mass_id_fraction: float
    mass_source: str
    mass_id_disagreement: float
    preview_guard_nyquist_v: float
    preview_guard_nyquist_s: float
    preview_guard_saturated_s: float
    preview_guard_deflection: float
    preview_guard_release_s: float
    preview_settle_s: float
    excitation_signal: str
    excitation_band_hz: tuple[float, ...]
    excitation_amplitude_v: float
    excitation_duration_s: float
    excitation_period_s: float
    excitation_ramp_s: float
    excitation_seed: int
    preview_coast_s: float
    preview_release_s: float
    preview_model_nrmse: float
    preview_voltage_fraction: float


@dataclass(frozen=True)
class EstimatorParams:
    """The ``estimator.*`` parameters, typed (units in the names; docs/parameters.md)."""

    lowpass_order: int
    lowpass_cutoff_hz: float
    max_condition_number: float
    max_deflection_m: float
    max_bridged_ticks: int
    kalman_sensor_noise_m: float
    kalman_velocity_noise_m_s: float
    kalman_force_noise_n: float


@dataclass(frozen=True)
class LoadParams:
    """The ``loads.*`` parameters, typed (units in the names; docs/parameters.md)."""

    masses_kg: tuple[float, ...]
    speeds_m_s: tuple[float, ...]


@dataclass(frozen=True)
class LightGateParams:
    """The ``light_gates.*`` parameters, typed (units in the names; docs/parameters.md)."""

    spacing_m: float
    distance_to_beam_m: float
    min_speed_m_s: float
    max_speed_m_s: float
    dead_time_s: float


@dataclass(frozen=True)
class SimulationParams:
    """The ``simulation.*`` parameters, typed (units in the names; docs/parameters.md)."""

    n_modes: int
    max_step_s: float
    t_after_s: float
    t_before_s: float
    truth_file: str
    sensor_noise_m: float
    sensor_offset_m: tuple[float, ...]
    sensor_quantum_m: float
    seed: int
    raw_rate_hz: float


@dataclass(frozen=True)
class SecurityParams:
    """The ``security.*`` parameters, typed (units in the names; docs/parameters.md)."""

    key_file: str


@dataclass(frozen=True)
class SchedulingParams:
    """The ``scheduling.*`` parameters, typed (units in the names; docs/parameters.md)."""

    fifo_priority: int


@dataclass(frozen=True)
class RigConfig:
    """Every parameter of the rig, validated. Build it with :func:`validate` or :func:`load`."""

    beam: BeamParams
    sensors: SensorParams
    shaker: ShakerParams
    controller: ControllerParams
    estimator: EstimatorParams
    loads: LoadParams
    light_gates: LightGateParams
    simulation: SimulationParams
    security: SecurityParams
    scheduling: SchedulingParams
    source: str = field(default='', compare=False)

    def flat(self) -> dict[str, Any]:
        """The ``{dotted name: value}`` form (lists for arrays), as in the parameter file."""
        out: dict[str, Any] = {}
        for group in fields(self):
            if group.name == 'source':
                continue
            for key, value in asdict(getattr(self, group.name)).items():
                out[f'{group.name}.{key}'] = list(value) if isinstance(value, tuple) else value
        return out

    def digest(self) -> str:
        """A short hash of every value: keys caches and names the config in bags."""
        return short_hash(dict(sorted(self.flat().items())))

    def schedule_digest(self) -> str:
        """A short hash of the values the gain schedule depends on (model, weights, grid, design).

        Unlike :meth:`digest` it ignores what the controller may change at run time
        (``controller.mode``, ``controller.post_passage``) and what only the simulator or the
        estimator reads, so every run with the same gains carries the same hash.
        """
        flat = self.flat()
        keys = sorted(k for k in flat if k.split('.')[0] in _SCHEDULE_GROUPS and k not in _RUNTIME_KEYS)
        return short_hash({k: flat[k] for k in keys})

    def updated(self, overrides: Mapping[str, Any]) -> RigConfig:
        """A copy with some values replaced (``{'controller.design': 'continuous'}``), re-validated.

        Raises:
            ConfigError: as :func:`validate`.
        """
        from movingmass_ros.params.checks import validate  # (which builds this type)

        return validate({**self.flat(), **overrides}, source=self.source)


def short_hash(value: Any) -> str:
    """16 hex digits of the SHA-256 of ``value`` as JSON (in its own key order; what JSON cannot hold, by repr):
    the digests that key the caches and name a configuration."""
    return hashlib.sha256(json.dumps(value, default=repr).encode()).hexdigest()[:16]


_SCHEDULE_GROUPS = ('beam', 'shaker', 'controller')
_RUNTIME_KEYS = ('controller.mode', 'controller.post_passage')

GROUPS: dict[str, type] = {
    'beam': BeamParams, 'sensors': SensorParams, 'shaker': ShakerParams, 'controller': ControllerParams,
    'estimator': EstimatorParams, 'loads': LoadParams, 'light_gates': LightGateParams,
    'simulation': SimulationParams, 'security': SecurityParams, 'scheduling': SchedulingParams,
}
