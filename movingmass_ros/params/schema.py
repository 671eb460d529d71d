"""The parameter table: every parameter once (name, type, unit, bounds, default, description), the
nodes' own settings, and the controller modes."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

REQUIRED = object()
"""Default of a parameter that the parameter file must set."""

STATE_NAMES_HELP = 'q<i>, q<i>dot (i = 1..n_modes), z, or "all"'


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: its name, type, unit, limits and meaning.

    ``type`` is one of float, int, bool, str, 'float[]', 'str[]'. ``bounds`` are inclusive unless
    ``open_lower`` is set (lower bound excluded, e.g. a length that must be > 0).
    """

    name: str
    type: Any
    unit: str
    description: str
    default: Any = REQUIRED
    bounds: tuple[float | None, float | None] | None = None
    open_lower: bool = False
    choices: tuple[str, ...] | None = None
    length: int | None = None
    read_only: bool = True
    allow_nan: bool = False

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    def limits_text(self) -> str:
        """The bounds and choices in words, e.g. '> 0, <= 1' or 'one of lockstep, realtime'."""
        parts = []
        if self.bounds is not None:
            lo, hi = self.bounds
            if lo is not None:
                parts.append(f'{">" if self.open_lower else ">="} {lo:g}')
            if hi is not None:
                parts.append(f'<= {hi:g}')
        if self.choices:
            parts.append('one of ' + ', '.join(self.choices))
        return ', '.join(parts)


def _f(name: str, unit: str, description: str, lo: float | None = None, hi: float | None = None, *,
       open_lower: bool = False, **kw: Any) -> ParamSpec:
    return ParamSpec(name, float, unit, description, bounds=(lo, hi), open_lower=open_lower, **kw)


def _pos(name: str, unit: str, description: str, hi: float | None = None, **kw: Any) -> ParamSpec:
    return _f(name, unit, description, 0.0, hi, open_lower=True, **kw)


CONTROLS = ('none', 'ti', 'tv', 'preview')
"""The controller modes, one vocabulary everywhere (parameter, CLI, launch, bags, tables); none of
them is a YAML 1.1 boolean as off/on/yes/no are (ROS 2 reads parameters as YAML 1.1)."""
MODES = (*CONTROLS, 'excite')
"""The controller's modes: the controls of a passage, and ``excite`` (a test signal on the empty beam,
``core.excitation``), which no passage is run with."""
EXCITATION_SIGNALS = ('multisine', 'chirp', 'prbs', 'steps')
MODE_OF_CODE = dict(enumerate(MODES))
"""ShakerCommand's mode codes (MODE_NONE = 0 ... MODE_PREVIEW = 3, msg/ShakerCommand.msg) -> mode names."""

