type: gaussian_mixture
bounds: [-10, 10, -10, 10]
components:
  - {weight: 1, mean: [0, 0], std: [1.0e-80, 1.0e-80]}
