# Field scale (issue 19): the Topanga Canyon hot spots as a GeoJSON Gaussian mixture (WGS84,
# configs/geo/, the raster's 1 km bbox) placed from the vehicle's own HOME_POSITION at connect (no --home), surveyed at
# 60 m with a 40 m footprint at 8 m/s in a 5 m/s wind with Dryden gusts (sigma 1 m/s).
# `companion bench field` flies it through the stub in lockstep; `stub:` is the stub's side.
name: field_topanga_hotspots
description: Topanga Canyon hot spots (GeoJSON mixture), 60 m, 40 m footprint, 8 m/s, 5 m/s wind with gusts
map: ../geo/topanga_canyon_hotspots.geojson
companion:
  mission: {altitude_m: 60.0, duration_s: 120.0, takeoff_timeout_s: 120.0, transit_timeout_s: 300.0,
            start_tolerance_m: 1.0}
  planner: {sensor_radius_m: 20.0}
  # the speed profile's accelerations at the vehicle's MPC_ACC_HOR (3 m/s^2, read at connect)
  follower: {v_des: 8.0, max_lateral_acceleration: 3.0, start_acceleration: 3.0,
             braking_deceleration: 2.5, max_acceleration: 5.0}
  vehicle: {mass_kg: 2.0, hover_thrust: 0.6}
stub:
  airframe: x500_field
  config:
    autopilot: {home_lat_deg: 34.0936, home_lon_deg: -118.6017, home_alt_m: 310.0}
    disturbances: {wind_mean_ned: [-4.0, 3.0, 0.0], wind_gust_std: 1.0, seed: 23}
