name: x
start: [.nan, 0]
waypoints: [[0, 0], [1, 1]]
