# A down-looking camera (issue 15): 60 x 45 deg field of view, body-fixed, at 1.5 m.
# The nose follows the path (yaw_mode: path) so the wide 60 deg side lies across the track
# (the fixed yaw of today's follower turns the 45 deg side across it wherever the path runs
# east-west: `companion bench coverage --sensor down`, blind against blind_path).
# Use as --config (or copy the sensor: section into your companion config).
sensor:
  model: camera
  hfov_deg: 60
  vfov_deg: 45
  mount_pitch_deg: 0       # forward of nadir
  gimballed: false
  half_range_m: 3.0        # detection halves at this slant range
  incidence_exponent: 1.0  # times cos(incidence)
  max_useful_speed: 2.0    # m/s: motion blur above it
  altitude_m: 1.5
  yaw_mode: path           # nose along the path, within the rate and acceleration limits
  yaw_rate_deg_s: 30
  yaw_accel_deg_s2: 30
  yaw_lead_s: 0.40         # the autopilot's yaw lag (PX4: about 1 / MC_YAW_P; the stub's)
  yaw_lead_accel_s2: 0.08
  looks: passes            # best look within a pass, independent passes compound (or: best)
