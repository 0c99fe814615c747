# The manifest of a user's own FSI dataset (docs/dataset_format.md): copy this folder to
# data/raw/<your_name>/, replace the exports with yours and edit the entries below.
# Every position is in the body frame (x forward, y starboard, z down, origin at the
# centre of volume); every unit is in the key's name. Written by
# scripts/make_example_dataset.py (docs/example_dataset/README.md).
schema_version: 1
name: skylark
description: 'Example of a user''s own dataset (docs/example_dataset/README.md): a 30 m x 7.5 m airship
  at 1000 m, 18 FSI runs on a grid, six exported modes.'
frame: 'body: x forward, y starboard, z down; origin at the centre of volume'
# rigid-body data about the body origin (mass, CG, inertia, added mass)
vehicle:
  length_m: 30.0
  max_diameter_m: 7.5
  volume_m3: 883.573
  mass_kg: 982.268
  cg_m: [0.0, 0.0, 1.5]
  inertia_kg_m2: {Ixx: 12206.9, Iyy: 47090.5, Izz: 43653.9, Ixz: 2617.6, Ixy: 0.0, Iyz: 0.0}
  added_mass: {m11: 80.1, m22: 844.5, m33: 844.5, m44: 0.0, m55: 27073.6, m66: 27073.6}
  propellers:
  - name: T1
    position_m: [10.0, 4.8, 0.0]
  - name: T2
    position_m: [-2.0, 5.2, 0.0]
  - name: T3
    position_m: [-9.0, 4.6, 0.0]
  - name: T4
    position_m: [10.0, -4.8, 0.0]
  - name: T5
    position_m: [-2.0, -5.2, 0.0]
  - name: T6
    position_m: [-9.0, -4.6, 0.0]
  thrust_limits: {f_min_N: 0.0, f_max_N: 150.0, mu_min_deg: -180.0, mu_max_deg: 180.0}
  envelope: {youngs_modulus_Pa: 3100000000.0, poisson_ratio: 0.42, areal_density_kg_m2: 0.2, pressure_differential_Pa: 300.0}
# the operating point: density and gravity are required
atmosphere: {altitude_m: 1000.0, temperature_K: 281.65, density_kg_m3: 1.1117, gravity_m_s2: 9.80665}
# Fluent: one report file per flight condition (V, alpha, beta)
aero:
  reference:
    area_m2: 92.0792
    length_m: 9.5958
    moment_center_m: [0.0, 0.0, 0.0]
  # canonical coefficient -> the report file's column (and a sign)
  coefficients:
    cx: {column: cfx, scale: 1.0}
    cy: {column: cfy, scale: 1.0}
    cz: {column: cfz, scale: 1.0}
    cl: {column: cmx, scale: 1.0}
    cm: {column: cmy, scale: 1.0}
    cn: {column: cmz, scale: 1.0}
  time_step_s: 0.02
  # monitor_file: the deformation report of the same run (optional)
  conditions:
  - {id: v04_a-06_b+00, V_m_s: 4.0, alpha_deg: -6.0, beta_deg: 0.0, file: fluent/v04_a-06_b+00.out, monitor_file: monitors/v04_a-06_b+00.out}
  - {id: v04_a-06_b+08, V_m_s: 4.0, alpha_deg: -6.0, beta_deg: 8.0, file: fluent/v04_a-06_b+08.out, monitor_file: monitors/v04_a-06_b+08.out}
  - {id: v04_a+00_b+00, V_m_s: 4.0, alpha_deg: 0.0, beta_deg: 0.0, file: fluent/v04_a+00_b+00.out, monitor_file: monitors/v04_a+00_b+00.out}
  - {id: v04_a+00_b+08, V_m_s: 4.0, alpha_deg: 0.0, beta_deg: 8.0, file: fluent/v04_a+00_b+08.out, monitor_file: monitors/v04_a+00_b+08.out}
  - {id: v04_a+06_b+00, V_m_s: 4.0, alpha_deg: 6.0, beta_deg: 0.0, file: fluent/v04_a+06_b+00.out, monitor_file: monitors/v04_a+06_b+00.out}
  - {id: v04_a+06_b+08, V_m_s: 4.0, alpha_deg: 6.0, beta_deg: 8.0, file: fluent/v04_a+06_b+08.out, monitor_file: monitors/v04_a+06_b+08.out}
  - {id: v09_a-06_b+00, V_m_s: 9.0, alpha_deg: -6.0, beta_deg: 0.0, file: fluent/v09_a-06_b+00.out, monitor_file: monitors/v09_a-06_b+00.out}
  - {id: v09_a-06_b+08, V_m_s: 9.0, alpha_deg: -6.0, beta_deg: 8.0, file: fluent/v09_a-06_b+08.out, monitor_file: monitors/v09_a-06_b+08.out}
  - {id: v09_a+00_b+00, V_m_s: 9.0, alpha_deg: 0.0, beta_deg: 0.0, file: fluent/v09_a+00_b+00.out, monitor_file: monitors/v09_a+00_b+00.out}
  - {id: v09_a+00_b+08, V_m_s: 9.0, alpha_deg: 0.0, beta_deg: 8.0, file: fluent/v09_a+00_b+08.out, monitor_file: monitors/v09_a+00_b+08.out}
  - {id: v09_a+06_b+00, V_m_s: 9.0, alpha_deg: 6.0, beta_deg: 0.0, file: fluent/v09_a+06_b+00.out, monitor_file: monitors/v09_a+06_b+00.out}
  - {id: v09_a+06_b+08, V_m_s: 9.0, alpha_deg: 6.0, beta_deg: 8.0, file: fluent/v09_a+06_b+08.out, monitor_file: monitors/v09_a+06_b+08.out}
  - {id: v16_a-06_b+00, V_m_s: 16.0, alpha_deg: -6.0, beta_deg: 0.0, file: fluent/v16_a-06_b+00.out, monitor_file: monitors/v16_a-06_b+00.out}
  - {id: v16_a-06_b+08, V_m_s: 16.0, alpha_deg: -6.0, beta_deg: 8.0, file: fluent/v16_a-06_b+08.out, monitor_file: monitors/v16_a-06_b+08.out}
  - {id: v16_a+00_b+00, V_m_s: 16.0, alpha_deg: 0.0, beta_deg: 0.0, file: fluent/v16_a+00_b+00.out, monitor_file: monitors/v16_a+00_b+00.out}
  - {id: v16_a+00_b+08, V_m_s: 16.0, alpha_deg: 0.0, beta_deg: 8.0, file: fluent/v16_a+00_b+08.out, monitor_file: monitors/v16_a+00_b+08.out}
  - {id: v16_a+06_b+00, V_m_s: 16.0, alpha_deg: 6.0, beta_deg: 0.0, file: fluent/v16_a+06_b+00.out, monitor_file: monitors/v16_a+06_b+00.out}
  - {id: v16_a+06_b+08, V_m_s: 16.0, alpha_deg: 6.0, beta_deg: 8.0, file: fluent/v16_a+06_b+08.out, monitor_file: monitors/v16_a+06_b+08.out}
