# Thesis flight Test 3 (§3.4.3) over the six-near-Gaussian map, from (9, -9).
name: test3_six_near_b
start: [9.0, -9.0]
map: ../maps/six_near.yaml
companion:
  mission: {altitude_m: 1.0, duration_s: 90.0}
  follower: {v_des: 0.7}
