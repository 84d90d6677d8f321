# Companion configuration: every key is optional; the defaults are the thesis's values.
# An unknown key or a wrong type is an error that names the key.
mission:
  altitude_m: 1.0          # survey altitude above home (NED z = -altitude)
  duration_s: 120.0        # survey time, vehicle seconds
  start_mode: takeoff      # takeoff | airborne
planner:
  mode: coverage           # coverage (default) | thesis (exactly Fig. 3.7)
  method: A+HB
  adaptive_local: true
  sensor_radius_m: 1.0
follower:
  v_des: 0.7               # m/s (thesis)
  kp: [5.5, 5.5, 4.5]
  ki: [0.5, 0.5, 0.75]
  kv: [2.0, 2.0, 1.0]
vehicle:
  mass_kg: 1.0
  hover_thrust: 0.49
link:
  backend: pymavlink       # pymavlink | mavsdk
  pose_timeout_s: 0.25
  heartbeat_timeout_s: 3.0
