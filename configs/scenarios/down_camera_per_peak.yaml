# Issue 15, altitude per peak: a body-fixed down camera (configs/sensors/down_camera.yaml)
# over the six-near-Gaussian map from (-9, 9); each spiral is flown at the altitude the model
# picks for its peak (sensor.altitude_per_peak, companion.planner.altitude_plan) within
# 0.8 .. 3 m, the altitude changing by at most 0.25 m per m flown between peaks.
name: down_camera_per_peak
start: [-9.0, 9.0]
map: ../maps/six_near.yaml
companion:
  mission: {altitude_m: 1.5, duration_s: 45.0}
  follower: {v_des: 0.7}
  sensor:
    model: camera
    hfov_deg: 60
    vfov_deg: 45
    mount_pitch_deg: 0
    gimballed: false
    half_range_m: 3.0
    incidence_exponent: 1.0
    max_useful_speed: 2.0
    altitude_m: 1.5
    altitude_per_peak: true
    min_altitude_m: 0.8
    max_altitude_m: 3.0
    altitude_slope: 0.25
