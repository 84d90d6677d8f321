# 3-inch micro quad, 0.3 kg, hover 0.30.
# Rate gains scaled to the frame's torque authority (2.83 T_max arm / I); attitude
# time constant and hover thrust: see sitl-stub --list-airframes.
name: micro_3in
description: 3-inch micro quad, 0.3 kg, hover 0.30
vehicle:
  mass_kg: 0.3                         # kg
  inertia_kgm2: [0.0004, 0.0004, 0.0007] # kg m^2 (SIH_IXX, SIH_IYY, SIH_IZZ)
  max_thrust_n: 2.45                   # N per motor (SIH_T_MAX)
  max_torque_nm: 0.04                  # N m per motor (SIH_Q_MAX)
  arm_roll_m: 0.06                     # m
  arm_pitch_m: 0.06                    # m
  motor_tau_s: 0.03                    # s, rotor time constant (SIH_T_TAU)
  drag_linear: 0.25                    # N/(m/s) (SIH_KDV)
  drag_angular: 0.0004                 # N m/(rad/s) (SIH_KDW)
control:
  roll_p: 14.0                         # MC_ROLL_P
  pitch_p: 14.0                        # MC_PITCH_P
  roll_rate_max_deg: 720.0             # MC_ROLLRATE_MAX
  pitch_rate_max_deg: 720.0            # MC_PITCHRATE_MAX
  rate_p: [0.0433, 0.0433, 0.03087]    # MC_*RATE_P
  rate_i: [0.05773, 0.05773, 0.01544]  # MC_*RATE_I
  rate_d: [0.000866, 0.000866, 0.0]    # MC_*RATE_D
