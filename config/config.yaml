# Configuration of the stickslip pipeline. Every key, with its unit, is described in
# config/README.md; the file is checked against workflow/schemas/config.schema.yaml.

# Model parameter sets, name -> spec. The name is used in paths (results/model/<name>/) and in the
# report, so it may hold only letters, digits, "_" and "-". A spec is one of:
#   - a built-in set:        nominal                       (Table 1 of the paper)
#   - a parameter file:      config/parameters/hot.yaml    (YAML or JSON, as written by
#                                                         stickslip.model.Parameters.to_yaml/to_json)
#   - a mapping of overrides on a built-in base, e.g.
#       weak_stribeck: {base: nominal, T_sl: 0.15, omega_sl: 2.0}
#     (values in the units of Table 1: torques [N m], velocities [rad/s], ...).
parameter_sets:
  nominal: nominal

# Input data. `snakemake --config raw=PATH` runs on another folder without editing this file
# (the top-level key `raw` overrides data.raw).
data:
  raw: data/raw          # directory of the raw measurement logs, one sub-directory per condition

# Threads of the heavy jobs (identify_models); Snakemake caps a job's threads at --cores. 1: two
# threads measured slower, and the BLAS threads they imply change rounding (config/README.md).
threads: 1

# Motor amplifier: range of the input voltage u [V] (used by the log loader).
amplifier:
  u_min: -10.0           # [V]
  u_max: 10.0            # [V]

# The log loader (stickslip.logs.LoaderSettings; every key optional, the others in
# config/README.md). A condition folder that breaks a check is listed with its problems in the
# report (docs/data-format.md, "Checks").
loader:
  max_file_mb: 200              # [MB] largest file of a condition folder as read (.gz: decompressed)
  allow_external_links: false   # true: accept files that are links to outside their condition folder

# Identification (stickslip.identify; every key optional, defaults shown). Parameters in
# `shared` are estimated jointly over all valid conditions, the others per condition; with
# `shared: []` each condition is identified on its own. `known` in each condition.yaml fixes
# the scale (k_m).
identification:
  shared: [J_u, k_theta, T_su, dT_su, b_u, db_u, J_A]
  max_segments_per_run: 6  # output-error segments (slip phases) per run
  bootstrap: 400           # block-bootstrap replicates for the standard errors

# What the model gets wrong (stickslip.discrepancy): candidate causes tested by cross-validation
# across runs; see config/README.md.
discrepancy:
  folds: 6                  # cross-validation folds over runs
  alpha: 0.001              # significance level of each held-out test (Wilcoxon, one-sided)
  min_gain: 0.01            # [-] smallest median relative held-out gain that counts
  curve: true               # test a flexible friction curve first (shape before physics)
  max_causes: 2             # most causes named per condition
  sweep_step: 0.1           # [V] voltage step of the extended model's diagram (simulated sweeps)

# The HTML report (reports/report.html).
report:
  title: "Friction-induced limit cycling in a drill-string set-up"
  friction_omega_max: 4.0  # [rad/s] friction models are drawn over [-friction_omega_max, +friction_omega_max]

# The experimental bifurcation diagram (stickslip.experiment, Section 5.1 of the paper). Windows
# in s; the factors multiply the sensing resolution measured on each run (config/README.md).
experiment:
  velocity_window_s: 0.4    # [s] window of the velocity estimate (sets its resolution ~3.9 q/W)
  rest_window_s: 0.2        # [s] shortest stick phase resolved (at rest = within 1 count over it)
  u_step_tolerance: 0.02    # [V] smallest change of u that starts a new analysed part
  amplitude_factor: 2.0     # [-] smallest cycle amplitude (peak to peak), in velocity resolutions
  tolerance_factor: 2.0     # [-] cycles agree within this many resolutions (or 1.5 x their scatter)
  max_scatter: 0.1          # [-] largest relative cycle-to-cycle scatter of a noisy steady state
  min_cycles: 2             # agreeing complete cycles needed for a periodic steady state
  min_steady_periods: 2.0   # [-] a constant velocity must hold for this many oscillation periods
  min_steady_s: 5.0         # [s] ... and at least this long
  decay_level: 0.0027       # [-] level of the decay fit's tests (a record that ends still decaying)
  min_decay_extrema: 6      # fewest extrema of a decay fit
  timeseries_u_c: []        # [V] voltages of the time-series figure (Fig. 13); [] = automatic
  timeseries_count: 4       # how many voltages the automatic choice shows

# The bifurcation analysis (stickslip.continuation, Sections 4.2-4.3 and Fig. 9 of the paper):
# equilibria, and periodic orbits by shooting and pseudo-arclength continuation in u_c.
continuation:
  u_min: 0.0                # [V] voltage range of the diagrams
  u_max: 6.0                # [V]
  u_step: 0.01              # [V] resolution: largest |du_c| between neighbouring points of a branch
  omega_step: 0.1           # [rad/s] resolution in amplitude (max of omega_l) between neighbouring orbits
  rtol: 1.0e-11             # relative tolerance of the integrations of the return maps
  atol: 1.0e-13             # absolute tolerance
  newton_tol: 1.0e-8        # [rad/s] residual at which an orbit is accepted
  hopf_amplitude: 0.02      # [-] amplitude of the first orbit of a Hopf branch, relative to omega_h
  seeds: [1.0]              # [V] simulations from rest whose stick-slip cycles start a branch if new
  amplitude_voltages: [1.0, 3.0]  # [V] where the report compares the amplitudes of the variants
  # Section 4.3: the lower-disc friction (T_sl, T_cl, omega_sl, delta_sl, b_l) changed on a base
  # parameter set (one of parameter_sets). Each group is one overlay figure (Figs. 10, 11).
  friction_variants:
    negative_damping:
      title: "Negative damping (cf. Fig. 10)"
      base: nominal
      variants:
        # T_sl, b_l kept; T_cl, omega_sl, delta_sl chosen so that u_h1, u_h2 equal the nominal
        # ones (to 1e-5 V) and u_g2 equals the paper's 13.9890 V and 9.2941 V.
        higher_negative_damping: {T_cl: 0.018437, omega_sl: 1.4280, delta_sl: 2.1028}
        lower_negative_damping: {T_cl: 0.10661, omega_sl: 1.4482, delta_sl: 1.9365}
    viscous_friction:
      title: "Viscous friction (cf. Fig. 11)"
      base: nominal
      variants:
        # only b_l changed, so that u_g2 equals the paper's 8.8290 V and 18.3156 V
        higher_viscous_friction: {b_l: 0.014903}
        lower_viscous_friction: {b_l: 0.0071059}
