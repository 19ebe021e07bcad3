# Specification of the shipped dataset: the virtual set-up (stickslip.rig) records five
# conditions. Regenerate byte for byte with `make data` (see data/raw/README.md).
seed: 2006
mechanics: nominal            # upper disc, string, inertias, k_m: Table 1 of the paper
sensing:
  counts_per_rev_upper: 2000
  counts_per_rev_lower: 2000
  sample_rate_Hz: 200.0
  u_range: [-10.0, 10.0]      # amplifier limits [V]; the config's amplifier range must match
  dac_bits: 12
  u_noise_V: 0.005            # amplifier noise, std [V], held over each sample interval
protocol:
  staircase_levels: [0.4, 0.8, 1.2, 1.6, 2.0, 2.5, 3.0, 3.5, 4.0]
  staircase_dwell_s: 12.0
  constant_u: [0.6, 1.5, 3.0]
  constant_duration_s: 40.0
  steady_u_c: [0.3, 0.6, 0.9, 1.2, 1.5, 1.8, 2.1, 2.4, 2.7, 3.0, 3.4, 3.8, 4.3, 5.0]
  steady_duration_s: 60.0
  spin_up_u: 6.0
  spin_up_s: 8.0
  pause_s: 120.0
# Lower-disc friction (eq. 4) per condition. Table 1 for 20.5 N at 25-30 degC; the others follow
# section 5.2: lower normal force -> lower static friction, negative damping ending at lower
# speed, higher viscous friction; colder -> more viscous oil, full-fluid lubrication at lower
# speed, higher viscous friction; at 7.5 N (< 7.8 N) the negative damping is gone.
# The same hidden effect acts in every condition (it is a property of the brake). An effect
# whose law has several forms takes `form:` (frictional_memory: `lag`, the default, strength a
# time [s]; `slip`, a LuGre-type state, strength a slip angle [rad]).
conditions:
  - id: F20.5N_25-30C
    normal_force_N: 20.5
    temperature_C: [25.0, 30.0]
    lower_friction: {T_sl: 0.2781, T_cl: 0.0473, omega_sl: 1.4302, delta_sl: 2.0575, b_l: 0.0105}
    effect: {name: frictional_memory, strength: 0.15}
  - id: F18N_25-30C
    normal_force_N: 18.0
    temperature_C: [25.0, 30.0]
    lower_friction: {T_sl: 0.2450, T_cl: 0.0450, omega_sl: 1.2000, delta_sl: 2.0000, b_l: 0.0125}
    effect: {name: frictional_memory, strength: 0.15}
  - id: F12.2N_25-30C
    normal_force_N: 12.2
    temperature_C: [25.0, 30.0]
    lower_friction: {T_sl: 0.1700, T_cl: 0.0400, omega_sl: 0.8500, delta_sl: 1.9000, b_l: 0.0165}
    effect: {name: frictional_memory, strength: 0.15}
  - id: F20.5N_17-22C
    normal_force_N: 20.5
    temperature_C: [17.0, 22.0]
    lower_friction: {T_sl: 0.2850, T_cl: 0.0600, omega_sl: 1.0500, delta_sl: 2.0000, b_l: 0.0160}
    effect: {name: frictional_memory, strength: 0.15}
  - id: F7.5N_25-30C
    normal_force_N: 7.5
    temperature_C: [25.0, 30.0]
    lower_friction: {T_sl: 0.0850, T_cl: 0.0750, omega_sl: 1.0000, delta_sl: 1.8000, b_l: 0.0220}
    effect: {name: frictional_memory, strength: 0.15}
