name: x
map: no_such_map.yaml
