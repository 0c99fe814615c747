$schema: "https://json-schema.org/draft/2020-12/schema"
title: FSI dataset manifest
description: >
  Index of one FSI dataset folder (data/raw/<dataset>/manifest.yaml). Paths are
  relative to the folder and must stay inside it. Units are in the key names.
type: object
additionalProperties: false
required: [schema_version, name, vehicle, atmosphere, aero, structure]
$defs:
  vec3:
    type: array
    items: {type: number}
    minItems: 3
    maxItems: 3
  relpath:
    type: string
    minLength: 1
    description: path relative to the dataset folder
  positive: {type: number, exclusiveMinimum: 0}
  coef:
    type: object
    additionalProperties: false
    required: [column]
    properties:
      column: {type: string, description: column name in the report files}
      scale: {type: number, description: factor (e.g. -1 to flip an axis) applied at ingest}
properties:
  schema_version: {const: 1}
  name: {type: string, pattern: "^[A-Za-z0-9_.-]+$"}
  description: {type: string}
  frame: {type: string}
  generator:
    type: object
    description: what produced the files (free-form provenance)
  vehicle:
    type: object
    additionalProperties: false
    required: [length_m, max_diameter_m, volume_m3, mass_kg, cg_m, inertia_kg_m2, added_mass,
               propellers, thrust_limits]
    properties:
      length_m: {$ref: "#/$defs/positive"}
      max_diameter_m: {$ref: "#/$defs/positive"}
      volume_m3: {$ref: "#/$defs/positive"}
      mass_kg: {$ref: "#/$defs/positive"}
      cg_m: {$ref: "#/$defs/vec3", description: "centre of gravity, body frame, m"}
      mass_properties_source:
        enum: [mass_model, independent]
        description: >
          where mass_kg, cg_m and inertia_kg_m2 come from: mass_model (default) they
          describe the structure of structure.mass_model, and the fit refuses them when
          they disagree with its nodal recomputation beyond its tolerance; independent
          (a published table, such as the paper's Table 1) the fit only compares them
          and reports every difference
      buoyancy_source:
        enum: [volume, weight]
        description: >
          how the buoyancy is set: volume (default) the air the hull displaces at the
          operating point, atmosphere.density_kg_m3 x gravity_m_s2 x volume_m3, so that
          weight minus buoyancy is the vehicle's heaviness (reported, and a case's
          heaviness_N overrides it); weight, equal to the weight (a vehicle statically
          trimmed by assumption, as the paper's; MODEL.md §1)
      inertia_kg_m2:
        type: object
        additionalProperties: false
        required: [Ixx, Iyy, Izz, Ixz, Ixy, Iyz]
        properties:
          Ixx: {$ref: "#/$defs/positive"}
          Iyy: {$ref: "#/$defs/positive"}
          Izz: {$ref: "#/$defs/positive"}
          Ixz: {type: number}
          Ixy: {type: number}
          Iyz: {type: number}
      added_mass:
        type: object
        additionalProperties: false
        required: [m11, m22, m33, m44, m55, m66]
        properties:
          m11: {type: number, minimum: 0}
          m22: {type: number, minimum: 0}
          m33: {type: number, minimum: 0}
          m44: {type: number, minimum: 0}
          m55: {type: number, minimum: 0}
          m66: {type: number, minimum: 0}
          m26: {type: number}
          m35: {type: number}
      propellers:
        type: array
        minItems: 1
        items:
          type: object
          additionalProperties: false
          required: [name, position_m]
          properties:
            name: {type: string}
            position_m: {$ref: "#/$defs/vec3", description: "mount, body frame, m (not converted by structure.to_body)"}
      thrust_limits:
        type: object
        additionalProperties: false
        required: [f_min_N, f_max_N, mu_min_deg, mu_max_deg]
        properties:
          f_min_N: {type: number, minimum: 0}
          f_max_N: {$ref: "#/$defs/positive"}
          mu_min_deg: {type: number, minimum: -180, maximum: 180}
          mu_max_deg: {type: number, minimum: -180, maximum: 180}
          mu_rate_max_deg_s:
            $ref: "#/$defs/positive"
            description: the vectoring angle's largest rate, deg/s (omitted - instantaneous, as the paper)
          thrust_time_constant_s:
            type: number
            minimum: 0
            description: the thrust magnitude's first-order lag, s (omitted or 0 - instantaneous)
      envelope:
        type: object
        additionalProperties: false
        properties:
          youngs_modulus_Pa: {$ref: "#/$defs/positive"}
          poisson_ratio: {type: number, minimum: 0, maximum: 0.5}
          areal_density_kg_m2: {$ref: "#/$defs/positive"}
          pressure_differential_Pa: {type: number, minimum: 0}
  atmosphere:
    type: object
    additionalProperties: false
    required: [density_kg_m3, gravity_m_s2]
    properties:
      altitude_m: {type: number, minimum: -500, maximum: 50000}
      temperature_K: {$ref: "#/$defs/positive"}
      density_kg_m3: {$ref: "#/$defs/positive"}
      gravity_m_s2: {$ref: "#/$defs/positive"}
  aero:
    type: object
    additionalProperties: false
    required: [reference, coefficients, conditions]
    properties:
      reference:
        type: object
        additionalProperties: false
        required: [area_m2, length_m]
        properties:
          area_m2: {$ref: "#/$defs/positive"}
          length_m: {$ref: "#/$defs/positive"}
          moment_center_m:
            $ref: "#/$defs/vec3"
            description: >
              the point the report files' moment coefficients are about, body frame, m
              (default the body origin); ingest moves them to the body origin
      coefficients:
        type: object
        additionalProperties: false
        required: [cx, cy, cz, cl, cm, cn]
        properties:
          cx: {$ref: "#/$defs/coef"}
          cy: {$ref: "#/$defs/coef"}
          cz: {$ref: "#/$defs/coef"}
          cl: {$ref: "#/$defs/coef"}
          cm: {$ref: "#/$defs/coef"}
          cn: {$ref: "#/$defs/coef"}
      time_step_s: {$ref: "#/$defs/positive"}
      conditions:
        type: array
        minItems: 1
        items:
          type: object
          additionalProperties: false
          required: [id, V_m_s, alpha_deg, beta_deg, file]
          properties:
            id: {type: string, pattern: "^[A-Za-z0-9_.+-]+$"}
            V_m_s: {type: number, exclusiveMinimum: 0, maximum: 200}
            alpha_deg: {type: number, minimum: -90, maximum: 90}
            beta_deg: {type: number, minimum: -90, maximum: 90}
            file: {$ref: "#/$defs/relpath"}
            monitor_file: {$ref: "#/$defs/relpath"}
  monitors:
    type: array
    items:
      type: object
      additionalProperties: false
      required: [name, column, position_m]
      properties:
        name: {type: string}
        column: {type: string}
        position_m: {$ref: "#/$defs/vec3", description: "monitor point, body frame, m (not converted)"}
  structure:
    type: object
    additionalProperties: false
    properties:
      to_body:
        type: object
        additionalProperties: false
        properties:
          rotation:
            type: array
            minItems: 3
            maxItems: 3
            items: {$ref: "#/$defs/vec3"}
          origin_m: {$ref: "#/$defs/vec3", description: "body coordinates of the model's origin, m"}
      frequencies_file: {$ref: "#/$defs/relpath"}
      participation_file: {$ref: "#/$defs/relpath"}
      participation_about:
        enum: [model_origin, body_origin]
        description: >
          the point the rotational participation factors ROTX, ROTY, ROTZ of
          participation_file are taken about (their axes are always the model's):
          model_origin (default, what MAPDL and Mechanical write: ingest moves them to
          the body origin with to_body.origin_m) or body_origin (already transferred:
          ingest only rotates them); the fit checks them against the nodal recomputation
      units:
        type: object
        additionalProperties: false
        description: >
          unit system of the modal solution: mode shapes are mass-normalised in
          this mass unit, participation factors are in mass^0.5 (translations)
          and mass^0.5 length (rotations), .rst coordinates are in this length
        properties:
          length: {enum: [m, mm, cm]}
          mass: {enum: [kg, t, g]}
      rst_file: {$ref: "#/$defs/relpath"}
      mass_model:
        type: object
        additionalProperties: false
        properties:
          envelope_areal_density_kg_m2: {type: number, minimum: 0}
          gas_density_kg_m3: {type: number, minimum: 0}
          internal_structure_density_kg_m3:
            type: number
            minimum: 0
            description: internal-structure mass per m^3 of hull volume, distributed like the gas
          gas_location:
            enum: [volume, envelope]
            description: >
              how the FE model carried the gas and the internal structure: volume (default)
              as section masses in the hull's volume moving with the axis, or envelope as
              non-structural mass spread uniformly over the envelope (a shell's mass per
              area), which gives them the rotary inertia of the envelope
          concentrated_masses:
            type: array
            items:
              type: object
              additionalProperties: false
              required: [name, mass_kg, position_m]
              properties:
                name: {type: string}
                mass_kg: {$ref: "#/$defs/positive"}
                position_m: {$ref: "#/$defs/vec3", description: "centre of mass, body frame, m (not converted)"}
                attach_x_m:
                  type: number
                  description: >
                    body x of the hull section the mass is rigidly attached to, m (default
                    position_m[0]); it moves with that section's translation and rotation
      modes:
        type: array
        items:
          type: object
          additionalProperties: false
          required: [mode, files]
          properties:
            mode: {type: integer, minimum: 1}
            label: {type: string}
            kind: {enum: [bending, torsion, axial, breathing, other]}
            order: {type: integer, minimum: 0}
            direction: {enum: [x, y, z, none]}
            files:
              type: object
              additionalProperties: false
              minProperties: 1
              properties:
                x: {$ref: "#/$defs/relpath"}
                y: {$ref: "#/$defs/relpath"}
                z: {$ref: "#/$defs/relpath"}
