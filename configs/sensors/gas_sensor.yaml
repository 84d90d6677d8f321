# A gas / smoke range sensor (issue 15): a 0.5 m disc seen only below 2 m, 90 % detection,
# a slow response (useful up to 1 m/s).
mission:
  altitude_m: 1.0
sensor:
  model: range
  range_radius_m: 0.5
  range_max_altitude_m: 2.0
  p_max: 0.9
  max_useful_speed: 1.0
  looks: passes            # best look within a pass, independent passes compound (or: best)
