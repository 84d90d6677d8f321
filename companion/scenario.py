"""Scenarios: what a flight surveys and where it starts (``configs/scenarios/*.yaml``).

```yaml
name: test3_six_near_a
start: [-9.0, 9.0]                 # (north, east) where the survey starts; the stub spawns there
map: ../maps/six_near.yaml         # a map file, relative to the scenario file, or
random_map: {seed: 4, components: 15, bounds: [-15, 15, -15, 15]}   # the Test 4 protocol, or
waypoints: [[-3, -4], [-2, -3]]    # a fixed path instead of the planner (flight Tests 1, 2)
companion:                         # overrides of the companion configuration (same sections)
  mission: {duration_s: 90}
```

``load_scenario`` validates it all (``InputError`` naming the file and key) and merges the
``companion`` overrides over a base configuration dictionary.
"""

from __future__ import annotations

import importlib.resources
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from companion.config import CompanionConfig, ConfigError, from_dict
from companion.errors import InputError
from companion.maps import GaussianMixture, check_map, load_map, random_mixture
from mavwire.safefile import short
from mavwire.yamlsafe import YamlLimits, load_yaml_file

__all__ = ["Scenario", "load_scenario", "builtin_path", "merge"]

MAX_WAYPOINTS = 100_000
SCENARIO_YAML_LIMITS = YamlLimits(max_bytes=4 * 1024 * 1024)
# "stub": the SITL stub's side of the scenario (airframe, wind, home), read by testkit, not here
_KEYS = {"name", "description", "start", "map", "random_map", "waypoints", "companion", "stub"}


def builtin_path(*parts: str) -> Path:
    """A file shipped in ``configs/`` (package data), e.g. ``builtin_path("maps", "default.yaml")``."""
    return Path(str(importlib.resources.files("companion.configs").joinpath(*parts)))


@dataclass
class Scenario:
    name: str
    start: np.ndarray | None  # (north, east)
    umap: Any | None  # the map surveyed, or None for a fixed path
    waypoints: np.ndarray | None  # (N, 2) fixed path, or None for the planner
    config: CompanionConfig
    source: str
    pending_map: Any = None  # a georeferenced map placed from the vehicle's home (geo.PendingMap)


def merge(base: dict, override: dict) -> dict:
    """Recursive dictionary merge: ``override`` wins, sections merge key by key."""
    out = dict(base)
    for k, v in override.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = merge(out[k], v)
        else:
            out[k] = v
    return out


def _pair(value, what: str) -> np.ndarray:
    if not (isinstance(value, (list, tuple)) and len(value) == 2):
        raise InputError(f"{what}: expected [north, east], got {short(value)}")
    try:
        arr = np.array([float(v) for v in value])
    except (TypeError, ValueError):
        raise InputError(f"{what}: expected two numbers, got {short(value)}") from None
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{what}: not finite: {short(value)}")
    return arr


def _random_map(spec, what: str) -> GaussianMixture:
    if not isinstance(spec, dict):
        raise InputError(f"{what}: expected a mapping with seed, components, bounds")
    unknown = set(map(str, spec)) - {"seed", "components", "bounds"}
    if unknown:
        raise InputError(f"{what}: unknown key {short(sorted(unknown)[0])}")
    seed, n = spec.get("seed", 0), spec.get("components", 15)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError(f"{what}.seed: expected a non-negative integer, got {short(seed)}")
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 1000:
        raise InputError(f"{what}.components: expected an integer in 1..1000, got {short(n)}")
    bounds = spec.get("bounds", [-15, 15, -15, 15])
    if not (isinstance(bounds, list) and len(bounds) == 4
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in bounds)):
        raise InputError(f"{what}.bounds: expected 4 numbers [north_min, north_max, east_min, east_max], got {short(bounds)}")
    gm = random_mixture(n, np.random.default_rng(seed))
    try:
        return check_map(GaussianMixture(gm.weights, gm.means, gm.covariances, tuple(bounds)), f"{what}.bounds")
    except InputError as exc:
        raise InputError(f"{what}.bounds: {exc}") from None


def load_scenario(path, base_config: dict | None = None) -> Scenario:
    """Read and validate a scenario file; ``base_config`` is the companion YAML as a dict."""
    path = Path(path)
    data, _ = load_yaml_file(path, str(path), SCENARIO_YAML_LIMITS, InputError, empty_ok=False, kind="scenario")
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a mapping (name, start, map | random_map | waypoints, companion)")
    unknown = set(map(str, data)) - _KEYS
    if unknown:
        raise InputError(f"{path}: unknown key {short(sorted(unknown)[0])} (known: {', '.join(sorted(_KEYS))})")
    sources = [k for k in ("map", "random_map", "waypoints") if k in data]
    if len(sources) != 1:
        raise InputError(f"{path}: give exactly one of map, random_map or waypoints (got {sources or 'none'})")
    where = str(path)
    overrides = data.get("companion") or {}
    if not isinstance(overrides, dict):
        raise InputError(f"{where}: companion: expected a mapping of configuration sections")
    try:
        config = from_dict(CompanionConfig, merge(base_config or {}, overrides))
    except ConfigError as exc:
        raise InputError(f"{where}: companion.{exc}") from exc
    start = _pair(data["start"], f"{where}: start") if "start" in data else None
    umap = waypoints = pending = None
    if "map" in data:
        if not isinstance(data["map"], str):
            raise InputError(f"{where}: map: expected a file name")
        try:
            map_path = path.parent / data["map"]
            if map_path.suffix.lower() in (".tif", ".tiff", ".geojson", ".json"):
                from companion.geo.vehicle_home import PendingMap

                pending = PendingMap(map_path)
                pending.check()  # read and checked now; placed from the vehicle's home at connect
            else:
                umap = load_map(map_path, config.maps)
        except InputError as exc:
            raise InputError(f"{where}: map: {exc}") from exc
    elif "random_map" in data:
        umap = _random_map(data["random_map"], f"{where}: random_map")
    else:
        pts = data["waypoints"]
        if not isinstance(pts, list) or not pts:
            raise InputError(f"{where}: waypoints: expected a non-empty list of [north, east]")
        if len(pts) > MAX_WAYPOINTS:
            raise InputError(f"{where}: waypoints: {len(pts)} points is more than the {MAX_WAYPOINTS} allowed")
        waypoints = np.array([_pair(p, f"{where}: waypoints[{i}]") for i, p in enumerate(pts)])
    name = data.get("name", path.stem)
    if not isinstance(name, str):
        raise InputError(f"{where}: name: expected a string")
    if umap is not None and start is not None:
        b = umap.bounds
        if not (b[0] <= start[0] <= b[1] and b[2] <= start[1] <= b[3]):
            raise InputError(f"{where}: start {start.tolist()} is outside the map bounds {list(b)}")
    return Scenario(name, start, umap, waypoints, config, where, pending)
