"""Generated hostile cases (issue 14): seeded YAML trees, mutated maps, mutated ``.npy`` files.

``generated_cases(n, seed)`` gives ``3 n`` cases, all through ``companion plan``; a generated
input may happen to be a valid map, which ``plan`` then plans (``Case.may_accept``).
"""

from __future__ import annotations

import numpy as np

from testkit.hostile_cases import GOOD_MAP, Case, entry, npy_bytes

__all__ = ["generated_cases"]


def _random_tree(rng: np.random.Generator, depth: int = 0):
    r = rng.integers(0, 10)
    if depth > 4 or r < 4:
        return rng.choice(np.array([1, -1.5, 0, 1e308, -1e-320, "x", True, None, ".nan", "[", "*a"], dtype=object))
    if r < 7:
        return [_random_tree(rng, depth + 1) for _ in range(rng.integers(0, 4))]
    keys = ["type", "bounds", "components", "weight", "mean", "std", "cov", "file", "mission", "planner", "zz"]
    return {str(rng.choice(keys)): _random_tree(rng, depth + 1) for _ in range(rng.integers(0, 4))}


def _mutate(data: bytes, rng: np.random.Generator, n: int) -> bytes:
    b = bytearray(data)
    for _ in range(n):
        op = rng.integers(0, 3)
        i = int(rng.integers(0, max(1, len(b))))
        if op == 0 and b:
            del b[i : i + int(rng.integers(1, 8))]
        elif op == 1:
            b[i:i] = bytes(rng.integers(0, 256, int(rng.integers(1, 6)), dtype=np.uint8))
        elif b:
            b[i] = int(rng.integers(0, 256))
    return bytes(b)


def generated_cases(n: int = 60, seed: int = 0) -> list[Case]:
    """``n`` generated cases per kind (YAML trees, mutated maps, mutated .npy), all via ``plan``."""
    import yaml

    rng = np.random.default_rng(seed)
    cases = []
    good_npy = npy_bytes(np.random.default_rng(1).random((8, 8)))
    for i in range(n):
        tree = {"type": "gaussian_mixture", "components": _random_tree(rng)} if i % 2 else _random_tree(rng)
        text = yaml.safe_dump(tree, default_flow_style=bool(i % 3))
        cases.append(Case("generated", f"tree{i:03d}", (("m.yaml", text),), entry("map", "{dir}/m.yaml", "plan"),
                          ("m.yaml",), may_accept=True))
        mutated = _mutate(GOOD_MAP.encode(), rng, int(rng.integers(1, 6)))
        cases.append(Case("generated", f"mutated_map{i:03d}", (("m.yaml", mutated),),
                          entry("map", "{dir}/m.yaml", "plan"), ("m.yaml",), may_accept=True))
        cases.append(Case("generated", f"mutated_npy{i:03d}", (("g.npy", _mutate(good_npy, rng, int(rng.integers(1, 4)))),
                                                                ("g.yaml", "bounds: [0, 7, 0, 7]\n")),
                          entry("map", "{dir}/g.npy", "plan"), ("g.npy",), may_accept=True))
    return cases
