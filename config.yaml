# Pipeline configuration, validated against workflow/schemas/config.schema.yaml
# when the workflow starts.

# Dataset folders under raw_root; each is processed independently.
datasets: [reference, skyship_b, lowalt_a]
raw_root: data/raw
processed_root: data/processed
log_root: logs

# Fit stage (defaults shown: pipeline/options.py holds them, tests/test_options_schema.py
# checks these; the keys are in workflow/schemas/config.schema.yaml).
fit:
  steady: {method: auto, tolerance: 0.01, min_periods: 2.5, non_converged: exclude}
  aero: {method: cubic, symmetry: true, out_of_envelope: clamp}
  modal_basis: {selection: paper, orders: [1, 2], directions: [y, z], zeta: 0.02,
                allocation_shapes: axis}

# Rerun recordings, one per case, and the comparison recording of the cases named in
# comparison, side by side (defaults shown, as above; docs/recordings.md). The full-rate
# file of before (35 MB per 300 s case): series_rate_hz: null, quantize: false, 600 vertices.
recordings: {exaggeration: 20.0, mesh_rate_hz: 10.0, max_vertices: 300, arrow_m_per_N: 0.02,
             trajectory_rate_hz: 2.0, series_rate_hz: 10.0, quantize: true,
             comparison: [ttc, sec, sec_lqr, sec_robust, sec_mpc]}

# How a run is stored (docs/simulation.md, "What a run writes"): every history at the full
# controller rate, the tracked positions in double, the others in IEEE single with 14
# mantissa bits (within 3.1e-5, relatively), zlib-compressed: 3.6-9.1 MB per 300 s case
# (double: 35 MB); the metrics are computed in double before storing
sim_output: {precision: single, complevel: 4, significant_bits: 14}

