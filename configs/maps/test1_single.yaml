# Thesis Test 1 (§2.5.1): one Gaussian at the origin, Sigma = diag(1, 4) (SPEC §4 erratum:
# the text says diag(1, 5); its own Table 2.3 is computed with diag(1, 4)).
# Starts used by the thesis: (-1.5, 2) and (-5, -5).
type: gaussian_mixture
bounds: [-10, 10, -10, 10]
components:
  - {weight: 1.0, mean: [0.0, 0.0], std: [1.0, 2.0]}
