# movingmass_ros: the rig and its controller, as a ROS 2 parameter file.
#
# Every node reads the "/**" section (the physical description is shared); node-specific settings
# follow in sections named after the node. SI units throughout (REP 103). "Paper" is
# Stancioiu et al., "Active vibration control of a small-scale flexible structure subject to
# moving-loads and experimental validation" (shared/reference/paper.txt); a value the paper does
# not give says why it was chosen. Floats are written with a decimal point: rcl's YAML parser
# types 1000 as an integer and 1000.0 as a double.
/**:
  ros__parameters:
    beam:
      length_m: 0.6                     # span L, simply supported (paper 5.1)
      mass_per_length_kg_m: 0.535       # rho*A of the aluminium beam with its polymer guide rails (paper 5.1)
      flexural_rigidity_n_m2: 11.68     # EI with the guide rails (paper 5.1)
      damping_ratio: 0.03               # constant modal damping ratio zeta of every mode (paper 5.1)
      gravity_m_s2: 9.81                # standard gravity; the paper's load term is -m g psi(vt)

    sensors:
      positions_m: [0.15, 0.25, 0.35]   # laser sensors x_s1..x_s3 (paper 5.1)
      evaluation_position_m: 0.25       # x_s2, where the paper reports peak deflection (paper 5.2)

    shaker:
      position_m: 0.5                   # actuator x_a (paper 5.2)
      stiffness_n_m: 3500.0             # k_a of the powered shaker (paper 5.1, "active shaker")
      damping_n_s_m: 80.0               # c_a (paper 5.1)
      passive_stiffness_n_m: 12000.0    # k_a of the unpowered shaker, used with powered: false (paper 5.1)
      force_constant: 4.6               # gamma in f = gamma z, N per unit z (paper 5.1)
      pole_rad_s: 10000.0               # alpha in dz/dt = -alpha z + beta u: the actuator pole at -10^4 1/s (paper 5.2, Fig. 10 text)
      input_gain: 10000.0               # beta, 1/s. Not in the paper. beta = alpha gives unit static gain, so z is an
                                        # "effective voltage" and gamma = 4.6 N/V the static force per volt
      voltage_limit_v: 4.0              # u_0 of |u| <= u_0. Not in the paper: +-4 V gives +-18.4 N at 4.6 N/V, the rated
                                        # force class of a 4 lbf (17.8 N) shaker such as the Data Physics V4 of the rig
      powered: true                     # "no control" is the powered shaker at u = 0 (k_a = 3500); the paper's
                                        # validation without the amplifier used passive_stiffness_n_m

    controller:
      period_s: 0.015                   # control and sampling period, 66.7 Hz (paper 5.1)
      n_modes: 3                        # modes of the controller's model: three sensors give three modes (paper 4)
      # Q = diag(1000, 100, 10, 0.1, 0.01, 0.01, 0.01, 0) is printed with 8 entries (paper 5.2) for the 7-state
      # vector [q1 q2 q3 qdot1 qdot2 qdot3 z] (k4 is the gain of qdot1, paper 5.2). Read in order, the first seven
      # weight the seven states and the trailing 0 has no state. docs/model.md compares the other reading
      # (z weight 0): it makes the time-invariant law far stronger than the paper observed.
      q_weights: [1000.0, 100.0, 10.0]  # weights of q1..q3, 1/m^2 (paper 5.2)
      qdot_weights: [0.1, 0.01, 0.01]   # weights of qdot1..qdot3, s^2/m^2 (paper 5.2)
      z_weight: 0.01                    # weight of the actuator state z (paper 5.2, 7th entry)
      r_weight: 0.00009                 # R, 1/V^2 (paper 5.2)
      terminal_weight: Q                # F = Q (paper 5.2); "ARE": F = the time-invariant Riccati solution instead
      states: [q1, q2, q1dot]           # fed-back states (paper 5.2); "all" for full state (z from the actuator model)
      design: discrete                  # discrete: exact ZOH model at period_s (correct for the sampled loop);
                                        # continuous: Riccati ODE, gains sampled (the paper's MATLAB way). docs/model.md
      mode: tv                          # none | ti | tv | preview at start-up; changeable at run time
      post_passage: ti                  # law between passages and after t_f: ti | none
      mass_source: announced            # announced (light gates, /load/mass) | identified from the deflection
      mass_id_prior_kg: 0.385           # kg: the middle of the paper's balls (0.261-0.509): the regression's dynamics and
                                        # the controller's mass until identified; the 3-mode fit is within 0.8 % over
                                        # 0.2-0.6 kg from it (core/mass_id.py)
      mass_id_fraction: 0.25            # fit over the first quarter of the passage time (then the load is at L/4, the
                                        # 0.15 m sensor sees ~40 % of its peak): the target is 5 % by then
      mass_id_disagreement: 0.2         # an announced mass 20 % off the identified one is reported (the wrong ball, a
                                        # typo): the fit is within 1 %, the balls differ by 30-40 %
      # gain_mass_kg: 0.371             # (default NaN: scheduled by each load's mass) the time-varying gain of one
                                        # mass for every load, as the paper's Figs 14-15 compare; `movingmass table
                                        # --gain-mass KG` and `simulate/sim-run --gain-mass KG` set it
      schedule_masses_kg: [0.261, 0.322, 0.371, 0.509]  # gain schedule k(m): the paper's masses m1..m4 (paper 5.3)
      schedule_mass_tolerance: 0.02     # a mass up to 2 % beyond the lightest or heaviest gets that edge's gain: the
                                        # identified mass is within 0.3-0.6 % (core/mass_id.py), so the paper's own
                                        # 0.509 kg ball never falls off its schedule; the masses are 16-37 % apart
      schedule_speeds_m_s: [0.55]       # nominal speed(s) of the schedule; gains are time-stretched to the
                                        # measured speed (paper 5.3). 0.55 m/s: the faster of the paper's speeds
      schedule_points: 2001             # samples of the normalised time grid tau = t/t_f in [0, 1] per schedule entry
                                        # (0.5 ms at 0.55 m/s: resolves the gain's rise in the last 20-30 ms)
      delay_s: 0.005                    # sample -> shaker: the graph measured 3-6 ms (tick latency p50 3.4 ms, p99 4.8-6.4 ms,
                                        # docs/results/performance.md) and the lasers average over the tick. Not in the paper. The
                                        # plant applies it; the preview design and the Kalman filter model it
      # Preview LQ (controller mode preview; movingmass_ros/core/preview.py). Not in the paper: its Q/R make any
      # preview weak (the z weight dominates), so these weigh what the rig is judged by, the deflection.
      preview_sensor_weights: [2.0e+6, 1.2e+7, 1.0e+6]  # 1/m^2 at 0.15/0.25/0.35 m: 1 mm at the evaluation sensor
                                        # (the one the paper reports) weighs as much as 7.7 V of command (1.2e7 * 1e-6 =
                                        # 0.2 * 7.7^2); 0.15 m, the sensor farthest from the shaker, twice 0.35 m. Chosen by the sweep in
                                        # docs/model.md section 8 (worst case over masses, speeds, beliefs, beta)
      preview_beam_weight: 2.0e+6       # 1/m^3 on int w^2 dx: keeps the rest of the beam (x > 0.35 m) from paying for it
      preview_qdot_weight: 1.0e+2       # s^2/m^2 per modal velocity: a little damping of the free vibration after exit
      preview_r_weight: 0.2             # 1/V^2: the heaviest ball needs |u| <= 3.1 V (beta 20 % low), inside the 3.2 V
                                        # target (u_0 = 4 V); 0.15 buys 0.4 % of peak for the same voltage
      preview_rate_weight: 20.0         # 1/V^2 on (u_k - u_{k-1})^2: it keeps the law's gain low near the 33 Hz
                                        # Nyquist frequency. Without it the loop is stable only for a delay of 3-12 ms
                                        # (the third mode, 150-185 Hz with the load, aliases there); 20 gives it the
                                        # gain margin for a shaker 0.5-3x the model's static gain, which no one knows
                                        # before measuring a rig (5 held 0-26 ms of delay but not 3x: 111-172 % of no
                                        # control); it costs up to 1.8 points at 0.25 m (the bench's worst: 7.8 -> 9.6 %)
      preview_weights_gain_n_per_v: 4.6 # N/V: the two weights above are for this static gain (the nominal shaker);
                                        # the design scales them by (the model's gain / 4.6)^2, so an identified
                                        # half-strength shaker gets the same loop at twice the voltage (designed on
                                        # it, 0.261 kg at 0.6 m/s: 6.5 % at 2.54 V; unscaled 19.0 % at 2.20 V)
      preview_guard_nyquist_v: 0.2      # V: a voltage alternating tick to tick this much is a loop running away (the
                                        # designed loop's largest is 0.014 V over docs/results/preview.md; unstable loops pass
                                        # 0.2 V while the deflection is below the no-control peak): 0 V until the next load
      preview_guard_nyquist_s: 0.045    # s: three ticks in a row, so one disturbed tick (a late command) does not trip it
      preview_guard_saturated_s: 0.0    # s; 0 = off: a push against the limit still reduces the deflection (a shaker
                                        # half as strong as the model: with 0.1 s it opened working loops, 95-105 % of
                                        # no control; off, <= 44 %: docs/results/preview.md "Model error"); a loop that runs
                                        # into the limit is caught by the deflection guard
      preview_guard_deflection: 0.5     # a sensor beyond half the no-control peak the model predicts for the plan opens
                                        # the loop: the designed loop stays below 28 % there, with the belief 20 % off
                                        # below 35 % of the predicted peak; a loop the shaker's gain has made unstable
                                        # passes it long before its own peak (docs/results/preview.md)
      preview_guard_release_s: 0.2      # s: tripped, the voltage ramps to 0 V over 0.2 s (8 periods of the loaded first
                                        # mode): released at once the feedforward's push drops the load onto the beam
                                        # like a step (up to 150 % of the no-control peak), ramped 86-103 % (docs/results/preview.md)
      preview_settle_s: 0.5             # horizon after the load has left: the first mode (~25 Hz, zeta 0.03) decays by
                                        # 1/e in 0.2 s; the empty-beam law takes over after it
      excitation_signal: multisine      # excite (core/excitation.py): periodic, so whole periods have no leakage
      excitation_band_hz: [2.0, 33.0]   # Hz: up to the ticks' Nyquist frequency (33.3 Hz); the first mode is ~25 Hz
      excitation_amplitude_v: 1.0       # V: a quarter of the limit; the simulated beam moves 0.37-0.58 mm at the sensors
      excitation_duration_s: 40.0       # s: four periods of the multisine, so the spectrum averages over three
      excitation_period_s: 10.0         # s: the multisine's lines 0.1 Hz apart (the first mode's half-power width
                                        # at zeta 0.03 is ~1.5 Hz: about 15 lines across it)
      excitation_ramp_s: 0.5            # s: fade in and out (no step kicks the beam), and the ramp when refused
      excitation_seed: 1                # prbs start state, steps' levels
      preview_coast_s: 0.1              # s: a stalled host (a 19 MB hostile message took the samples 71 ms) holds the
                                        # last voltage this long: 0 V after a 2 V feedforward let the heavy load's whole
                                        # weight land on the beam (143 % of no control); a longer gap is a dead sensor
      preview_release_s: 1.0            # s: then the ramp to 0 V. Samples gone for good from 0.2 of a passage (four
                                        # loads 0.26-0.51 kg): 0.2 s gave 100-102 % of no control, 0.5 s 68-100 %,
                                        # 1 s 54-73 %; the loop runs open meanwhile, within the plan's voltages
      preview_model_nrmse: 0.5          # model check (core/model_check.py): a model that misses half the range of a
                                        # no-control passage is wrong, not imprecise (a correct one: 0.01 with 1 um
                                        # noise; EI x0.6: 0.17 with preview still at 30 % of no control)
      preview_voltage_fraction: 1.0     # the plan may use the whole limit: a load that needs more gets the best plan
                                        # inside it (a QP). A margin for the feedback costs peak: 0.9 (1.8 V of a 2 V
                                        # limit) left 32 % at 0.25 m for 0.509 kg at 0.3 m/s, 1.0 24.5 % (as clipping
                                        # the plan does, at half the time against the limit: 0.36 s, not 0.75 s)

    estimator:
      lowpass_order: 10                 # Butterworth low-pass on the deflection derivative: 10th order (paper 5.1)
      lowpass_cutoff_hz: 10.0           # f_3dB = 10 Hz (paper 5.1)
      max_condition_number: 1000.0      # refuse a sensor layout whose Psi is worse conditioned. Not in the paper:
                                        # the rig's layout gives 3.7; noise is amplified by up to cond(Psi)
      max_deflection_m: 0.01            # |w| beyond 10 mm is no measurement (the ILD1700-20 reads 20 mm, +-10 mm
                                        # about the tared rest; the paper's peaks are 1.5 mm): the sensor is invalid
      max_bridged_ticks: 2              # one or two lost samples (30 ms) are bridged by linear interpolation; a
                                        # longer gap restarts the 10 Hz derivative filter (settles in ~0.3 s)
      kalman_sensor_noise_m: 3.0e-6     # Kalman filter (controller mode preview): the ILD1700's ~1 um plus what modes
                                        # 4-8 add at the sensors through Psi (a few um while the load is on the beam)
      kalman_velocity_noise_m_s: 2.0e-5 # per tick: model error of the 3-mode model (unmodelled modes, damping)
      kalman_force_noise_n: 0.03        # per tick, each modal force beyond the believed load: a 20 % mass error of a
                                        # 0.5 kg ball is up to 1 N of modal force, changing over a passage of >= 0.6 s.
                                        # 0.03 N tracks it; 0.08 made the loop oscillate for a light, fast-believed
                                        # load (docs/model.md section 8), so this keeps a factor 2.5

    loads:                              # the paper's experiments (paper 5.2, Tables 1-2)
      masses_kg: [0.261, 0.371, 0.509]  # steel balls
      speeds_m_s: [0.3, 0.55]

    light_gates:
      spacing_m: 0.1                    # distance between the two gates. Not in the paper ("two induction sensors
                                        # before the mass enters the structure"): 0.1 m gives 100 ms at 1 m/s
      distance_to_beam_m: 0.05          # from the second gate to the left support (x = 0). Not in the paper: short,
                                        # so the speed measured is the speed on the beam
      min_speed_m_s: 0.15               # reject slower passages: below the paper's range (0.22-0.95 m/s, Fig. 16)
      max_speed_m_s: 1.5                # reject faster passages; the schedule is not valid far from 1 m/s
      dead_time_s: 0.02                 # a second pulse of the same gate within this time is a bounce, not a load

    simulation:
      n_modes: 8                        # modes of the "truth" plant (the controller uses 3): spillover to
                                        # modes 4-8 (327-1305 Hz) is part of the test. Paper: 3 suffice for the response
      max_step_s: 0.001                 # longest sub-step of the piecewise-exponential integration of the
                                        # time-varying plant (exact for the stiff actuator pole)
      t_after_s: 1.0                    # simulated time after the last load leaves the beam
      t_before_s: 0.1                   # simulated time before the first light-gate pulse
      truth_file: ''                    # the simulated rig's truth apart from the model: YAML of beam.*, shaker.*,
                                        # sensors.* (and simulation.n_modes) the plant uses instead (truth.py); '' = model
      sensor_noise_m: 0.0               # std of white sensor noise per tick (0 = ideal). The ILD1700 resolves ~1 um
      sensor_offset_m: [0.0, 0.0, 0.0]  # constant error per sensor (a tare error); 0 = ideal
      sensor_quantum_m: 0.0             # resolution; 0 = ideal. The lasers' 14 bits over 20 mm: 1.2e-6 m
      seed: 1                           # seed of the noise generator: runs are deterministic
      raw_rate_hz: 1000.0               # Hz: the simulated lasers' samples between the ticks (/beam/deflection_raw),
                                        # 15 a tick, for identification above 33 Hz (the ILD1700 outputs up to 2.5 kHz;
                                        # 1 kHz is the integration's 1 ms piece). Same noise and resolution, own seed

    security:
      key_file: ~/.ros/movingmass_ros/control.key  # key that authenticates the control path (movingmass_ros/auth.py).
                                        # Not in the paper: rclpy gives no publisher identity and the wheels' Fast DDS
                                        # has no security plugins, so without it any process on the lab network could
                                        # command the shaker. Created (mode 0600) by the first node that starts; every
                                        # node of the rig reads the same file. sim-run makes a fresh one per run, in memory.
                                        # '' turns authentication off.

    scheduling:
      fifo_priority: 50                 # SCHED_FIFO priority of the control-path processes (plant or lasers,
                                        # estimator, controller, shaker driver). Not in the paper: on a shared machine a
                                        # burst of other work (here: ten `ros2 param set` processes) delayed commands past
                                        # the shaker's 50 ms watchdog. 50 is ros2_control's controller_manager default;
                                        # needs CAP_SYS_NICE or an rtprio limit (limits.conf), else a warning and the
                                        # normal scheduler. 0 turns it off; lockstep runs do not use it.

# The recorder on the rig: a bag per passage and per excitation, which `movingmass series` and
# `movingmass commission` at the rig take one by one (rig.launch.py passes this file to every node;
# sim.launch.py and sim-run keep one bag per run).
recorder:
  ros__parameters:
    split: passage                      # a bag from pre_trigger_s before each load's first gate pulse to settle_s
                                        # after its exit, and one per excitation (series and commission need it)
    pre_trigger_s: 1.2                  # before the first gate pulse: the estimator's derivative filter, which replay
                                        # starts from rest, forgets its history to ~1e-11 V by the announcement
                                        # (movingmass_ros/run/series.py PRE_TRIGGER_S; 0.5 s left 2e-8 V)
    settle_s: 1.0                       # after the load's exit: the free vibration has decayed below the noise

# The live view (launch argument live:=true, `movingmass sim-run --live`): the rig's topics to Foxglove.
live_view:
  ros__parameters:
    host: 127.0.0.1                     # loopback: a viewer on this machine; 0.0.0.0 opens it to the lab network
    port: 8765                          # Foxglove's default for a WebSocket connection
