# Thesis flight Test 4 (§3.4.4): a seeded random map of 15 Gaussians (the Test 4 protocol of
# SPEC §4: means uniform in [-10, 10]^2, per-axis variances uniform in [1, 21]), from (-14, -10).
name: test4_random15
start: [-14.0, -10.0]
random_map: {seed: 4, components: 15, bounds: [-15, 15, -15, 15]}
companion:
  mission: {altitude_m: 1.0, duration_s: 90.0}
  follower: {v_des: 0.7}
