# Thesis flight Test 1 (§3.4.1): predefined waypoints ending in a ~1 m circle (flown 3 times),
# start (-4, -5), first waypoint (-3, -4); V_des = 0.7 m/s, thesis gains (SPEC §7), 1 m altitude.
name: test1_circle
start: [-4.0, -5.0]
waypoints:
  - [-3.0000, -4.0000]
  - [-2.0000, -3.0000]
  - [-0.8000, -2.4000]
  - [0.4000, -1.8000]
  - [1.2000, -0.9000]
  - [1.2660, -0.4729]
  - [2.7936, -0.4297]
  - [3.2245, 1.0366]
  - [1.9632, 1.8995]
  - [0.7527, 0.9666]
  - [1.2660, -0.4729]
  - [2.7936, -0.4297]
  - [3.2245, 1.0366]
  - [1.9632, 1.8995]
  - [0.7527, 0.9666]
  - [1.2660, -0.4729]
  - [2.7936, -0.4297]
  - [3.2245, 1.0366]
  - [1.9632, 1.8995]
  - [0.7527, 0.9666]
companion:
  mission: {altitude_m: 1.0, duration_s: 120.0}
  follower: {v_des: 0.7}
