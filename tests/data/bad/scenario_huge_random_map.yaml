name: x
random_map: {seed: 1, components: 1000000}
