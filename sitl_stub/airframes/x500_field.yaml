# Holybro X500-class for field-scale surveys (issue 19): the x500 with a realistic linear body drag.
# 0.45 N/(m/s): at 10 m/s airspeed the frame leans about 13 deg (a real X500 flies 10 m/s at
# 12-18 deg); the x500 file's 1.5 N/(m/s) is an arena-scale value (35 deg at 10 m/s).
# Rate gains scaled to the frame's torque authority (2.83 T_max arm / I); attitude
# time constant and hover thrust: see sitl-stub --list-airframes.
name: x500_field
description: X500-class for field surveys, 2 kg, hover 0.60, realistic body drag (0.45 N per m/s of airspeed)
vehicle:
  mass_kg: 2.0                         # kg
  inertia_kgm2: [0.03, 0.03, 0.05]     # kg m^2 (SIH_IXX, SIH_IYY, SIH_IZZ)
  max_thrust_n: 8.18                   # N per motor (SIH_T_MAX)
  max_torque_nm: 0.13                  # N m per motor (SIH_Q_MAX)
  arm_roll_m: 0.18                     # m
  arm_pitch_m: 0.18                    # m
  motor_tau_s: 0.06                    # s, rotor time constant (SIH_T_TAU)
  drag_linear: 0.45                    # N/(m/s) (SIH_KDV)
  drag_angular: 0.03                   # N m/(rad/s) (SIH_KDW)
control:
  roll_p: 7.0                          # MC_ROLL_P
  pitch_p: 7.0                         # MC_PITCH_P
  roll_rate_max_deg: 220.0             # MC_ROLLRATE_MAX
  pitch_rate_max_deg: 220.0            # MC_PITCHRATE_MAX
  rate_p: [0.1441, 0.1441, 0.3016]     # MC_*RATE_P
  rate_i: [0.1921, 0.1921, 0.1508]     # MC_*RATE_I
  rate_d: [0.002882, 0.002882, 0.0]    # MC_*RATE_D
