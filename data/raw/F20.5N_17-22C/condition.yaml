id: F20.5N_17-22C
normal_force_N: 20.5
temperature_C: [17.0, 22.0]
lubricant: ondina oil 68
known:
  k_m: 4.3228
notes: ''
