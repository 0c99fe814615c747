# The short test run of the workflow (the Snakemake workflow catalogue's .test/ convention),
# merged over config.yaml (nested mappings merged, anything else replaced):
#
#     .venv/bin/snakemake --cores 2 --configfile .test/config.yaml
#
# - every case and sweep shortened to 4 s of simulated time; each dataset runs a few of its
#   cases (dataset_overrides.<dataset>.run_cases: the open loop, the PD laws, the LQR, the
#   guided LQR from rest), so every rule still runs, and every figure, claim and key
#   analysis case has its cases;
# - unstable_observer: a case that fails numerically (an observer whose explicit update is
#   unstable): the workflow must still complete, with that case flagged;
# - the region of attraction shortened the same way (2 starts of 4 s per case);
# - long: a 160 s case in skyship_b (100 RK4 steps per sample: a few seconds of compiled
#   loop), in the middle of which the tests kill the whole workflow and resume it;
# - tiny: a sweep of 2 bases x 2 gust amplitudes (4 cases of 5 s) in two chunks (3 + 1),
#   which the SLURM test runs again.
#
# The test suite runs it once per session on a copy of the repository (tests/workflow_run.py;
# tests/test_workflow.py plans it with `snakemake -n`). A case or sweep added to config.yaml
# needs its entry here (tests/test_workflow.py says which is missing).
cases:
  open_loop_low: {duration_s: 4.0}
  open_loop_high: {duration_s: 4.0}
  ttc: {duration_s: 4.0}
  ttc_rigid: {duration_s: 4.0}
  sec: {duration_s: 4.0}
  sec_pitch: {duration_s: 4.0}
  sec_no_elastic_gains: {duration_s: 4.0}
  sec_undeformed_allocation: {duration_s: 4.0}
  sec_no_observer: {duration_s: 4.0}
  sec_prioritized: {duration_s: 4.0}
  sec_prioritized_rest: {duration_s: 4.0}
  sec_constrained: {duration_s: 4.0}
  sec_constrained_rest: {duration_s: 4.0}
  sec_constrained_eso: {duration_s: 4.0}
  ttc_rest: {duration_s: 4.0}
  sec_rest: {duration_s: 4.0}
  sec_lqr: {duration_s: 4.0}
  ttc_filtered: {duration_s: 4.0}
  sec_lqr_actuators: {duration_s: 4.0}
  sec_lqr_undeformed: {duration_s: 4.0}
  sec_lqr_rest: {duration_s: 4.0}
  sec_lqr_unguided_rest: {duration_s: 4.0}
  sec_mpc: {duration_s: 4.0}
  sec_mpc_rest: {duration_s: 4.0}
  sec_robust: {duration_s: 4.0}
  sec_robust_rest: {duration_s: 4.0}
  sec_robust_heavy: {duration_s: 4.0}
  sec_robust_light: {duration_s: 4.0}
  sec_robust_aero_high: {duration_s: 4.0}
  sec_robust_aero_low: {duration_s: 4.0}
  unstable_observer: {controller: sec, observer_gain: 1000.0, duration_s: 4.0}
  long: {controller: open_loop, initial_speed_m_s: 9.0, duration_s: 160.0, substeps: 100}
sweeps:
  robustness:
    overrides: {duration_s: 4.0}
  servo_elastic:
    overrides: {duration_s: 4.0}
  robustness_mc:
    overrides: {duration_s: 4.0}
  tiny:
    bases: [ttc, sec_lqr]
    overrides:
      duration_s: 5.0
      wind: {type: gust, start_s: 1.0, length_m: 10.0}
    parameters:
      wind.amplitude_m_s: [0.5, 2.0]
    chunk_size: 3
    datasets: [reference]
roa:
  duration_s: 4.0
  n_starts: 2
  n_starts_by_case: {sec_lqr: 2, sec_robust: 2, sec_robust_rest: 2, sec_mpc: 2,
                     sec_mpc_rest: 2}
  duration_s_by_case: {sec_robust_rest: 4.0, sec_mpc_rest: 4.0}
dataset_overrides:
  reference:
    run_cases: [open_loop_low, ttc, sec, sec_lqr, sec_lqr_rest, unstable_observer]
    recordings: {comparison: [ttc, sec, sec_lqr]}  # the laws among its short cases
  skyship_b:
    run_cases: [ttc, sec_lqr, long]
    recordings: {comparison: [ttc, sec_lqr]}  # the two of its short cases that are laws
  lowalt_a:
    run_cases: [ttc, sec_lqr]
    recordings: {comparison: [ttc, sec_lqr]}
    # its own region-of-attraction override (8 starts of sec_lqr) shortened the same way
    roa: {duration_s: 4.0, n_starts: 2, n_starts_by_case: {sec_lqr: 2, sec_robust: 2},
          duration_s_by_case: {sec_robust_rest: 4.0}}
