# 5-inch FPV racer, 0.6 kg, over-powered (hover 0.10), fast attitude loop.
# Rate gains scaled to the frame's torque authority (2.83 T_max arm / I); attitude
# time constant and hover thrust: see sitl-stub --list-airframes.
name: racer_5in
description: 5-inch FPV racer, 0.6 kg, over-powered (hover 0.10), fast attitude loop
vehicle:
  mass_kg: 0.6                         # kg
  inertia_kgm2: [0.0012, 0.0012, 0.0022] # kg m^2 (SIH_IXX, SIH_IYY, SIH_IZZ)
  max_thrust_n: 14.72                  # N per motor (SIH_T_MAX)
  max_torque_nm: 0.2                   # N m per motor (SIH_Q_MAX)
  arm_roll_m: 0.08                     # m
  arm_pitch_m: 0.08                    # m
  motor_tau_s: 0.02                    # s, rotor time constant (SIH_T_TAU)
  drag_linear: 0.3                     # N/(m/s) (SIH_KDV)
  drag_angular: 0.0012                 # N m/(rad/s) (SIH_KDW)
control:
  roll_p: 28.0                         # MC_ROLL_P
  pitch_p: 28.0                        # MC_PITCH_P
  roll_rate_max_deg: 1000.0            # MC_ROLLRATE_MAX
  pitch_rate_max_deg: 1000.0           # MC_PITCHRATE_MAX
  rate_p: [0.03608, 0.03608, 0.04313]  # MC_*RATE_P
  rate_i: [0.04811, 0.04811, 0.02156]  # MC_*RATE_I
  rate_d: [0.0007216, 0.0007216, 0.0]  # MC_*RATE_D
  thrust_min: 0.05                     # MPC_THR_MIN (below the hover thrust)
