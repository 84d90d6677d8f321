mission:
  altitude_m: 1e308
