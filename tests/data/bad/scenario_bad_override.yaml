name: x
waypoints: [[0, 0], [1, 1]]
companion:
  mission: {duration_s: -3}