SPECS: tuple[ParamSpec, ...] = (
    # beam (paper 5.1)
    _pos('beam.length_m', 'm', 'span L of the simply supported beam'),
    _pos('beam.mass_per_length_kg_m', 'kg/m', 'mass per unit length rho*A'),
    _pos('beam.flexural_rigidity_n_m2', 'N m^2', 'flexural rigidity EI'),
    _f('beam.damping_ratio', '1', 'modal damping ratio zeta of every mode', 0.0, 1.0),
    _pos('beam.gravity_m_s2', 'm/s^2', 'gravitational acceleration g'),
    # sensors
    ParamSpec('sensors.positions_m', 'float[]', 'm', 'laser sensor positions x_s along the beam'),
    _pos('sensors.evaluation_position_m', 'm', 'sensor position where peak deflection is evaluated'),
    # shaker
    _pos('shaker.position_m', 'm', 'actuator position x_a'),
    _f('shaker.stiffness_n_m', 'N/m', 'stiffness k_a of the powered shaker', 0.0),
    _f('shaker.damping_n_s_m', 'N s/m', 'damping c_a of the shaker', 0.0),
    _f('shaker.passive_stiffness_n_m', 'N/m', 'stiffness k_a of the unpowered shaker', 0.0),
    _pos('shaker.force_constant', 'N per unit z', 'gamma in f = gamma z'),
    _pos('shaker.pole_rad_s', '1/s', 'alpha in dz/dt = -alpha z + beta u'),
    _pos('shaker.input_gain', '1/s (z per V s)', 'beta in dz/dt = -alpha z + beta u'),
    _pos('shaker.voltage_limit_v', 'V', 'saturation u_0 of the amplifier input, |u| <= u_0'),
    ParamSpec('shaker.powered', bool, '', 'powered shaker (k_a = stiffness_n_m, force from u); false: passive '
              'spring-damper with passive_stiffness_n_m and no force'),
    # controller
    _pos('controller.period_s', 's', 'control and sampling period T'),
    ParamSpec('controller.n_modes', int, '', 'modes of the controller model (= modes estimated)', bounds=(1, 12)),
    ParamSpec('controller.q_weights', 'float[]', '1/m^2', 'LQR weights of q_1..q_n', bounds=(0.0, None)),
    ParamSpec('controller.qdot_weights', 'float[]', 's^2/m^2', 'LQR weights of qdot_1..qdot_n', bounds=(0.0, None)),
    _f('controller.z_weight', '1/z^2', 'LQR weight of the actuator state z', 0.0),
    _pos('controller.r_weight', '1/V^2', 'LQR input weight R'),
    ParamSpec('controller.terminal_weight', str, '', 'terminal weight F: Q (paper) or ARE (time-invariant '
              'Riccati solution)', choices=('Q', 'ARE')),
    ParamSpec('controller.states', 'str[]', '', f'fed-back states: {STATE_NAMES_HELP}'),
    ParamSpec('controller.design', str, '', 'discrete: exact ZOH model at the period; continuous: '
              'Riccati ODE, gains sampled', choices=('discrete', 'continuous')),
    ParamSpec('controller.mode', str, '', 'control mode: none, ti (time-invariant), tv (time-varying), preview '
              '(preview LQ of the announced load with a Kalman filter), excite (the test signal, empty beam)',
              choices=MODES, read_only=False),
    ParamSpec('controller.post_passage', str, '', 'law between passages and after t_f', choices=('ti', 'none'),
              read_only=False),
    _pos('controller.mass_id_prior_kg', 'kg', 'mass identification: the mass whose dynamics the regression uses, '
         'and the mass the controller assumes until it has identified one (mass source identified)'),
    _f('controller.mass_id_fraction', '', 'mass identification: share of the passage time after entry over which '
       'the mass is fitted', 0.0, 1.0, open_lower=True),
    _pos('controller.mass_id_disagreement', '', 'mass identification: an announced mass the identified one differs '
         'from by more than this fraction is reported'),
    ParamSpec('controller.mass_source', str, '', 'the mass the controller uses: announced (light gates, /load/mass) '
              'or identified (mass_id_prior_kg until the identifier has it)', default='announced',
              choices=('announced', 'identified'), read_only=False),
    _f('controller.gain_mass_kg', 'kg', 'time-varying law: the gain of this mass for every load instead of the '
       'one scheduled by its mass (NaN: scheduled; paper Figs 14-15)', 0.0, open_lower=True, default=float('nan'),
       allow_nan=True, read_only=False),
    ParamSpec('controller.schedule_masses_kg', 'float[]', 'kg', 'masses of the gain schedule k(m)',
              bounds=(0.0, None), open_lower=True),
    _f('controller.schedule_mass_tolerance', '', 'time-varying law: a mass beyond the schedule\'s lightest or '
       'heaviest by at most this fraction gets the gain of that edge (identification noise); further out: refused',
       0.0, 0.2),
    ParamSpec('controller.schedule_speeds_m_s', 'float[]', 'm/s', 'speeds of the gain schedule k(m, v)',
              bounds=(0.0, None), open_lower=True),
    ParamSpec('controller.schedule_points', int, '', 'samples of the normalised time grid per schedule entry',
              bounds=(11, 100001)),
    ParamSpec('controller.final_tick', str, '', 'continuous design only: the tick whose hold outlasts t_f '
              'applies the post-passage law (post_passage) or the sampled TV gain (sample)',
              default='post_passage', choices=('post_passage', 'sample')),
    _f('controller.delay_s', 's', 'time from a sample to its command reaching the shaker; the plant applies it, '
       'the preview design and the Kalman filter model it', 0.0),
    ParamSpec('controller.preview_sensor_weights', 'float[]', '1/m^2', 'preview LQ: weight of the deflection at '
              'each sensor', bounds=(0.0, None)),
    _f('controller.preview_beam_weight', '1/m^3', 'preview LQ: weight of int w^2 dx over the beam', 0.0),
    _f('controller.preview_qdot_weight', 's^2/m^2', 'preview LQ: weight of each modal velocity', 0.0),
    _pos('controller.preview_r_weight', '1/V^2', 'preview LQ: weight of the voltage'),
    _f('controller.preview_rate_weight', '1/V^2', 'preview LQ: weight of the voltage change from one tick to the next',
       0.0),
    _pos('controller.preview_weights_gain_n_per_v', 'N/V', 'preview LQ: the shaker static gain gamma beta / alpha the '
         'two voltage weights are given for (the design scales them by the square of the model\'s over it)'),
    _pos('controller.preview_guard_nyquist_v', 'V', 'preview divergence guard: Nyquist part of the voltage '
         '|u_k - 2u_(k-1) + u_(k-2)|/4 that trips it when held'),
    _pos('controller.preview_guard_nyquist_s', 's', 'preview divergence guard: how long the Nyquist part must stay '
         'above its limit'),
    _pos('controller.preview_guard_release_s', 's', 'preview divergence guard: the voltage goes to 0 V over this '
         'time once it trips'),
    _pos('controller.preview_guard_deflection', '', 'preview deflection guard: the loop opens when a sensor sees more '
         'than this fraction of the no-control peak the model predicts for the plan'),
    _f('controller.preview_guard_saturated_s', 's', 'preview divergence guard: how long the voltage may stay beyond '
       'shaker.voltage_limit_v; 0: off (a saturated push that still reduces the deflection is kept)', 0.0),
    _f('controller.preview_settle_s', 's', 'preview horizon after the last load has left', 0.0),
    ParamSpec('controller.excitation_signal', str, '', 'excite: the test signal', default='multisine',
              choices=EXCITATION_SIGNALS),
    ParamSpec('controller.excitation_band_hz', 'float[]', 'Hz', 'excite: [f_min, f_max] of the signal (f_max at most '
              'the ticks\' Nyquist frequency)', default=(2.0, 33.0), length=2, bounds=(0.0, None)),
    _pos('controller.excitation_amplitude_v', 'V', 'excite: the largest voltage of the signal', default=1.0),
    _pos('controller.excitation_duration_s', 's', 'excite: how long the signal plays', default=40.0),
    _pos('controller.excitation_period_s', 's', 'excite: the multisine\'s period (its lines 1 / period apart)',
         default=10.0),
    _f('controller.excitation_ramp_s', 's', 'excite: fade in and out (and the ramp to 0 V when refused)', 0.0,
       default=0.5),
    ParamSpec('controller.excitation_seed', int, '', 'excite: seed of the prbs start state and the steps\' levels',
              default=1, bounds=(0, 2**31 - 1)),
    _f('controller.preview_coast_s', 's', 'preview: while no sample comes, the last voltage is held this long (a '
       'stalled host), then ramped to 0 V over controller.preview_release_s', 0.0),
    _f('controller.preview_release_s', 's', 'preview: the ramp to 0 V after the coast while no sample comes (the '
       'sensors gone); 0: a step', 0.0),
    _pos('controller.preview_model_nrmse', '', 'model check: preview is refused while the model fits the last '
         'no-control passage worse than this NRMSE (worst sensor; replay --simulate reports the same figure)'),
    _pos('controller.preview_voltage_fraction', '', 'preview plan: its nominal voltage stays within this fraction '
         'of shaker.voltage_limit_v (a box-constrained QP when the LQ plan would go beyond), the rest is room for '
         'the feedback'),
    # estimator
    ParamSpec('estimator.lowpass_order', int, '', 'order of the Butterworth low-pass on dw/dt', bounds=(1, 20)),
    _pos('estimator.lowpass_cutoff_hz', 'Hz', 'cut-off f_3dB of the low-pass'),
    _f('estimator.max_condition_number', '1', 'largest accepted condition number of Psi', 1.0),
    _pos('estimator.max_deflection_m', 'm', 'a deflection beyond +- this is no measurement: that sensor is invalid'),
    ParamSpec('estimator.max_bridged_ticks', int, 'ticks', 'missing samples bridged by interpolation; a longer '
              'gap restarts the derivative filter', bounds=(0, 100)),
    _pos('estimator.kalman_sensor_noise_m', 'm', 'Kalman filter: std of a sample beyond the model (laser noise and '
         'the modes the model leaves out)'),
    _f('estimator.kalman_velocity_noise_m_s', 'm/s', 'Kalman filter: std per tick of the unmodelled change of '
       'each modal velocity', 0.0),
    _pos('estimator.kalman_force_noise_n', 'N', 'Kalman filter: std per tick of the random walk of each modal '
         'force beyond the believed load'),
    # loads of the paper's experiments
    ParamSpec('loads.masses_kg', 'float[]', 'kg', 'masses of the experiments', bounds=(0.0, None),
              open_lower=True),
    ParamSpec('loads.speeds_m_s', 'float[]', 'm/s', 'speeds of the experiments', bounds=(0.0, None),
              open_lower=True),
    # light gates
    _pos('light_gates.spacing_m', 'm', 'distance between the two light gates'),
    _f('light_gates.distance_to_beam_m', 'm', 'distance from the second gate to x = 0', 0.0),
    _pos('light_gates.min_speed_m_s', 'm/s', 'slowest accepted passage'),
    _pos('light_gates.max_speed_m_s', 'm/s', 'fastest accepted passage'),
    _f('light_gates.dead_time_s', 's', 'a second pulse of a gate within this time is rejected', 0.0),
    # simulation
    ParamSpec('simulation.n_modes', int, '', 'modes of the truth plant', bounds=(1, 40)),
    _pos('simulation.max_step_s', 's', 'longest sub-step of the plant integration'),
    _f('simulation.t_after_s', 's', 'simulated time after the last load leaves', 0.0),
    _f('simulation.t_before_s', 's', 'simulated time before the first light-gate pulse', 0.0),
    _f('simulation.sensor_noise_m', 'm', 'std of white sensor noise per sample', 0.0),
    ParamSpec('simulation.truth_file', str, '', 'YAML of beam.*, shaker.*, sensors.* values (and simulation.n_modes) '
              'the simulated plant uses instead of the model\'s: a rig whose truth differs from the model '
              '(movingmass_ros/truth.py); empty: the model', default=''),
    ParamSpec('simulation.sensor_offset_m', 'float[]', 'm', 'constant error of each simulated sensor (tare error)'),
    _f('simulation.sensor_quantum_m', 'm', 'resolution of the simulated sensors (0: ideal)', 0.0),
    ParamSpec('simulation.seed', int, '', 'seed of the noise generator', bounds=(0, 2**31 - 1)),
    _f('simulation.raw_rate_hz', 'Hz', 'sim_plant: the lasers\' samples between the ticks on /beam/deflection_raw at '
       'this rate (0: none; controller.period_s x rate must be whole)', 0.0, default=1000.0),
    # security (movingmass_ros/auth.py)
    ParamSpec('security.key_file', str, '', 'key of the control path: every sample, modal state, passage, gate '
              'pulse and shaker command is authenticated with it (created with mode 0600 if missing; empty: no '
              'authentication)', default=''),
    # scheduling (movingmass_ros/runtime/realtime.py)
    ParamSpec('scheduling.fifo_priority', int, '', 'SCHED_FIFO priority of the control-path processes (plant or '
              'lasers, estimator, controller, shaker driver), so other work on the machine cannot delay a tick; '
              '0: the normal scheduler', default=0, bounds=(0, 98)),
)

