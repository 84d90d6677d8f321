planner: {sensor_radius_m: 1.0e9}
