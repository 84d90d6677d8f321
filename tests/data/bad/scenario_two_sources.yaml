name: x
map: ../../../configs/maps/six_near.yaml
waypoints: [[0, 0], [1, 1]]
