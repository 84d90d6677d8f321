# A forward-tilted camera on a cheap drone (issue 15): pitched 30 deg forward of nadir,
# body-fixed: the nose follows the path (yaw_mode: path) so the camera looks where it flies.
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
  yaw_mode: path           # nose along the path, within the rate and acceleration limits
  yaw_rate_deg_s: 30
  yaw_accel_deg_s2: 30
  yaw_lead_s: 0.40         # the autopilot's yaw lag (PX4: about 1 / MC_YAW_P; the stub's)
  yaw_lead_accel_s2: 0.08
  looks: passes            # best look within a pass, independent passes compound (or: best)
