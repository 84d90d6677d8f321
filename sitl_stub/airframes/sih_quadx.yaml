# PX4 SIH quadx (sihsim_quadx airframe, SIH_* defaults) with PX4's default gains; the default.
name: sih_quadx
description: PX4 SIH quadx (sihsim_quadx), 1 kg, hover 0.49
vehicle:
  mass_kg: 1.0                         # SIH_MASS
  inertia_kgm2: [0.025, 0.025, 0.030]  # SIH_IXX, SIH_IYY, SIH_IZZ
  max_thrust_n: 5.0                    # SIH_T_MAX, per motor
  max_torque_nm: 0.1                   # SIH_Q_MAX, per motor
  arm_roll_m: 0.2                      # SIH_L_ROLL
  arm_pitch_m: 0.2                     # SIH_L_PITCH
  motor_tau_s: 0.05                    # SIH_T_TAU
  drag_linear: 1.0                     # SIH_KDV, N/(m/s)
  drag_angular: 0.025                  # SIH_KDW, N m/(rad/s)
control:
  roll_p: 6.5                          # MC_ROLL_P
  pitch_p: 6.5                         # MC_PITCH_P
  roll_rate_max_deg: 220.0             # MC_ROLLRATE_MAX
  pitch_rate_max_deg: 220.0            # MC_PITCHRATE_MAX
  rate_p: [0.15, 0.15, 0.2]            # MC_ROLLRATE_P, MC_PITCHRATE_P, MC_YAWRATE_P
  rate_i: [0.2, 0.2, 0.1]
  rate_d: [0.003, 0.003, 0.0]
