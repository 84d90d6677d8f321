# A down-looking camera (issue 15): 60 x 45 deg field of view, body-fixed, at 1.5 m.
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
  looks: passes            # best look within a pass, independent passes compound (or: best)
