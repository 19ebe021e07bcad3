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

  raw:
    type: string
    minLength: 1
    description: >-
      directory of the raw measurement logs, overriding data.raw; meant for the command line,
      `snakemake --config raw=PATH`, to run the workflow on another data folder without editing
      a file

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
      max_file_mb:
        type: number
        exclusiveMinimum: 0
        default: 200.0
        description: >-
          largest file of a condition folder as read [MB, 10^6 bytes]: a .gz log decompressed
          (read only up to the limit), a plain log, runs.csv, condition.yaml; a larger file is
          rejected naming this key
      allow_external_links:
        type: boolean
        default: false
        description: >-
          accept files of a condition folder that are symbolic links resolving outside it (a
          git-annex or DataLad dataset); linking the whole condition folder is always accepted

  identification:
    description: options of the identification (stickslip.identify.IdentificationSettings)
    type: object
    additionalProperties: false
    default: {}
    properties:
      shared:
        type: array
        items: {enum: [J_u, k_theta, T_su, dT_su, b_u, db_u, J_A, T_sl, T_cl, omega_sl, delta_sl, b_l]}
        uniqueItems: true
        default: [J_u, k_theta, T_su, dT_su, b_u, db_u, J_A]
        description: parameters estimated jointly over all conditions (the rest per condition)
      equation_error: {enum: [weak_form, derivatives], default: weak_form,
                       description: "stage 1: weak form (default) or Savitzky-Golay derivatives"}
      window_s: {type: number, exclusiveMinimum: 0, default: 0.4,
                 description: "width of the weak-form test functions [s]"}
      stick_min_s: {type: number, exclusiveMinimum: 0, default: 0.1,
                    description: "shortest rest recognised as a stick phase [s]"}
      velocity_window_s: {type: number, exclusiveMinimum: 0, default: 0.2,
                          description: "Savitzky-Golay window for velocities [s]"}
      pre_break_s: {type: number, minimum: 0, default: 1.0,
                    description: "segment start before a measured break-away [s]"}
      horizon_s: {type: number, exclusiveMinimum: 0, default: 2.5,
                  description: "segment length in slip-only stretches [s]"}
      max_segments_per_run: {type: integer, minimum: 1, default: 6}
      decimate: {type: integer, minimum: 1, default: 4,
                 description: "every n-th sample enters the output-error residuals"}
      bootstrap: {type: integer, minimum: 0, default: 400, description: "bootstrap replicates"}
      bootstrap_block_s: {type: number, exclusiveMinimum: 0, default: 5.0,
                          description: "stage-1 bootstrap block length [s]"}
      output_error: {type: boolean, default: true, description: "run the multiple-shooting stage"}
      rtol: {type: number, exclusiveMinimum: 0, default: 1.0e-8,
             description: "simulator tolerance in the output-error stage"}
      max_iterations: {type: integer, minimum: 1, default: 40,
                       description: "most Levenberg-Marquardt iterations of the output-error stage"}
      step_tolerance: {type: number, exclusiveMinimum: 0, default: 0.05,
                       description: "converged once the Gauss-Newton step is below this many standard errors"}
      resolution_tolerance: {type: number, exclusiveMinimum: 0, default: 1.0,
                             description: "also converged where the Gauss-Newton step with central differences is below this many standard errors"}
      min_decrease: {type: number, minimum: 0, default: 0.5,
                     description: "a step lowering chi^2 by less than twice this is not significant"}
      min_relative_decrease: {type: number, minimum: 0, default: 1.0e-4,
                              description: "a step lowering the cost by less than this fraction of itself is not significant"}
      stall_iterations: {type: integer, minimum: 1, default: 3,
                         description: "stop, not converged, after this many insignificant steps in a row that each gave less than half of their promise"}
      poorly_determined: {type: number, exclusiveMinimum: 0, default: 0.1,
                          description: "relative standard error above which a parameter is flagged"}
      seed: {type: integer, default: 0, description: "seed of the bootstrap"}
      defaults:
        description: >-
          values at which parameters the data do not determine are held (e.g. a known
          asymmetry of the upper disc); unlisted ones are held at stickslip.identifiability's
          documented defaults (symmetric upper-disc friction; Table 1's Stribeck shape where
          there is no Stribeck drop)
        type: object
        additionalProperties: false
        default: {}
        properties:
          J_u: {type: number}
          k_theta: {type: number}
          T_su: {type: number}
          dT_su: {type: number}
          b_u: {type: number}
          db_u: {type: number}
          J_A: {type: number}
          T_sl: {type: number}
          T_cl: {type: number}
          omega_sl: {type: number, exclusiveMinimum: 0}
          delta_sl: {type: number, exclusiveMinimum: 0}
          b_l: {type: number}

  discrepancy:
    description: options of the diagnosis (stickslip.discrepancy.DiscrepancySettings)
    type: object
    additionalProperties: false
    default: {}
    properties:
      window_s: {type: number, exclusiveMinimum: 0, default: 0.4,
                 description: "width of the weak-form test functions [s]"}
      stick_min_s: {type: number, exclusiveMinimum: 0, default: 0.1,
                    description: "shortest rest recognised as a stick phase [s]"}
      velocity_window_s: {type: number, exclusiveMinimum: 0, default: 0.2,
                          description: "Savitzky-Golay window for velocities [s]"}
      stride: {type: number, exclusiveMinimum: 0, default: 0.5,
               description: "window spacing as a fraction of window_s"}
      folds: {type: integer, minimum: 2, default: 6, description: "cross-validation folds over runs"}
      alpha: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 0.5, default: 0.001,
              description: "significance level of each held-out test"}
      min_gain: {type: number, minimum: 0, default: 0.01,
                 description: "smallest median relative held-out gain that counts"}
      curve: {type: boolean, default: true,
              description: "test a flexible friction curve of the lower disc first (shape before physics)"}
      max_causes: {type: integer, minimum: 1, default: 2, description: "most causes named"}
      generic: {type: boolean, default: true, description: "test for unexplained structure"}
      simulate: {type: boolean, default: true,
                 description: "simulate before/after and the extended diagram"}
      sweep_step: {type: number, exclusiveMinimum: 0, default: 0.1,
                   description: "voltage step of the extended model's diagram [V]"}
      unit_s: {type: number, exclusiveMinimum: 0, default: 10.0,
               description: "length of the stretches of a run that are the units of the held-out tests [s]"}

  threads:
    description: >-
      threads of the heavy jobs (identify_models); Snakemake caps a job's threads at --cores.
      The thread pool does not change results, but Snakemake sets the BLAS threads to it too,
      and a misspecified model's output-error path depends on BLAS rounding.
    type: integer
    minimum: 1
    default: 1

  amplifier:
    description: >-
      the amplifier's input range; u_min < u_max is checked when the workflow starts
      (stickslip.config.check_config: rules across keys, which a schema cannot express)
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

  experiment:
    description: >-
      the experimental bifurcation diagram (stickslip.experiment.ExperimentSettings): windows, and
      multiples of the sensing resolution measured on each run, used to find the end of the
      transients and classify the steady states; plus the voltages of the time-series figure
    type: object
    additionalProperties: false
    default: {}
    properties:
      velocity_window_s: {type: number, exclusiveMinimum: 0, default: 0.4,
                          description: "window of the velocity estimate [s]"}
      rest_window_s: {type: number, exclusiveMinimum: 0, default: 0.2,
                      description: "shortest stick phase resolved [s]"}
      u_step_tolerance: {type: number, exclusiveMinimum: 0, default: 0.02,
                         description: "smallest change of u that counts as a change [V]"}
      amplitude_factor: {type: number, exclusiveMinimum: 0, default: 2.0,
                         description: "smallest cycle amplitude, in velocity resolutions [-]"}
      tolerance_factor: {type: number, exclusiveMinimum: 0, default: 2.0,
                         description: "agreement of cycles, in resolutions [-]"}
      max_scatter: {type: number, exclusiveMinimum: 0, default: 0.1,
                    description: "largest relative scatter of a noisy steady state [-]"}
      min_cycles: {type: integer, minimum: 1, default: 2,
                   description: "agreeing complete cycles of a periodic steady state"}
      min_steady_periods: {type: number, exclusiveMinimum: 0, default: 2.0,
                           description: "periods a constant velocity must hold [-]"}
      min_steady_s: {type: number, exclusiveMinimum: 0, default: 5.0,
                     description: "shortest steady part of a constant velocity [s]"}
      decay_level: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 0.5, default: 0.0027,
                    description: "two-sided level of the decay fit's tests (3 sigma) [-]"}
      min_decay_extrema: {type: integer, minimum: 4, default: 6,
                          description: "fewest extrema of a decay fit"}
      timeseries_u_c:
        type: array
        items: {type: number}
        default: []
        description: >-
          voltages of the time-series figure (Fig. 13) [V], inside [amplifier.u_min,
          amplifier.u_max]; empty: chosen automatically
      timeseries_count: {type: integer, minimum: 1, maximum: 8, default: 4,
                         description: "number of voltages chosen automatically for the time series"}

  continuation:
    description: >-
      the bifurcation analysis (stickslip.continuation.ContinuationSettings): voltage range,
      resolution and tolerances of the continuation of equilibria and periodic orbits, and the
      friction variants of Section 4.3. Checked across keys when the workflow starts
      (stickslip.config.check_config): u_min < u_max, u_step <= u_max - u_min,
      ds_min <= ds_max, seeds and amplitude_voltages inside [u_min, u_max]
    type: object
    additionalProperties: false
    default: {}
    properties:
      u_min: {type: number, minimum: 0, default: 0.0,
              description: "lowest voltage [V], below u_max"}
      u_max: {type: number, exclusiveMinimum: 0, default: 6.0,
              description: "highest voltage [V], above u_min"}
      u_step: {type: number, exclusiveMinimum: 0, default: 0.01,
               description: "largest |du_c| between neighbouring points of a branch [V], at most u_max - u_min"}
      omega_step: {type: number, exclusiveMinimum: 0, default: 0.1,
                   description: "resolution in the maximum of omega_l along a branch [rad/s]"}
      rtol: {type: number, exclusiveMinimum: 0, default: 1.0e-11,
             description: "relative tolerance of the return-map integrations [-]"}
      atol: {type: number, exclusiveMinimum: 0, default: 1.0e-13,
             description: "absolute tolerance of the return-map integrations"}
      newton_tol: {type: number, exclusiveMinimum: 0, default: 1.0e-8,
                   description: "residual at which an orbit is accepted [rad/s]"}
      max_newton: {type: integer, minimum: 1, default: 8,
                   description: "corrector iterations per continuation step"}
      ds_max: {type: number, exclusiveMinimum: 0, default: 0.05,
               description: "largest pseudo-arclength step (rad/s and V)"}
      ds_min: {type: number, exclusiveMinimum: 0, default: 1.0e-8,
               description: "smallest step before a branch is given up, at most ds_max"}
      fd_step: {type: number, exclusiveMinimum: 0, default: 1.0e-6,
                description: "relative step of the finite differences (Jacobians, multipliers)"}
      hopf_amplitude: {type: number, exclusiveMinimum: 0, default: 0.02,
                       description: "first orbit of a Hopf branch, amplitude / omega_h [-]"}
      seeds:
        type: array
        items: {type: number, minimum: 0}
        default: [1.0]
        description: "voltages of simulations from rest whose stick-slip cycles start a branch [V], inside [u_min, u_max]"
      t_return_max: {type: number, exclusiveMinimum: 0, default: 600.0,
                     description: "longest return time of the maps [s]"}
      max_points: {type: integer, minimum: 2, default: 5000,
                   description: "most points of one branch"}
      max_multiplier: {type: number, exclusiveMinimum: 1, default: 1000.0,
                       description: "a slip branch ends where its Floquet multiplier exceeds this"}
      max_step:
        type: [number, "null"]
        exclusiveMinimum: 0
        default: null
        description: "largest integration step [s]; null: 3 / the fastest linear rate"
      amplitude_voltages:
        type: array
        items: {type: number}
        default: [1.0, 3.0]
        description: "voltages at which the report compares the amplitudes of variants [V], inside [u_min, u_max]"
      friction_variants:
        description: >-
          groups of variants of the lower-disc friction (Section 4.3), each drawn as one overlay
          with its base set: group -> {title, base, variants: name -> overrides}
        type: object
        default: {}
        additionalProperties:
          type: object
          additionalProperties: false
          required: [base, variants]
          properties:
            title: {type: string, description: "title of the overlay figure"}
            base: {type: string, minLength: 1, description: "one of parameter_sets"}
            variants:
              type: object
              minProperties: 1
              propertyNames: {$ref: "#/$defs/set_name"}
              additionalProperties:
                type: object
                additionalProperties: false
                minProperties: 1
                properties:
                  T_sl: {type: number, minimum: 0, description: "static friction, lower disc [N m]"}
                  T_cl: {type: number, minimum: 0, description: "Coulomb friction, lower disc [N m]"}
                  omega_sl: {type: number, exclusiveMinimum: 0, description: "Stribeck velocity [rad/s]"}
                  delta_sl: {type: number, exclusiveMinimum: 0, description: "Stribeck shape [-]"}
                  b_l: {type: number, minimum: 0, description: "viscous friction, lower disc [N m s/rad]"}