# Simulation cases (MODEL.md section 5), 300 s each, controller at 100 Hz.
cases:
  open_loop_low: {controller: open_loop, initial_speed_m_s: 5.0}
  open_loop_high: {controller: open_loop, initial_speed_m_s: 15.0}
  # TTC allocates with the undeformed B (Eq. 16a): all of B0, the literal reading, or its
  # rigid-body rows only (docs/simulation.md, "TTC's allocation")
  ttc: {controller: ttc}
  ttc_rigid: {controller: ttc, allocation_rows: rigid}
  sec: {controller: sec}
  sec_pitch: {controller: sec_pitch}
  # single-ingredient ablations of SEC
  sec_no_elastic_gains: {controller: sec, elastic_gains: false}
  sec_undeformed_allocation: {controller: sec, deformed_allocation: false}
  sec_no_observer: {controller: sec, observer: false}
  # beyond the paper (MODEL.md section 7): saturation-aware allocation, restoring terms kept,
  # pitch control, each from the on-track start and from rest
  sec_prioritized: {controller: sec_pitch, allocation: prioritized, feedforward: keep_restoring}
  sec_prioritized_rest: {controller: sec_pitch, allocation: prioritized,
                         feedforward: keep_restoring, initial: rest}
  sec_constrained: {controller: sec_pitch, allocation: constrained, feedforward: keep_restoring}
  sec_constrained_rest: {controller: sec_pitch, allocation: constrained,
                         feedforward: keep_restoring, initial: rest}
  sec_constrained_eso: {controller: sec_pitch, allocation: constrained,
                        feedforward: keep_restoring, observer_type: eso}
  ttc_rest: {controller: ttc, initial: rest}
  sec_rest: {controller: sec, initial: rest}
  # designed gains: LQR on the linearised plant, same saturation-aware allocation
  sec_lqr: {controller: lqr, allocation: constrained, feedforward: keep_restoring}
  # TTC with structural filtering (docs/simulation.md, "Structural filtering"): a notch at
  # each free-free elastic frequency of the fit, every rigid rate gain within the
  # frequency-separation rule (K_D <= omega_1 / 2: the yaw-rate gain 20 -> 5.0 1/s here),
  # and the rigid rows of B served alone (the paper's modal rows command the thrust that
  # cancels the structure's own stiffness K q: a neutral elastic root at low speed)
  ttc_filtered: {controller: ttc, allocation_rows: rigid,
                 structural_filter: {notch: true, notch_q: 2.0, separation: 2.0}}
  # the same with actuators that exist (the paper assumes them instantaneous): vectoring
  # servos at 20 deg/s, thrust following its command with a 0.25 s lag (assumptions)
  sec_lqr_actuators: {controller: lqr, allocation: constrained, feedforward: keep_restoring,
                      actuators: {mu_rate_max_deg_s: 20.0, thrust_time_constant_s: 0.25}}
  # the same, its modes regulated about the undeformed shape instead of the trim's static
  # deflection (the thrust then also holds the deflection the weight and buoyancy cause)
  sec_lqr_undeformed: {controller: lqr, allocation: constrained, feedforward: keep_restoring,
                       lqr: {modes_about: undeformed}}
  # from rest: a guidance layer (pipeline/sim/guidance.py) gives the LQR a feasible path onto
  # the track and schedules its gains on the command speed; without it the linear law, far
  # from its design point, never regains the track (kept as the evidence)
  sec_lqr_rest: {controller: lqr, allocation: constrained, feedforward: keep_restoring,
                 initial: rest, guidance: {type: line_of_sight}}
  sec_lqr_unguided_rest: {controller: lqr, allocation: constrained,
                          feedforward: keep_restoring, initial: rest}
  # the robust servo-elastic law (issue 24; docs/simulation.md "The robust servo-elastic
  # law"): the LQR with its rigid loops designed on the modes' quasi-static residualisation
  # (two time scales: no gain on the modes, no loop closed at their frequencies), every
  # propeller biased at half its disc in the allocation's null space (thruster biasing:
  # a correction never turns a thrust vector through zero, which the 20 deg/s servos
  # cannot), the thrust square to the bias weighted by what the servo turns in 1 s, the
  # law's own thrust allocated (direct: continuous), anti-windup per channel, Bryson
  # position 2 m and rate 0.1 rad/s, the integral over 15 s bounded at 10 of its
  # excursions (a 60 N side force held; weights chosen on the reference's box and held
  # out on the other datasets and on drawn vehicles: docs/simulation.md); the actuators
  # of sec_lqr_actuators
  sec_robust: &robust
    {controller: lqr, allocation: direct, feedforward: keep_restoring,
     lqr: {design_model: residualized, thrust_bias: 0.5, clip_mode: channel, position_m: 2.0,
           rate_rad_s: 0.1, integral_time_s: 15.0, integral_clip: 10.0},
     actuators: {mu_rate_max_deg_s: 20.0, thrust_time_constant_s: 0.25}}
  sec_robust_rest: {<<: *robust, initial: rest, guidance: {type: line_of_sight},
                    duration_s: 500.0}
  # the robust law against a plant it was not designed on (issue 24 §5): the structure's
  # inertia and the added mass 20 % heavier or lighter than its model, and a steady 60 N
  # side force (pipeline.options.TruthOptions; the design, trim and observer keep the
  # nominal model); the aerodynamic coefficients +-20 %
  sec_robust_heavy: {<<: *robust,
                     truth: {mass_scale: 1.2, added_mass_scale: 1.2, side_force_N: 60.0}}
  sec_robust_light: {<<: *robust,
                     truth: {mass_scale: 0.8, added_mass_scale: 0.8, side_force_N: 60.0}}
  sec_robust_aero_high: {<<: *robust, truth: {aero_scale: 1.2}}
  sec_robust_aero_low: {<<: *robust, truth: {aero_scale: 0.8}}
  # constrained MPC (pipeline/sim/mpc.py, docs/simulation.md "Model-predictive control"):
  # the thrust disc and the vectoring rate as hard constraints over a 1 s horizon, on the
  # robust law's model and weights (the residualised rigid model, the thrust bias); the
  # thrust lag left out of the prediction (with it the plan's gains close the loop near
  # the elastic frequencies: the reference's box 0/64); the actuators of
  # sec_lqr_actuators
  sec_mpc: &mpc
    {controller: mpc, feedforward: keep_restoring,
     lqr: {design_model: residualized, thrust_bias: 0.5, position_m: 2.0, rate_rad_s: 0.1,
           integral_time_s: 15.0, integral_clip: 10.0},
     mpc: {prediction_lag: false},
     actuators: {mu_rate_max_deg_s: 20.0, thrust_time_constant_s: 0.25}}
  sec_mpc_rest: {<<: *mpc, initial: rest, guidance: {type: line_of_sight}, duration_s: 500.0}

