# A forward-tilted camera on a cheap drone (issue 15): pitched 30 deg forward of nadir,
# body-fixed (yaw it along the path: companion.follower.yaw.YawPlanner("path")).
sensor:
  model: camera
  hfov_deg: 60
  vfov_deg: 45
  mount_pitch_deg: 30
  gimballed: false
  max_range_m: 50
  half_range_m: 3.0
  incidence_exponent: 1.0
  max_useful_speed: 2.0
  altitude_m: 1.5
