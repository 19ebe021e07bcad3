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

# Input data.
data:
  raw: data/raw          # directory of the raw measurement logs, one sub-directory per condition

# Motor amplifier: range of the input voltage u [V] (used by the log loader).
amplifier:
  u_min: -10.0           # [V]
  u_max: 10.0            # [V]

# The HTML report (reports/report.html).
report:
  title: "Friction-induced limit cycling in a drill-string set-up"
  friction_omega_max: 4.0  # [rad/s] friction models are drawn over [-friction_omega_max, +friction_omega_max]
