$schema: "https://json-schema.org/draft/2020-12/schema"
title: pipeline configuration (config.yaml)
description: >
  Validated when the workflow starts; unknown keys, wrong types and values out
  of range stop the run with a message naming the key. No default is declared
  here: an omitted option takes its dataclass field's default (default: see
  pipeline/options.py), so the workflow and the command line resolve the same
  options (tests/test_options_schema.py checks that this schema and the
  dataclasses agree).
type: object
additionalProperties: false
required: [datasets]
properties:
  datasets:
    description: dataset folders under raw_root to process (data/raw/<name>/)
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: string, pattern: "^[A-Za-z0-9_.-]+$"}
  raw_root:
    description: folder holding the dataset folders
    type: string
  processed_root:
    description: folder for every stage's artifacts (regenerable, git-ignored)
    type: string
  log_root:
    description: folder for the per-rule logs
    type: string
  fit:
    description: fit stage (steady coefficients, aerodynamic table, modal basis)
    type: object
    additionalProperties: false
    properties:
      steady:
        type: object
        additionalProperties: false
        properties:
          method:
            description: >
              steady value of a history: last_period (the paper's time average over
              the last full oscillation period), damped_fit (asymptote of a fitted
              damped sinusoid), auto (the paper's when the record holds min_periods
              periods and has settled, else the fit)
            enum: [auto, last_period, damped_fit]
          tolerance:
            description: convergence tolerance, fraction of each coefficient's range (1)
            type: number
            exclusiveMinimum: 0
            maximum: 0.5
          min_periods:
            description: periods a record must hold for auto to use the paper's average (1)
            type: number
            minimum: 1
            maximum: 20
          non_converged:
            description: a non-converged history is excluded from the table, or stops the run
            enum: [exclude, stop]
      aero:
        type: object
        additionalProperties: false
        properties:
          method:
            description: interpolant the simulation uses (grid methods need a full grid; rbf for scattered conditions)
            enum: [linear, cubic, pchip, rbf]
          symmetry:
            description: fill mirrored sideslip from lateral symmetry (cy, cl, cn odd; cx, cz, cm even)
            type: boolean
          out_of_envelope:
            description: outside the table, clamp to its edge (counted) or raise
            enum: [clamp, raise]
          cv_methods:
            description: methods to cross-validate (fit/aero_fit_quality.parquet)
            type: array
            minItems: 1
            uniqueItems: true
            items: {enum: [linear, cubic, pchip, rbf]}
      modal_basis:
        type: object
        additionalProperties: false
        properties:
          selection:
            description: >
              paper (first and second bending split into y and z coordinates, MODEL.md
              section 2), modes (listed mode numbers, one full-shape coordinate each),
              auto (one full-shape coordinate per bending order and direction, classified
              from the shapes)
            enum: [paper, modes, auto]
          modes:
            description: Mechanical mode numbers for selection modes
            type: array
            items: {type: integer, minimum: 1}
            uniqueItems: true
          orders:
            description: bending orders for selection paper/auto
            type: array
            items: {type: integer, minimum: 1, maximum: 10}
            minItems: 1
            uniqueItems: true
          directions:
            description: bending planes for selection paper/auto
            type: array
            items: {enum: [y, z]}
            minItems: 1
            uniqueItems: true
          zeta:
            description: structural damping ratio of every modal coordinate (1)
            type: number
            minimum: 0
            maximum: 1
          allocation_shapes:
            description: >
              shapes at the mounts for allocation and thrust: axis (sampled on the hull
              axis, the paper's Phi_bar), arm (rigid outrigger: translation plus the
              slope-based rotation times the arm) or section (rigid outrigger with the
              section rotation fitted from the nodes)
            enum: [axis, arm, section]
          n_stations:
            description: stations along the hull axis for shape evaluation (1)
            type: integer
            minimum: 11
            maximum: 2001
  cases:
    description: >
      simulation cases, one Snakemake job each (data/processed/<dataset>/sim/<case>.nc);
      keys are case names, values the case's options (pipeline.options.CaseOptions;
      default: see pipeline/options.py)
    type: object
    propertyNames: {pattern: "^[A-Za-z0-9_]+$"}
    additionalProperties:
      type: object
      additionalProperties: false
      properties:
        controller:
          description: open_loop (constant trim thrust), ttc, sec, sec_pitch (MODEL.md section 4 gains), lqr (designed gains, pipeline/sim/lqr.py), mpc (constrained model-predictive control on the LQR's model and weights, pipeline/sim/mpc.py)
          enum: [open_loop, ttc, sec, sec_pitch, lqr, mpc]
        elastic_gains: {type: boolean, description: "modal-channel gains on (default: see pipeline/options.py)"}
        deformed_allocation: {type: boolean, description: "allocate with the deformed B (default: see pipeline/options.py)"}
        observer: {type: boolean, description: "disturbance observer on (default: see pipeline/options.py)"}
        observer_gain: {type: number, exclusiveMinimum: 0, maximum: 1000, description: "Lambda (1/s), times identity"}
        feedforward:
          description: paper (cancel all modelled forces) or keep_restoring (leave out F_S and the pendulum moment)
          enum: [paper, keep_restoring]
        allocation:
          enum: [pinv, prioritized, constrained, direct]
          description: "thrust allocation: pinv (Moore-Penrose then clipping, the paper's), prioritized (rigid rows first, modes in their null space), constrained (least squares inside each propeller's 500 N disk), direct (a law that commands thrust, lqr: its thrust where feasible, else the nearest feasible in the weighted wrench, damped towards it)"
        observer_type: {enum: [paper, eso], description: "paper: first-order, bandwidth Lambda; eso: third-order extended-state observer on the momentum"}
        observer_bandwidth_rad_s: {type: number, exclusiveMinimum: 0, maximum: 200, description: "ESO bandwidth (rad/s)"}
        KP: {type: array, items: {type: number, minimum: 0, maximum: 10000}, description: "K_P over the channels (1/s^2)"}
        KD: {type: array, items: {type: number, minimum: 0, maximum: 10000}, description: "K_D over the channels (1/s)"}
        initial: {enum: [on_track, rest], description: "initial state: on the reference at t = 0, or at rest at the origin"}
        initial_speed_m_s: {type: number, minimum: 0, maximum: 50, description: "open loop: initial and trim airspeed (m/s)"}
        duration_s: {type: number, exclusiveMinimum: 0, maximum: 36000, description: "simulated time (s)"}
        Ts_s: {type: number, minimum: 0.001, maximum: 0.1, description: "controller sample time (s)"}
        substeps: {type: integer, minimum: 1, maximum: 100, description: "RK4 steps per sample"}
        thrust_model: {enum: [paper, full], description: "the plant's thrust model: paper (Eq. 5-7) or full mount rotation (default: see pipeline/options.py)"}
        mount_shapes: {enum: [axis, arm, section], description: "the plant's mode shapes at the mounts: axis (the paper's), arm (rigid outrigger), section (outrigger turned by the fitted section rotation) (default: see pipeline/options.py)"}
        model_thrust_model: {enum: [paper, full], description: "the controller's model of the thrust: the paper's Delta or the full rotation (default: see pipeline/options.py)"}
        model_mount_shapes: {enum: [axis, arm, section], description: "the controller's model of the mount shapes (default: see pipeline/options.py)"}
        allocation_rows: {enum: [all, rigid], description: "rows of B the allocation serves: all (the literal Eq. 16a, rigid and modal) or rigid (the six rigid-body rows only)"}
        heaviness_N: {type: [number, "null"], minimum: -20000, maximum: 20000, description: "weight minus buoyancy (N), overriding the vehicle's (null: the vehicle's, from the manifest's vehicle.buoyancy_source, ingest/vehicle.json heaviness_N; default: see pipeline/options.py)"}
        mass_model: {enum: [table1, fe], description: "M_RB, M_re and M_ee (MODEL.md section 8): fe (all three from the FE model's nodal mass distribution with the concentrated masses and the gas, fit/modal_basis.nc M_RB_fe, M_re_fe, M_ee_fe: M_sys positive definite without added mass) or table1 (the manifest's mass, CG, inertia in kg, m, kg m^2; M_re from the participation factors; M_ee the basis's generalized_mass) (default: see pipeline/options.py)"}
        added_mass: {enum: [manifest, lamb, none], description: "M_A (kg, kg m, kg m^2): lamb (Lamb's 1932 k-factors of the prolate spheroid of the hull's length and volume at the flight density, fit/modal_basis.nc added_mass_lamb), manifest (vehicle.added_mass: paper Table 1 on the reference, sea-level-like values), or none (default: see pipeline/options.py)"}
        initial_offset_m: {type: array, items: {type: number, minimum: -10000, maximum: 10000}, minItems: 3, maxItems: 3, description: "added to the initial position (m, inertial); perturbed starts of an ensemble"}
        initial_rotation_rad: {type: array, items: {type: number, minimum: -3.1415927, maximum: 3.1415927}, minItems: 3, maxItems: 3, description: "added to the initial roll, pitch, yaw (rad; within +-pi: an angle in degrees is refused)"}
        initial_deformation: {enum: [undeformed, trim], description: "the modes at t = 0: undeformed (q = 0, the loads applied at once) or, on the track, the static deflection of the plant's trim at the track's speed (a vehicle already flying it)"}
        initial_sideslip_rad: {type: number, minimum: -1.5, maximum: 1.5, description: "on the track: the initial sideslip (rad), the body velocity turned about z at the same speed; a start of the region-of-attraction box"}
        initial_speed_error_m_s: {type: number, minimum: -50, maximum: 50, description: "on the track: added to the initial forward speed (m/s)"}
        zeta: {type: number, minimum: 0, maximum: 1, description: "structural damping ratio override (1)"}
        open_loop_thrust: {enum: [trim, drag], description: "open loop's constant thrust: trim (every force and moment balanced, the heaviness included) or drag (equal forward thrust balancing the drag alone)"}
        stiffness_scale: {type: number, exclusiveMinimum: 0, maximum: 1000000, description: "the modal stiffness times this (envelope pressure study), the damping times its square root (1)"}
        reference_speed_m_s: {type: number, exclusiveMinimum: 0, maximum: 100, description: "the track's speed along reference_velocity_m_s (m/s)"}
        wind:
          type: object
          description: "wind: {type: none|steady|gust|turbulence, ...} (pipeline/sim/wind.py; the keys a type takes: pipeline.options.WIND_KEYS)"
          required: [type]
          additionalProperties: false
          properties:
            type: {enum: [none, steady, gust, turbulence]}
            speed_m_s: {type: number, minimum: 0, maximum: 100, description: "steady wind speed (m/s)"}
            from_deg: {type: number, minimum: -360, maximum: 360, description: "steady wind from (deg, meteorological)"}
            amplitude_m_s: {type: number, minimum: -50, maximum: 50, description: "gust amplitude (m/s)"}
            length_m: {type: number, exclusiveMinimum: 0, maximum: 100000, description: "gust length or turbulence scale length (m)"}
            start_s: {type: number, minimum: 0, maximum: 36000, description: "gust start (s)"}
            azimuth_deg: {type: number, minimum: -360, maximum: 360, description: "gust direction (deg)"}
            elevation_deg: {type: number, minimum: -90, maximum: 90, description: "gust elevation, positive down (deg)"}
            sigma_m_s:
              description: "turbulence intensity (m/s), one or per axis"
              oneOf:
                - {type: number, minimum: 0, maximum: 20}
                - {type: array, items: {type: number, minimum: 0, maximum: 20}, minItems: 3, maxItems: 3}
            seed: {type: integer, minimum: 0, description: "turbulence seed"}
        reference_start_m: {type: array, items: {type: number, minimum: -100000, maximum: 100000}, minItems: 3, maxItems: 3, description: "the track's start (m, inertial)"}
        reference_velocity_m_s: {type: array, items: {type: number, minimum: -100, maximum: 100}, minItems: 3, maxItems: 3, description: "the track's velocity (m/s, inertial)"}
        bounds:
          type: array
          description: "divergence bounds: |position error| m, |v| m/s, |omega| rad/s, |q| m kg1/2"
          items: {type: number, exclusiveMinimum: 0}
          minItems: 4
          maxItems: 4
        on_divergence: {enum: [truncate, fail], description: "a diverging run is cut and flagged, or fails the job"}
        outside_table: {enum: [refuse, flag], description: "a case commanded (or started above) outside its aerodynamic table's speeds: refused at setup, or run flagged (pipeline/sim/table_range.py; default: see pipeline/options.py)"}
        max_outside_fraction: {type: number, minimum: 0, maximum: 1, description: "a run with more of its samples outside the table's V, alpha, beta range is flagged (1; default: see pipeline/options.py)"}
        lqr:
          type: object
          additionalProperties: false
          description: "LQR weights by Bryson's rule: the largest acceptable excursions"
          properties:
            position_m: {type: number, exclusiveMinimum: 0}
            angle_rad: {type: number, exclusiveMinimum: 0}
            modal: {type: number, exclusiveMinimum: 0, description: "m kg1/2"}
            velocity_m_s: {type: number, exclusiveMinimum: 0}
            rate_rad_s: {type: number, exclusiveMinimum: 0}
            modal_rate: {type: number, exclusiveMinimum: 0, description: "m kg1/2 s-1"}
            thrust_N: {type: number, exclusiveMinimum: 0}
            clip: {type: number, exclusiveMinimum: 0, description: "errors beyond clip x the excursions are clipped (1)"}
            clip_mode: {enum: [vector, channel], description: "vector: the error vector scaled back as a whole (every gain cut with it); channel: each translational and modal error saturated at its own clip, attitude and angular-rate errors never limited"}
            schedule_m_s: {type: array, items: {type: number, minimum: 0, maximum: 100}, description: "gain-schedule design speeds (m/s); empty: one design at the reference speed, or with guidance pipeline.options.DEFAULT_SCHEDULE_M_S and the reference speed (default: see pipeline/options.py)"}
            modes_about: {enum: [undeformed, trim], description: "regulate the modes about the undeformed shape (q = 0; the thrust also holds the static deflection) or about the trim's static deflection"}
            integral_time_s: {type: number, minimum: 0, description: "integral action on the position error, weighted as a position error held this long (s); 0: off"}
            trim: {enum: [equilibrium, drag], description: "the design point: equilibrium (every force and moment balanced, the heaviness included) or drag (equal forward thrust balancing the drag alone)"}
            integral_clip: {type: [number, "null"], exclusiveMinimum: 0, description: "the integral's clip in units of position_m x integral_time_s (1; null: clip)"}
            design_model: {enum: [full, residualized], description: "full: rigid body and modes designed together; residualized: the rigid loops on the modes' quasi-static residualisation, the modes' gains zero (two time scales; docs/simulation.md)"}
            thrust_bias: {type: number, minimum: 0, exclusiveMaximum: 1, description: "thruster biasing: every propeller carries a null-space thrust, the largest at this fraction of f_max (1); 0: none"}
            vectoring_horizon_s: {type: number, exclusiveMinimum: 0, description: "with a bias and a vectoring rate limit: the thrust square to the bias weighted by the fraction of f_max the propeller turns through in this time (s)"}
        mpc:
          type: object
          additionalProperties: false
          description: "the constrained MPC (controller: mpc; pipeline/sim/mpc.py, docs/simulation.md): on the LQR's linearised plant and weights (lqr)"
          properties:
            horizon: {type: integer, minimum: 1, maximum: 200, description: "prediction steps; the discrete Riccati matrix is the terminal cost"}
            sample_s: {type: number, exclusiveMinimum: 0, maximum: 10, description: "the MPC's sample time (s), a whole number of Ts_s; the command is held in between"}
            mount_displacement_m: {type: [number, "null"], exclusiveMinimum: 0, description: "Bryson's excursion of the modal deformation at each mount (m); null: no such term"}
            max_iterations: {type: integer, minimum: 1, maximum: 100000, description: "the solver's iteration budget per solve"}
            tolerance_N: {type: number, exclusiveMinimum: 0, description: "the solver stops when no thrust component of the plan moved more than this (N)"}
            prediction_lag: {type: boolean, description: "the actuators' thrust lag in the prediction (true) or left to the loop as unmodelled actuator dynamics (false: the residualised law's choice, docs/simulation.md)"}
            blocks: {type: array, items: {type: integer, minimum: 1, maximum: 1000}, maxItems: 100, description: "move blocking: MPC samples each move of the plan is held for (their count replaces horizon, their sum is the predicted horizon); empty: horizon moves of one sample"}
        actuators:
          type: object
          additionalProperties: false
          description: "the propellers' actuators, overriding the vehicle's (manifest vehicle.thrust_limits.mu_rate_max_deg_s, thrust_time_constant_s; instantaneous when neither says, as the paper assumes)"
          properties:
            mu_rate_max_deg_s: {type: number, exclusiveMinimum: 0, maximum: 3600, description: "largest vectoring-angle rate (deg/s)"}
            thrust_time_constant_s: {type: number, minimum: 0, maximum: 100, description: "first-order lag of the thrust magnitude (s; 0 instantaneous)"}
        structural_filter:
          type: object
          additionalProperties: false
          description: "structural filters on the measured rates the computed-torque law feeds back (docs/simulation.md, Structural filtering): a notch per elastic mode at its fitted frequency, an optional low-pass roll-off"
          properties:
            notch: {type: boolean, description: "one notch per elastic mode at its fitted frequency"}
            notch_q: {type: number, exclusiveMinimum: 0, maximum: 100, description: "the notches' quality factor f / bandwidth"}
            rolloff_hz: {type: [number, "null"], exclusiveMinimum: 0, description: "a second-order Butterworth low-pass at this frequency (Hz); null: none"}
            separation: {type: [number, "null"], minimum: 1, description: "the frequency-separation rule: every rigid-body rate gain K_D capped at the first free-free elastic angular frequency over this factor; null: the gains as configured"}
        aeroelastic:
          type: object
          additionalProperties: false
          description: "the quasi-steady aeroelastic coupling (docs/analysis.md, Aeroelastic coupling, divergence and flutter): the slender-body strip model's generalised aerodynamic forces of the deformation added to the plant's truth; off is today's plant (default: see pipeline/options.py)"
          properties:
            coupling: {type: boolean, description: "add the deformation's aerodynamic loads (stiffness, damping, rigid-body reaction) to the plant"}
        truth:
          type: object
          additionalProperties: false
          description: "the plant's truth departing from the model the controller was designed on (robustness): the controller keeps the nominal model, the plant gets these"
          properties:
            mass_scale: {type: number, minimum: 0.1, maximum: 10, description: "the rigid-body inertia (mass and moments, CG kept) times this; weight and buoyancy unchanged (1)"}
            added_mass_scale: {type: number, minimum: 0, maximum: 10, description: "the added mass times this (1)"}
            aero_scale: {type: number, minimum: 0, maximum: 10, description: "every aerodynamic coefficient times this (1)"}
            side_force_N: {type: number, minimum: -100000, maximum: 100000, description: "a steady force along body y the controller knows nothing of (N)"}
        guidance:
          type: object
          additionalProperties: false
          description: "guidance: none (the paper's reference) or line_of_sight (a feasible virtual vehicle from the initial state onto the track, pipeline/sim/guidance.py)"
          properties:
            type: {enum: [none, line_of_sight]}
            lookahead_m: {type: number, exclusiveMinimum: 0}
            along_track_gain_1_s: {type: number, exclusiveMinimum: 0}
            speed_gain_1_s: {type: number, exclusiveMinimum: 0}
            speed_margin_m_s: {type: number, minimum: 0}
            heading_bandwidth_rad_s: {type: number, exclusiveMinimum: 0}
            yaw_rate_max_rad_s: {type: number, exclusiveMinimum: 0}
            authority: {type: number, exclusiveMinimum: 0, maximum: 1, description: "fraction of the propellers' surge and yaw acceleration the guidance may use"}
            heading_gate_deg: {type: number, exclusiveMinimum: 0, maximum: 180, description: "speed demand fades to zero as the heading error reaches this (turn, then go)"}
  recordings:
    description: >
      Rerun recordings, one per case (data/processed/<dataset>/recordings/<case>.rrd;
      docs/recordings.md)
    type: object
    additionalProperties: false
    properties:
      exaggeration:
        description: factor on the elastic displacements drawn in 3-D (1); colours and plots are true values
        type: number
        exclusiveMinimum: 0
      mesh_rate_hz:
        description: rate of the 3-D scene (hull mesh, elastic axis, thrust arrows), Hz
        type: number
        exclusiveMinimum: 0
      max_vertices:
        description: hull-mesh vertices kept from the surface nodes (farthest-point sampling)
        type: integer
        minimum: 20
        maximum: 20000
      arrow_m_per_N:
        description: drawn thrust-arrow length per newton, m/N
        type: number
        exclusiveMinimum: 0
      trajectory_rate_hz:
        description: sample rate of the static trajectory polylines, Hz
        type: number
        exclusiveMinimum: 0
      series_rate_hz:
        description: >
          bins per second of the time series' min-max decimation (each bin keeps every
          series' smallest and largest sample, in order; the body pose then goes at
          mesh_rate_hz), Hz; null: every simulation sample (the full-rate file)
        type: [number, "null"]
        exclusiveMinimum: 0
      quantize:
        description: >
          round drawn vertex positions to a power-of-two grid of at most the hull length /
          2048 and the time series to 2^-16 of each series' largest magnitude (smaller
          files); false: as computed
        type: boolean
      comparison:
        description: >
          the cases of the comparison recording (recordings/comparison.rrd), side by side
          in this order; each one of the dataset's cases (run_cases); empty: none written
        type: array
        uniqueItems: true
        items: {type: string}
  sim_output:
    description: >
      how the sim stage stores a run (data/processed/<dataset>/sim/<case>.nc;
      docs/simulation.md, "What a run writes")
    type: object
    additionalProperties: false
    properties:
      precision:
        description: "single: histories but the tracked positions as IEEE single at the full rate, their mantissas rounded to significant_bits (metrics computed in double first); double: as computed"
        enum: [single, double]
      complevel:
        description: zlib level of the HDF5 chunks (0 stores uncompressed)
        type: integer
        minimum: 0
        maximum: 9
      significant_bits:
        description: mantissa bits kept of the single histories (netCDF BitRound; 23 keeps every bit of single)
        type: integer
        minimum: 1
        maximum: 23
  run_cases:
    description: >
      names of the cases (keys of cases) to run; absent: every case. Typically set per
      dataset under dataset_overrides (the merge cannot remove a case from cases)
    type: array
    uniqueItems: true
    items: {type: string, pattern: "^[A-Za-z0-9_]+$"}
  sweeps:
    description: >
      sweeps over case parameters (docs/sweeps.md, pipeline/sweeps.py): one Snakemake job per
      chunk of cases (batched simulation), gathered into
      data/processed/<dataset>/sweeps/<sweep>/metrics.parquet and summary.png
    type: object
    propertyNames: {pattern: "^[A-Za-z0-9_]+$"}
    additionalProperties:
      type: object
      additionalProperties: false
      required: [bases, parameters]
      properties:
        enabled: {type: boolean, description: "part of the default run (default: see pipeline/options.py)"}
        bases:
          description: base cases (names in cases); every parameter point runs each, the first is the reference of the ratios
          type: array
          minItems: 1
          uniqueItems: true
          items: {type: string, pattern: "^[A-Za-z0-9_]+$"}
        overrides: {type: object, description: "case options applied to every base (e.g. duration_s, wind)"}
        sampling: {enum: [grid, random], description: "grid (the cartesian product) or random (default: see pipeline/options.py)"}
        samples: {type: integer, minimum: 1, maximum: 1000000, description: "random: number of points"}
        seed: {type: integer, minimum: 0, description: "random: numpy default_rng seed"}
        parameters:
          description: >
            dotted case-option paths (wind.amplitude_m_s, wind.azimuth_deg, wind.length_m,
            wind.sigma_m_s, wind.seed, heaviness_N, zeta, thrust_model, lqr.position_m, ...)
            or KP_scale / KD_scale / gain_scale; grid: a list of values; random: a list
            (choice), {uniform: [lo, hi]} or {integers: [lo, hi]}
          type: object
          minProperties: 1
          additionalProperties:
            oneOf:
              - {type: array, minItems: 1}
              - type: object
                additionalProperties: false
                properties:
                  uniform: {type: array, items: {type: number}, minItems: 2, maxItems: 2}
                  integers: {type: array, items: {type: integer}, minItems: 2, maxItems: 2}
                minProperties: 1
                maxProperties: 1
        chunk_size: {type: integer, minimum: 1, maximum: 100000, description: "cases per job (default: see pipeline/options.py)"}
        datasets:
          description: "datasets the sweep runs on (default: see pipeline/options.py)"
          type: array
          items: {type: string, pattern: "^[A-Za-z0-9_.-]+$"}
        summary:
          type: object
          additionalProperties: false
          properties:
            x: {type: string, description: "parameter on the summary figure's x axis (default: see pipeline/options.py)"}
            hue: {type: string, description: "a parameter drawn as one line per value (with panels)"}
            title: {type: string, description: "added to the figure's title"}
            panels:
              description: >
                a parameter study's panels instead of the three standard ones (docs/sweeps.md): each a
                metric of one base ({metric, base}), the ratio of a metric of two bases at the
                same point ({metric, ratio: [numerator base, denominator base]}), or a metric of
                every base ({metric})
              type: array
              minItems: 1
              items:
                type: object
                additionalProperties: false
                required: [metric]
                properties:
                  metric: {type: string}
                  base: {type: string}
                  ratio: {type: array, items: {type: string}, minItems: 2, maxItems: 2}
  claims:
    description: >
      How the paper's claims are judged (docs/simulation.md, section Claims;
      pipeline/claims.py): the chaos probe of the claim cases and the ensembles of
      perturbed starts that judge the chaotic ones (metrics/ensembles.parquet)
      (default: see pipeline/options.py).
    type: object
    additionalProperties: false
    properties:
      ensemble_size:
        description: perturbed starts per chaotic claim case (1); 0 runs no ensemble
        type: integer
        minimum: 0
        maximum: 10000
      offset_m:
        description: each start's position moved by exactly this, in a random direction (m)
        type: number
        minimum: 0
        maximum: 100
      rotation_rad:
        description: each start's Euler angles moved by exactly this, in a random direction (rad)
        type: number
        minimum: 0
        maximum: 0.5
      seed:
        description: numpy default_rng seed of the probe's and the ensembles' directions (1)
        type: integer
        minimum: 0
      probe_m:
        description: the chaos probe moves the start by this in position (m), and by a thousandth of it
        type: number
        exclusiveMinimum: 0
        maximum: 1
      probe_rad:
        description: the chaos probe moves the Euler angles by this (rad), and by a thousandth of it
        type: number
        exclusiveMinimum: 0
        maximum: 0.1
      chaos_threshold:
        description: >
          a case is chaotic when the probe moves one of its metrics by more than this
          fraction of the metric (or of its floor: 0.1 m, 0.01 rad, 1 mm) (1)
        type: number
        exclusiveMinimum: 0
        maximum: 1
      holds_fraction:
        description: an ensemble claim holds when it holds for at least this fraction of the starts whose precondition holds (1)
        type: number
        exclusiveMinimum: 0.5
        maximum: 1
      min_testable_fraction:
        description: an ensemble claim is not testable when its precondition holds for a smaller fraction of the starts (1)
        type: number
        exclusiveMinimum: 0
        maximum: 1
  roa:
    description: >
      The region of attraction (docs/roa.md, pipeline/roa.py): seeded starts drawn over a
      box by a Latin hypercube, each run through the batch, tracked or not
      (metrics/roa.parquet, figures/roa.png; the tracked fraction per case in
      metrics.parquet) (default: see pipeline/options.py, RoaOptions).
    type: object
    additionalProperties: false
    properties:
      enabled:
        description: part of the default run
        type: boolean
      cases:
        description: >
          the cases to evaluate, among those the dataset runs (absent: every one with a
          closed-loop controller)
        type: array
        uniqueItems: true
        items: {type: string, pattern: "^[A-Za-z0-9_]+$"}
      n_starts:
        description: seeded starts per case (1)
        type: integer
        minimum: 1
        maximum: 100000
      n_starts_by_case:
        description: starts of the cases named here, instead of n_starts (1)
        type: object
        propertyNames: {pattern: "^[A-Za-z0-9_]+$"}
        additionalProperties: {type: integer, minimum: 1, maximum: 100000}
      duration_s_by_case:
        description: the run of each start of the cases named here, instead of duration_s (s)
        type: object
        propertyNames: {pattern: "^[A-Za-z0-9_]+$"}
        additionalProperties: {type: number, exclusiveMinimum: 0, maximum: 100000}
      seed:
        description: seed of the Latin hypercube (scipy.stats.qmc.LatinHypercube) (1)
        type: integer
        minimum: 0
      box:
        description: the range [lo, hi] of each perturbation of a start (lo = hi fixes it)
        type: object
        additionalProperties: false
        properties:
          heading_deg:
            description: heading offset added to the start's yaw (deg)
            type: array
            minItems: 2
            maxItems: 2
            items: {type: number, minimum: -180, maximum: 180}
          lateral_m:
            description: cross-track offset, horizontal, starboard of the track positive (m)
            type: array
            minItems: 2
            maxItems: 2
            items: {type: number, minimum: -1000, maximum: 1000}
          vertical_m:
            description: vertical offset, down positive (m)
            type: array
            minItems: 2
            maxItems: 2
            items: {type: number, minimum: -1000, maximum: 1000}
          sideslip_deg:
            description: initial sideslip, a start on the track only (deg)
            type: array
            minItems: 2
            maxItems: 2
            items: {type: number, minimum: -90, maximum: 90}
          speed_error_m_s:
            description: initial speed error, a start on the track only (m/s)
            type: array
            minItems: 2
            maxItems: 2
            items: {type: number, minimum: -50, maximum: 50}
      duration_s:
        description: each start's run, instead of the case's own duration (s)
        type: number
        exclusiveMinimum: 0
        maximum: 100000
      last_s:
        description: >
          the window at the end of a run of the RMS position error that decides tracked (s);
          the loop accumulates the last 100 s only
        type: number
        exclusiveMinimum: 0
      threshold_m:
        description: a start is tracked when its run completes with that RMS below this (m)
        type: number
        exclusiveMinimum: 0
  analysis:
    description: >
      The linear closed-loop analysis (docs/analysis.md, pipeline/analysis/): every case
      linearised about its operating point at each speed, eigenvalues, margins at the plant
      input, singular-value responses, the allocation's conditioning, and the prediction
      against the nonlinear run (default: see pipeline/options.py, AnalysisOptions).
    type: object
    additionalProperties: false
    properties:
      speeds_m_s:
        description: airspeeds of the analysis (m/s); each case's own speed is added
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: number, exclusiveMinimum: 0, maximum: 60}
      lqr:
        description: >
          an unguided LQR at each speed: redesign (designed there: what the design achieves)
          or as_configured (its configured gains and trims; a guided case always keeps its
          gain schedule, interpolated at the speed)
        enum: [redesign, as_configured]
      neutral_growth_1_s:
        description: a growth rate within this of zero (1/s) is neutral, neither stable nor unstable
        type: number
        exclusiveMinimum: 0
        maximum: 1
      fd_step:
        description: central-difference step, relative to max(1, |value|) (1)
        type: number
        exclusiveMinimum: 0
        maximum: 0.01
      frequencies:
        description: points of the stored frequency grid (log-spaced, f_min_hz to Nyquist)
        type: integer
        minimum: 10
        maximum: 5000
      f_min_hz:
        description: lowest frequency of the responses (Hz)
        type: number
        exclusiveMinimum: 0
        maximum: 1
      saturation_threshold:
        description: >
          predictions: a nonlinear run with some propeller at a limit in more than this
          fraction of its samples is outside the linear model (1)
        type: number
        minimum: 0
        maximum: 1
      aeroelastic_mach_max:
        description: >
          the divergence and flutter search (analysis/aeroelastic.parquet) up to the dynamic
          pressure of this Mach number at the dataset's temperature: the incompressible
          quasi-steady strip model's limit (1)
        type: number
        exclusiveMinimum: 0
        maximum: 0.8
      aeroelastic_nonlinear_check:
        description: >
          fly each linearised loop's predicted divergence or flutter speed just below and just
          above it (5 %) with the coupling on: does the run's growth change sign?
        type: boolean
      key_cases:
        description: cases the Campbell and singular-value figures show (those configured)
        type: array
        items: {type: string, pattern: "^[A-Za-z0-9_]+$"}
  dataset_overrides:
    description: per-dataset configuration merged over the above, keyed by dataset name
    type: object
    additionalProperties:
      type: object
