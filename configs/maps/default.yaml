# The default map of `companion plan` and `companion demo`: the thesis's six-near-Gaussian map
# (Test 3 of §2.5.3 and flight Test 3 of §3.4.3), two Gaussians almost overlapping near (-5, 6).
type: gaussian_mixture
bounds: [-10, 10, -10, 10]
components:
  - {weight: 0.1667, mean: [-5.0, 6.0], std: [1.3, 1.6]}
  - {weight: 0.1667, mean: [-5.6, 6.9], std: [1.2, 1.0]}
  - {weight: 0.1667, mean: [4.0, 4.0], std: [1.0, 1.7783]}
  - {weight: 0.1667, mean: [2.0, -5.0], std: [3.1623, 1.0]}
  - {weight: 0.1667, mean: [-4.0, -4.0], std: [1.8, 1.4]}
  - {weight: 0.1667, mean: [6.0, -1.0], std: [1.5, 2.0]}
