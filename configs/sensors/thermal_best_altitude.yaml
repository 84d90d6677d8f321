# A thermal camera for fires (issue 15) whose survey altitude is chosen by the planner:
# the altitude of most expected detection per metre flown within the limits (best_altitude).
sensor:
  model: camera
  hfov_deg: 50
  vfov_deg: 40
  gimballed: true
  half_range_m: 40.0
  incidence_exponent: 1.0
  max_useful_speed: 8.0
  choose_altitude: true
  min_altitude_m: 10
  max_altitude_m: 120
  yaw_mode: hold           # a gimbal: the nose held at follower.yaw_deg
  looks: passes            # best look within a pass, independent passes compound (or: best)
