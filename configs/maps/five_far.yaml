# Thesis Test 2 (§2.5.2): five Gaussians whose non-plateau regions do not overlap.
# As in the thesis, the oracle's L comes from the Gaussian at (8, 0) and m from the one at
# (0, -7): L = 1/(20 pi), k = L/m ~ 9.26, which gives Table 2.4 (GD a = 113.42, HB b = 0.2554).
type: gaussian_mixture
bounds: [-12, 12, -12, 12]
components:
  - {weight: 0.2, mean: [8.0, 0.0], std: [1.0, 2.0]}
  - {weight: 0.2, mean: [0.0, -7.0], std: [2.4, 1.3405]}
  - {weight: 0.2, mean: [-6.0, 6.0], std: [1.5, 1.5]}
  - {weight: 0.2, mean: [-7.0, -6.0], std: [2.0, 1.5]}
  - {weight: 0.2, mean: [5.0, 8.0], std: [1.5, 2.0]}
