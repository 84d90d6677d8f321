# The scenario of `companion demo`: the default map (the thesis's six-near-Gaussian map) surveyed
# in coverage mode from (-9, 9) for 90 s at the thesis's 0.7 m/s and 1 m altitude.
name: default
start: [-9.0, 9.0]
map: ../maps/default.yaml
companion:
  mission: {altitude_m: 1.0, duration_s: 90.0}
  planner: {mode: coverage}
  follower: {v_des: 0.7}
