# SITL stub vehicle (sitl-stub --config FILE). Every key is optional; the values below are the
# defaults: PX4's SIH quadx airframe (SIH_* parameters) and PX4's default controller gains.
# Other frames: sitl-stub --airframe NAME (list: --list-airframes) or --vehicle FILE; the keys
# this file sets override the frame's.
# Units SI; angles in degrees (*_deg). An unknown key or a wrong type is an error naming the key.
vehicle:
  mass_kg: 1.0                         # SIH_MASS
  inertia_kgm2: [0.025, 0.025, 0.030]  # SIH_IXX, SIH_IYY, SIH_IZZ
  max_thrust_n: 5.0                    # SIH_T_MAX, per motor
  max_torque_nm: 0.1                   # SIH_Q_MAX, per motor
  arm_roll_m: 0.2                      # SIH_L_ROLL
  arm_pitch_m: 0.2                     # SIH_L_PITCH
  motor_tau_s: 0.05                    # SIH_T_TAU, first-order motor lag
  drag_linear: 1.0                     # SIH_KDV, N/(m/s)
  drag_angular: 0.025                  # SIH_KDW, N m/(rad/s)
  gravity: 9.81
  leg_height_m: 0.05                   # body centre above the ground when resting
  physics_rate_hz: 250.0               # physics and rate loop
control:
  attitude_rate_hz: 250.0
  roll_p: 6.5                          # MC_ROLL_P
  pitch_p: 6.5                         # MC_PITCH_P
  yaw_p: 2.8                           # MC_YAW_P
  yaw_weight: 0.4                      # MC_YAW_WEIGHT
  roll_rate_max_deg: 220.0             # MC_ROLLRATE_MAX
  pitch_rate_max_deg: 220.0            # MC_PITCHRATE_MAX
  yaw_rate_max_deg: 200.0              # MC_YAWRATE_MAX
  rate_p: [0.15, 0.15, 0.2]            # MC_ROLLRATE_P, MC_PITCHRATE_P, MC_YAWRATE_P
  rate_i: [0.2, 0.2, 0.1]
  rate_d: [0.003, 0.003, 0.0]
  rate_int_lim: [0.3, 0.3, 0.3]
  airmode: 0                           # MC_AIRMODE: 0 off (thrust never raised), 1 roll/pitch
  dgyro_cutoff_hz: 30.0                # IMU_DGYRO_CUTOFF
  pos_p: [0.95, 1.0]                   # MPC_XY_P, MPC_Z_P
  vel_p: [1.8, 4.0]                    # MPC_XY_VEL_P_ACC, MPC_Z_VEL_P_ACC
  vel_i: [0.4, 2.0]
  vel_d: [0.2, 0.0]
  vel_xy_max: 12.0                     # MPC_XY_VEL_MAX
  acc_hor: 3.0                         # MPC_ACC_HOR: horizontal acceleration of the auto modes
  vel_up_max: 3.0                      # MPC_Z_VEL_MAX_UP
  vel_down_max: 1.5                    # MPC_Z_VEL_MAX_DN
  tilt_max_deg: 45.0                   # MPC_TILTMAX_AIR
  thrust_min: 0.12                     # MPC_THR_MIN
  thrust_max: 1.0                      # MPC_THR_MAX
  hover_thrust: null                   # MPC_THR_HOVER; null = m g / (4 T_max) = 0.49
autopilot:
  offboard_loss_s: 1.0                 # COM_OF_LOSS_T (OFFBOARD needs a setpoint this recent)
  failsafe_hold_s: 5.0                 # COM_FAIL_ACT_T (hold before the failsafe landing)
  disarm_land_s: 2.0                   # COM_DISARM_LAND
  disarm_preflight_s: 10.0             # COM_DISARM_PRFLT
  takeoff_alt_m: 2.5                   # MIS_TAKEOFF_ALT
  takeoff_speed: 1.5                   # MPC_TKO_SPEED
  land_speed: 0.7                      # MPC_LAND_SPEED
  home_lat_deg: 47.397742
  home_lon_deg: 8.545594
  home_alt_m: 488.0
telemetry:                             # Hz, 0 = off; SET_MESSAGE_INTERVAL changes them live
  heartbeat: 1.0
  attitude: 20.0
  attitude_quaternion: 50.0
  local_position_ned: 50.0
  odometry: 30.0                       # PX4 onboard link: 30 Hz
  global_position_int: 10.0
  home_position: 0.5
  sys_status: 2.0
  extended_sys_state: 2.0
  battery_status: 1.0
  attitude_target: 10.0                # what the autopilot commands (hover thrust when hovering)
  position_target_local_ned: 10.0      # the position loop's setpoint
  highres_imu: 50.0                    # PX4 onboard link: 50 Hz
  counters: 0.2                        # NAMED_VALUE_INT drop counters (D_MALF, D_NAN, ...)
disturbances:                          # all off by default
  seed: 0
  pose_noise_pos_m: 0.0
  pose_noise_vel_mps: 0.0
  pose_noise_att_deg: 0.0
  pose_latency_s: 0.0
  wind_mean_ned: [0.0, 0.0, 0.0]       # steady wind, m/s NED (sitl-stub --wind N,E[,D])
  wind_gust_std: 0.0                   # Dryden-like gusts, sigma m/s per axis (--gusts SIGMA)
  wind_gust_scale_m: [200.0, 200.0, 50.0]  # scale lengths L_u, L_v, L_w (m)
  wind_gust_airspeed_min: 1.0          # m/s, floor of the airspeed in the gust time constant L/V
  mass_error: 0.0                      # true mass = mass_kg * (1 + mass_error)
lockstep_timeout_s: 0.1                # wall-time bound of one lockstep wait