# Sweeps (docs/sweeps.md): every parameter point runs every base case (paired comparison);
# chunks of chunk_size cases are one job each, integrated together (pipeline/sim/batch.py).
sweeps:
  # the default robustness sweep: a (1 - cos) gust of three amplitudes from two directions,
  # TTC against the designed-gains SEC, 60 s each (12 cases, 2 chunks; seconds)
  robustness:
    bases: [ttc, sec_lqr]
    overrides: {duration_s: 60.0, wind: {type: gust, start_s: 10.0, length_m: 50.0}}
    sampling: grid
    parameters:
      wind.amplitude_m_s: [0.5, 1.0, 2.0]
      wind.azimuth_deg: [90.0, 0.0]
    chunk_size: 6
    datasets: [reference]
  # where the servo-elastic effect matters (issue 17 §6, docs/simulation.md "The
  # servo-elastic effect"): airspeed (dynamic pressure) against envelope stiffness
  # (stiffness_scale multiplies K, the damping by its root: a softer, less pressurised
  # envelope), the paper's SEC and the designed LQR on the full plant beside the TTC
  # with its rigid rows: the fault SEC's model misses and the displacement ratios
  # (16 points x 3 bases = 48 cases of 120 s, 2 chunks; seconds)
  servo_elastic:
    bases: [ttc_rigid, sec, sec_lqr]
    overrides: {duration_s: 120.0}
    sampling: grid
    parameters:
      reference_speed_m_s: [5.0, 10.0, 15.0, 20.0]
      stiffness_scale: [0.03, 0.1, 0.3, 1.0]
    chunk_size: 24
    # lowalt_a flies it to 30 m/s, 500 Pa (its dataset_overrides: 72 cases, 3 chunks)
    datasets: [reference, lowalt_a]
    summary:
      x: reference_speed_m_s
      hue: stiffness_scale
      title: "fault = thrust wrench the controller's model misses, after 20 s"
      panels:
        - {metric: fault_rms_moment_N_m, base: sec}
        - {metric: fault_rms_moment_N_m, base: sec_lqr}
        - {metric: fault_rms_force_N, base: sec_lqr}
        - {metric: rms_disp_mean_m, ratio: [sec, ttc_rigid]}
        - {metric: rms_disp_mean_m, ratio: [sec_lqr, ttc_rigid]}
        - {metric: saturation_fraction}
  # Monte Carlo over gust amplitude, direction and length: 500 points x 2 bases = 1000
  # cases of 300 s, 10 chunks (1 min 33 s on 2 cores, docs/sweeps.md). Run it: enabled: true
  robustness_mc:
    enabled: false
    bases: [ttc, sec_lqr]
    overrides: {wind: {type: gust, start_s: 50.0}}
    sampling: random
    samples: 500
    seed: 20261213
    parameters:
      wind.amplitude_m_s: {uniform: [0.0, 3.0]}
      wind.azimuth_deg: {uniform: [0.0, 360.0]}
      wind.length_m: {uniform: [20.0, 200.0]}
    chunk_size: 100
    datasets: [reference]

