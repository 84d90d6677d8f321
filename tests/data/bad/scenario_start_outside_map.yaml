name: x
start: [500, 0]
map: ../../../configs/maps/six_near.yaml
