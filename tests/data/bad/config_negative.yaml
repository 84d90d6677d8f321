mission:
  altitude_m: -5
