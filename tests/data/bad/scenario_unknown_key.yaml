name: x
waypoints: [[0, 0], [1, 1]]
speed: 3