# Region of attraction (docs/roa.md): every closed-loop case the dataset runs, from seeded
# starts drawn over the box by a Latin hypercube, each run for duration_s through the batch;
# tracked = status ok and RMS position error over the last 100 s below threshold_m
# (metrics/roa.parquet, figures/roa.png, the tracked fraction in metrics.parquet). 8 starts
# per case and the issue's 64 for sec_lqr keep the default run about 2-3 minutes longer on
# 2 cores (docs/benchmarks.md); n_starts alone is 64 (pipeline/options.py RoaOptions).
# The MPC's and the robust law's starts are the issues' (64 on track, 32 from rest over
# 500 s); their cost on 2 cores: benchmarks/bench_roa.py (docs/benchmarks.md)
roa:
  n_starts: 8
  n_starts_by_case: {sec_lqr: 64, sec_mpc: 64, sec_mpc_rest: 32, sec_robust: 64,
                     sec_robust_rest: 32, sec_robust_heavy: 32, sec_robust_light: 32,
                     sec_robust_aero_high: 32, sec_robust_aero_low: 32}
  # a start from rest reaches the track first: its last 100 s are those of 500 s
  duration_s_by_case: {sec_robust_rest: 500.0, sec_mpc_rest: 500.0}
  seed: 20261224
  box: {heading_deg: [-5.0, 5.0], lateral_m: [-5.0, 5.0], vertical_m: [-2.0, 2.0],
        sideslip_deg: [-5.0, 5.0], speed_error_m_s: [0.0, 0.0]}
  duration_s: 300.0
  last_s: 100.0
  threshold_m: 1.0

# How the paper's claims are judged (docs/simulation.md, section Claims): the chaos probe
# of the claim cases, ensembles of perturbed starts for the chaotic ones. Keys (defaults in
# pipeline/options.py ClaimsOptions): ensemble_size, offset_m, rotation_rad, seed, probe_m,
# probe_rad, chaos_threshold, holds_fraction, min_testable_fraction.
claims: {}

# Linear closed-loop analysis (docs/analysis.md): each case linearised about its operating point
# at these airspeeds (its own speed added), eigenvalues, margins at the plant input, singular
# values, allocation conditioning; predictions against the nonlinear runs. Other keys (defaults
# in pipeline/analysis/case.py AnalysisOptions): lqr (redesign | as_configured),
# neutral_growth_1_s, fd_step, frequencies, f_min_hz, saturation_threshold, key_cases.
analysis:
  speeds_m_s: [0.5, 2.0, 5.0, 8.0, 12.0]

# The second shipped dataset (docs/second_dataset.md): scattered FSI conditions need the
# rbf interpolant; a reduced set of cases keeps the default run short.
dataset_overrides:
  skyship_b:
    fit: {aero: {method: rbf}}
    run_cases: [open_loop_low, ttc, sec, sec_lqr, sec_robust, sec_robust_rest, sec_mpc,
                sec_mpc_rest]
    # its FSI runs span 6 to 16 m/s and the cases track the reference's 5 m/s, below them:
    # run flagged (every artifact reports the fraction outside the table), not refused, so
    # that both datasets fly the same cases (docs/simulation.md, the aerodynamic table's range)
    case_defaults: {outside_table: flag}
  # The third (docs/lowalt_a_dataset.md): a low-altitude vehicle at 1 km, FSI conditions on
  # a full grid of 3 to 30 m/s (the default cubic fit; the 5 m/s track inside the table),
  # the same reduced cases, the robust law and the MPC on track; its region of attraction
  # 8 starts per closed-loop case but the robust law's and the MPC's (not the 64 of sec_lqr
  # elsewhere)
  lowalt_a:
    run_cases: [open_loop_low, ttc, sec, sec_lqr, sec_robust, sec_robust_rest, sec_mpc]
    roa: {n_starts_by_case: {sec_lqr: 8}}
    # the servo-elastic sweep over its FSI speeds: 5 to 30 m/s, q = 14 to 500 Pa
    sweeps:
      servo_elastic:
        parameters: {reference_speed_m_s: [5.0, 10.0, 15.0, 20.0, 25.0, 30.0]}