# points whose deformation magnitude the monitor files report
monitors:
- name: nose
  column: disp-nose
  position_m: [14.25, 0.0, 0.0]
- name: tail
  column: disp-tail
  position_m: [-15.75, 0.0, 0.0]
- name: top
  column: disp-top
  position_m: [2.25, 0.0, -3.75]
# Mechanical modal analysis: tables of every mode, shapes of some
structure:
  # model coordinates -> body frame (identity: the model is in the body frame)
  to_body:
    rotation:
    - [1.0, 0.0, 0.0]
    - [0.0, 1.0, 0.0]
    - [0.0, 0.0, 1.0]
    origin_m: [0.0, 0.0, 0.0]
  frequencies_file: mechanical/frequencies.txt
  participation_file: mechanical/participation.txt
  # the SOLVER's unit system (the export headers say mm: display units)
  units: {length: m, mass: kg}
  # the mass distribution of the FE model (fit stage)
  mass_model:
    envelope_areal_density_kg_m2: 0.2
    gas_density_kg_m3: 0.154136
    internal_structure_density_kg_m3: 0.262466
    concentrated_masses:
    - name: gondola
      mass_kg: 310.19
      position_m: [1.7766, 0.0, 4.75]
      attach_x_m: 1.7766
    - name: T1
      mass_kg: 25.0
      position_m: [10.0, 4.8, 0.0]
      attach_x_m: 10.0
    - name: T2
      mass_kg: 25.0
      position_m: [-2.0, 5.2, 0.0]
      attach_x_m: -2.0
    - name: T3
      mass_kg: 25.0
      position_m: [-9.0, 4.6, 0.0]
      attach_x_m: -9.0
    - name: T4
      mass_kg: 25.0
      position_m: [10.0, -4.8, 0.0]
      attach_x_m: 10.0
    - name: T5
      mass_kg: 25.0
      position_m: [-2.0, -5.2, 0.0]
      attach_x_m: -2.0
    - name: T6
      mass_kg: 25.0
      position_m: [-9.0, -4.6, 0.0]
      attach_x_m: -9.0
    - name: fin_top
      mass_kg: 10.0
      position_m: [-11.8333, 0.0, -3.402]
      attach_x_m: -11.8333
    - name: fin_bottom
      mass_kg: 10.0
      position_m: [-11.8333, 0.0, 3.402]
      attach_x_m: -11.8333
    - name: fin_port
      mass_kg: 10.0
      position_m: [-11.8333, -3.402, 0.0]
      attach_x_m: -11.8333
    - name: fin_starboard
      mass_kg: 10.0
      position_m: [-11.8333, 3.402, 0.0]
      attach_x_m: -11.8333
  # the exported shapes: one Directional Deformation export per direction
  modes:
  - mode: 1
    label: 1st bending, lateral (aft body, 1st cantilever mode)
    kind: bending
    order: 1
    direction: y
    files: {x: mechanical/mode_01_x.txt, y: mechanical/mode_01_y.txt, z: mechanical/mode_01_z.txt}
  - mode: 2
    label: 1st bending, vertical (aft body, 1st cantilever mode)
    kind: bending
    order: 1
    direction: z
    files: {x: mechanical/mode_02_x.txt, y: mechanical/mode_02_y.txt, z: mechanical/mode_02_z.txt}
  - mode: 3
    label: 2nd bending, lateral (fore body, 1st cantilever mode)
    kind: bending
    order: 2
    direction: y
    files: {x: mechanical/mode_03_x.txt, y: mechanical/mode_03_y.txt, z: mechanical/mode_03_z.txt}
  - mode: 4
    label: 2nd bending, vertical (fore body, 1st cantilever mode)
    kind: bending
    order: 2
    direction: z
    files: {x: mechanical/mode_04_x.txt, y: mechanical/mode_04_y.txt, z: mechanical/mode_04_z.txt}
  - mode: 5
    label: 1st torsion (aft body)
    kind: torsion
    order: 1
    direction: x
    files: {x: mechanical/mode_05_x.txt, y: mechanical/mode_05_y.txt, z: mechanical/mode_05_z.txt}
  - mode: 6
    label: 3rd bending, lateral (aft body, 2nd cantilever mode)
    kind: bending
    order: 3
    direction: y
    files: {x: mechanical/mode_06_x.txt, y: mechanical/mode_06_y.txt, z: mechanical/mode_06_z.txt}
