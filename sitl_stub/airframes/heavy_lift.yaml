# heavy-lift quad, 3 kg, hover 0.75, slow rotors and attitude loop.
# Rate gains scaled to the frame's torque authority (2.83 T_max arm / I); attitude
# time constant and hover thrust: see sitl-stub --list-airframes.
name: heavy_lift
description: heavy-lift quad, 3 kg, hover 0.75, slow rotors and attitude loop
vehicle:
  mass_kg: 3.0                         # kg
  inertia_kgm2: [0.08, 0.08, 0.14]     # kg m^2 (SIH_IXX, SIH_IYY, SIH_IZZ)
  max_thrust_n: 9.81                   # N per motor (SIH_T_MAX)
  max_torque_nm: 0.16                  # N m per motor (SIH_Q_MAX)
  arm_roll_m: 0.3                      # m
  arm_pitch_m: 0.3                     # m
  motor_tau_s: 0.1                     # s, rotor time constant (SIH_T_TAU)
  drag_linear: 2.5                     # N/(m/s) (SIH_KDV)
  drag_angular: 0.08                   # N m/(rad/s) (SIH_KDW)
control:
  roll_p: 6.0                          # MC_ROLL_P
  pitch_p: 6.0                         # MC_PITCH_P
  roll_rate_max_deg: 120.0             # MC_ROLLRATE_MAX
  pitch_rate_max_deg: 120.0            # MC_PITCHRATE_MAX
  rate_p: [0.1922, 0.1922, 0.6861]     # MC_*RATE_P
  rate_i: [0.2563, 0.2563, 0.3431]     # MC_*RATE_I
  rate_d: [0.003845, 0.003845, 0.0]    # MC_*RATE_D
