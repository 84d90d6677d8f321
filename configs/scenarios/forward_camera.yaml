# Issue 15: a forward-pitched, body-fixed camera (configs/sensors/forward_camera.yaml) over the
# six-near-Gaussian map from (-9, 9): the plan and the residual use its footprint at the
# survey altitude (1.5 m), the nose follows the path (yaw_mode: path, at most 30 deg/s) so the
# camera looks where the vehicle flies, and report.json scores the expected detected mass with
# the model beside the disc's figure; `companion report` draws footprints.png.
name: forward_camera
start: [-9.0, 9.0]
map: ../maps/six_near.yaml
companion:
  mission: {altitude_m: 1.0, duration_s: 45.0}
  follower: {v_des: 0.7}
  sensor:
    model: camera
    hfov_deg: 60
    vfov_deg: 45
    mount_pitch_deg: 30
    gimballed: false
    max_range_m: 50
    half_range_m: 3.0
    incidence_exponent: 1.0
    max_useful_speed: 2.0
    altitude_m: 1.5
    yaw_mode: path
    yaw_rate_deg_s: 30
    yaw_lead_s: 0.40         # the stub's yaw loop lag (about 1 / MC_YAW_P)
    yaw_lead_accel_s2: 0.08  # and its rate loop
    yaw_accel_deg_s2: 30   # rate reversals ramped (the yaw rate loop cannot reverse at once)
