# Thesis Test 3 (§2.5.3, Fig. 2.2): six overlapping Gaussians, two of them almost on top of
# each other near (-5, 6). The oracle gives k = L/m = 10 (L from the narrow Gaussian at (4, 4),
# m from the wide one at (2, -5)), the ratio behind the thesis's Table 2.5.
type: gaussian_mixture
bounds: [-10, 10, -10, 10]
components:
  - {weight: 0.1667, mean: [-5.0, 6.0], std: [1.3, 1.6]}
  - {weight: 0.1667, mean: [-5.6, 6.9], std: [1.2, 1.0]}
  - {weight: 0.1667, mean: [4.0, 4.0], std: [1.0, 1.7783]}
  - {weight: 0.1667, mean: [2.0, -5.0], std: [3.1623, 1.0]}
  - {weight: 0.1667, mean: [-4.0, -4.0], std: [1.8, 1.4]}
  - {weight: 0.1667, mean: [6.0, -1.0], std: [1.5, 2.0]}
