type: gaussian_mixture
bounds: [-10, 10, -10, 10]
components:
  - {weight: .nan, mean: [3.0, -2.0], std: [1.0, 2.0]}