SPEC_BY_NAME: dict[str, ParamSpec] = {s.name: s for s in SPECS}

# Settings of one node each (a section named after the node in the parameter file). Operational
# choices, not physics: each has a default.
NODE_SPECS: dict[str, tuple[ParamSpec, ...]] = {
    'sim_plant': (
        ParamSpec('autostart', bool, '', 'configure and activate at start (a managed node, as the rig\'s drivers; '
                  'false: it waits for `ros2 lifecycle set /sim_plant configure`, then activate, before tick 0)',
                  default=True),
        ParamSpec('clock_mode', str, '', 'lockstep: publish /clock and advance one tick per shaker status (and '
                  'light-gate answer to a gate-2 pulse); realtime: a wall-clock timer at the control period',
                  default='lockstep',
                  choices=('lockstep', 'realtime')),
        ParamSpec('scenario_file', str, '', 'YAML scenario of loads (movingmass_ros/scenario.py); empty: one load of '
                  'loads.masses_kg[0] at loads.speeds_m_s[0]', default=''),
        _f('resend_s', 's', 'lockstep: republish the current tick after this wall time without an answer', 0.0,
           open_lower=True, default=0.2),
        _f('tick_timeout_s', 's', 'lockstep: advance without an answer after this wall time (a missed tick)', 0.0,
           open_lower=True, default=2.0),
        ParamSpec('expected_subscribers', 'str[]', '', 'topic=count pairs the plant waits for before tick 0',
                  default=('/beam/deflection=1', '/gate/pulse=1')),
        _f('start_timeout_s', 's', 'report what the start still waits for after this wall time', 0.0,
           open_lower=True, default=10.0),
        ParamSpec('wait_for_start', bool, '', 'also wait for a message on /sim/start (sim-run sends it once its '
                  'observer and recorder are matched)', default=False),
        ParamSpec('wait_for_nodes', str, '', 'comma-separated nodes whose /graph/ready must say ready before tick 0 '
                  '(the launch files name every node of the graph; empty: none)', default=''),
        _pos('mass_kg', 'kg', 'mass of the one load when scenario_file is empty (NaN: loads.masses_kg[0])',
             default=float('nan'), allow_nan=True),
        _pos('speed_m_s', 'm/s', 'speed of the one load when scenario_file is empty (NaN: loads.speeds_m_s[0])',
             default=float('nan'), allow_nan=True),
        ParamSpec('exit_when_done', bool, '', 'exit (code 0) once the scenario is done and every sample is '
                  'delivered: a launch then ends by itself', default=False),
        _pos('tare_s', 's', 'readings averaged by a tare on demand (~/tare) for the rest position', default=0.5),
        ParamSpec('maps_cache', str, '', 'directory of the truth maps\' cache (runtime/maps_cache.py, keyed by the '
                  'truth model, the ticks and the loads; empty: computed at every start)', default=''),
    ),
    'sensor_driver': (
        ParamSpec('autostart', bool, '', 'configure (open the ports) and activate (publish) at start; false: wait '
                  'for `ros2 lifecycle set /sensor_driver configure`, then activate', default=True),
        ParamSpec('ports', 'str[]', '', 'serial device of each laser, in the order of sensors.positions_m',
                  default=('/dev/ttyUSB0', '/dev/ttyUSB1', '/dev/ttyUSB2')),
        ParamSpec('baud', int, 'bit/s', 'RS422 baud rate of the lasers', default=115200, bounds=(9600, 921600)),
        _pos('measuring_range_m', 'm', 'measuring range MR of the lasers (ILD1700-20: 0.02 m)', default=0.02),
        _pos('sensor_rate_hz', 'Hz', 'output rate the lasers are set to (2500, 1250, 625 or 312.5)', default=2500.0),
        ParamSpec('direction', 'float[]', '', 'per sensor: +1.0 if a growing distance is an upward deflection, -1.0 '
                  'if downward', default=(-1.0, -1.0, -1.0)),
        _pos('tare_s', 's', 'time averaged for the rest position: at start, and by a tare on demand (~/tare)',
             default=0.5),
        _f('range_margin_m', 'm', 'deflections beyond +- this are out of range (invalid)', 0.0, open_lower=True,
           default=0.008),
    ),
    'light_gate': (
        ParamSpec('autostart', bool, '', 'configure (open the DAQ counter) and activate (announce passages) at '
                  'start; false: wait for `ros2 lifecycle set /light_gate configure`, then activate', default=True),
        ParamSpec('backend', str, '', 'source of the gate pulses: topic (/gate/pulse) or nidaqmx (counter inputs)',
                  default='topic', choices=('topic', 'nidaqmx')),
        ParamSpec('nidaqmx_counter', str, '', 'counter timing gate 1 -> gate 2 (nidaqmx backend)',
                  default='cDAQ1Mod1/ctr0'),
        ParamSpec('nidaqmx_terminals', 'str[]', '', 'input terminals of gate 1 and gate 2 (nidaqmx backend)',
                  default=('/cDAQ1Mod1/PFI0', '/cDAQ1Mod1/PFI1'), length=2),
    ),
    'controller': (
        _f('default_mass_kg', 'kg', 'mass used when a passage brings none (NaN: unknown, fall back)', 0.0,
           default=float('nan'), allow_nan=True),
        ParamSpec('schedule_cache', str, '', 'directory of the gain-schedule cache (empty: no cache)',
                  default=''),
        _pos('diagnostics_period_s', 's', 'window of the loop statistics', default=1.0),
        _f('deadline_s', 's', 'a state older than this when it arrives is a missed deadline', 0.0, open_lower=True,
           default=0.015),
        _f('stale_after_s', 's', 'no modal state for this long (node clock): command 0 V every period until one '
           'comes (2 periods by default)', 0.0, open_lower=True, default=0.03),
        _f('max_state_age_s', 's', 'a state older than this is not answered (the latched history a restarted '
           'controller receives)', 0.0, open_lower=True, default=0.5),
        ParamSpec('expect_series', bool, '', 'report ready (/graph/ready) only once a series plan came (movingmass '
                  'series sets it in simulation)', default=False),
    ),
    'recorder': (
        ParamSpec('root', str, '', 'directory the bags go to (one subdirectory per run)', default='runs'),
        ParamSpec('split', str, '', 'session: one bag from start to shutdown; passage: one bag per load passage and '
                  'per excitation',
                  default='session', choices=('session', 'passage')),
        _f('settle_s', 's', 'passage split: time recorded after the load left the beam', 0.0, default=1.0),
        _f('pre_trigger_s', 's', 'passage split: time recorded before the first gate pulse', 0.0, default=0.5),
        _pos('flush_period_s', 's', 'the bag is flushed to disk at least this often (a kill loses at most this)',
             default=0.5),
        ParamSpec('queue_limit', int, 'messages', 'messages waiting for the disk before new ones are dropped',
                  default=20000, bounds=(100, 10_000_000)),
        ParamSpec('scenario_file', str, '', 'scenario stored with the run (sim-run sets it; empty on a rig)',
                  default=''),
        ParamSpec('expect_series', bool, '', 'report ready (/graph/ready) only once a series plan came (movingmass '
                  'series sets it in simulation)', default=False),
    ),
    'live_view': (
        ParamSpec('host', str, '', 'address the live view listens on (127.0.0.1: this machine only; 0.0.0.0: every '
                  'interface, for a viewer on another machine of the lab network)', default='127.0.0.1'),
        ParamSpec('port', int, '', 'TCP port of the live view (Foxglove\'s default 8765; 0: a free one, logged)',
                  default=8765, bounds=(0, 65535)),
        ParamSpec('backlog', int, 'messages', 'messages queued per viewer before the oldest is dropped (a viewer '
                  'that does not read loses data, never slows the graph)', default=1024, bounds=(16, 1_000_000)),
    ),
    'shaker_driver': (
        ParamSpec('autostart', bool, '', 'configure and activate at start (a managed node: false leaves it '
                  'unconfigured until `ros2 lifecycle set /shaker_driver configure`, then activate)', default=True),
        ParamSpec('backend', str, '', 'output device: sim (publish the voltage for sim_plant) or nidaqmx (analog out)',
                  default='sim', choices=('sim', 'nidaqmx')),
        _f('watchdog_timeout_s', 's',
           'no fresh command for this long: ramp to 0 V (an older command on arrival is not applied)', 0.0,
           open_lower=True, default=0.05),
        _f('ramp_time_s', 's', 'time of the ramp from the last voltage to 0 V', 0.0, default=0.03),
        ParamSpec('nidaqmx_channel', str, '', 'analog output channel (nidaqmx backend)', default='cDAQ1Mod2/ao0'),
    ),
}
