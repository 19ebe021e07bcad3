id: F18N_25-30C
normal_force_N: 18.0
temperature_C: [25.0, 30.0]
lubricant: ondina oil 68
known:
  k_m: 4.3228
notes: ''
