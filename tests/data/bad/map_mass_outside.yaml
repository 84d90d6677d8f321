type: gaussian_mixture
bounds: [-10, 10, -10, 10]
components:
  - {weight: 1, mean: [500, 500], std: [1, 1]}
