type: gaussian_mixture
bounds: [-10, 10, -10, 10]
components:
  - {weight: 1e308, mean: [0, 0], std: [1, 1]}
  - {weight: 1e308, mean: [1, 0], std: [1, 1]}
