# 7-inch camera quad, 1.5 kg, hover 0.35.
# Rate gains scaled to the frame's torque authority (2.83 T_max arm / I); attitude
# time constant and hover thrust: see sitl-stub --list-airframes.
name: cine_7in
description: 7-inch camera quad, 1.5 kg, hover 0.35
vehicle:
  mass_kg: 1.5                         # kg
  inertia_kgm2: [0.012, 0.012, 0.02]   # kg m^2 (SIH_IXX, SIH_IYY, SIH_IZZ)
  max_thrust_n: 10.5                   # N per motor (SIH_T_MAX)
  max_torque_nm: 0.18                  # N m per motor (SIH_Q_MAX)
  arm_roll_m: 0.15                     # m
  arm_pitch_m: 0.15                    # m
  motor_tau_s: 0.04                    # s, rotor time constant (SIH_T_TAU)
  drag_linear: 1.0                     # N/(m/s) (SIH_KDV)
  drag_angular: 0.012                  # N m/(rad/s) (SIH_KDW)
control:
  roll_p: 9.0                          # MC_ROLL_P
  pitch_p: 9.0                         # MC_PITCH_P
  roll_rate_max_deg: 360.0             # MC_ROLLRATE_MAX
  pitch_rate_max_deg: 360.0            # MC_PITCHRATE_MAX
  rate_p: [0.08082, 0.08082, 0.1307]   # MC_*RATE_P
  rate_i: [0.1078, 0.1078, 0.06534]    # MC_*RATE_I
  rate_d: [0.001616, 0.001616, 0.0]    # MC_*RATE_D
