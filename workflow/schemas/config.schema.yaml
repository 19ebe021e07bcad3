# JSON Schema of config/config.yaml (see config/README.md). Self-contained: no $ref to other files.
$schema: "https://json-schema.org/draft/2020-12/schema"
title: stickslip workflow configuration
description: Parameter sets, data location, amplifier range and report options of the pipeline.
type: object
additionalProperties: false
required: [parameter_sets, data, amplifier]

$defs:
  set_name:
    description: >-
      Name of a parameter set; used as a path component and a wildcard, so letters, digits,
      "_" and "-" only, starting with a letter or digit.
    type: string
    pattern: "^[A-Za-z0-9][A-Za-z0-9_-]*$"
  overrides:
    description: >-
      A parameter set as a mapping: `base` (a built-in set such as `nominal`) plus overrides of
      individual parameters, or all parameters of Table 1 without `base`. Units as in Table 1.
    type: object
    additionalProperties: false
    minProperties: 1
    properties:
      base: {type: string, minLength: 1, description: built-in parameter set to start from}
      J_u: {type: number, exclusiveMinimum: 0, description: "inertia of the upper disc [kg m^2/rad]"}
      k_m: {type: number, exclusiveMinimum: 0, description: "motor constant [N m/V]"}
      T_su: {type: number, minimum: 0, description: "static friction, upper disc [N m]"}
      dT_su: {type: number, description: "static friction asymmetry, upper disc [N m]"}
      b_u: {type: number, minimum: 0, description: "viscous friction, upper disc [N m s/rad]"}
      db_u: {type: number, description: "viscous friction asymmetry, upper disc [N m s/rad]"}
      k_theta: {type: number, exclusiveMinimum: 0, description: "torsional stiffness [N m/rad]"}
      J_A: {type: number, exclusiveMinimum: 0, description: "inertia of the lower disc [kg m^2/rad]"}
      T_sl: {type: number, minimum: 0, description: "static friction, lower disc [N m]"}
      T_cl: {type: number, minimum: 0, description: "Coulomb friction, lower disc [N m]"}
      omega_sl: {type: number, exclusiveMinimum: 0, description: "Stribeck velocity [rad/s]"}
      delta_sl: {type: number, exclusiveMinimum: 0, description: "Stribeck shape [-]"}
      b_l: {type: number, minimum: 0, description: "viscous friction, lower disc [N m s/rad]"}
      c_theta: {type: number, minimum: 0, description: "string damping [N m s/rad]"}
    anyOf:
      - required: [base]
      - required: [J_u, k_m, T_su, dT_su, b_u, db_u, k_theta, J_A, T_sl, T_cl, omega_sl,
                   delta_sl, b_l]

properties:
  parameter_sets:
    description: >-
      Parameter sets of the model, name -> spec; a spec is a built-in set name (`nominal`), the
      path of a YAML/JSON parameter file, or a mapping of overrides (see $defs/overrides).
    type: object
    minProperties: 1
    propertyNames: {$ref: "#/$defs/set_name"}
    additionalProperties:
      oneOf:
        - type: string
          minLength: 1
          description: built-in set name or parameter file path (.yaml, .yml, .json)
        - $ref: "#/$defs/overrides"

  data:
    type: object
    additionalProperties: false
    required: [raw]
    properties:
      raw:
        type: string
        minLength: 1
        description: directory of the raw measurement logs (one sub-directory per condition)
      on_invalid:
        type: string
        enum: [report, fail]
        default: report
        description: >-
          what an invalid condition folder does: `report` lists its problems in the report,
          deletes its earlier results and analyses the other conditions; `fail` stops the run

  loader:
    description: >-
      thresholds of the log loader's plausibility checks (stickslip.logs.LoaderSettings; the
      voltage range comes from `amplifier`)
    type: object
    additionalProperties: false
    default: {}
    properties:
      gap_factor: {type: number, exclusiveMinimum: 1, default: 5.0,
                   description: "a sampling interval above gap_factor x the median is a gap [-]"}
      min_duration_s: {type: number, minimum: 0, default: 1.0, description: "shortest run [s]"}
      min_samples: {type: integer, minimum: 2, default: 100, description: "fewest samples in a run"}
      u_c_tolerance: {type: number, exclusiveMinimum: 0, default: 0.02,
                      description: "largest difference final u - u_c of a steady_state run [V]"}
      final_fraction: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.1,
                       description: "end fraction of a run over which its final u is taken [-]"}
      omega_max_plausible: {type: number, exclusiveMinimum: 0, default: 100.0,
                            description: "largest plausible disc speed (degrees check) [rad/s]"}
      speed_window_s: {type: number, exclusiveMinimum: 0, default: 0.02,
                       description: "window of the speed estimate of the degrees check [s]"}
      check_degree_quantum: {type: boolean, default: true,
                             description: "flag increments that are whole multiples of a degree step"}

  amplifier:
    type: object
    additionalProperties: false
    required: [u_min, u_max]
    properties:
      u_min: {type: number, description: "lowest amplifier input voltage [V]"}
      u_max: {type: number, description: "highest amplifier input voltage [V]"}

  report:
    type: object
    additionalProperties: false
    default: {}
    properties:
      title:
        type: string
        minLength: 1
        default: Friction-induced limit cycling in a drill-string set-up
        description: title of reports/report.html
      friction_omega_max:
        type: number
        exclusiveMinimum: 0
        default: 4.0
        description: "friction models are drawn over [-friction_omega_max, friction_omega_max] [rad/s]"
