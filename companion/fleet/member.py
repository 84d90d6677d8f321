"""A fleet member in a flight (issue 18): its config file, then its node, bus, runner and source.

``load_fleet_file`` reads ``companion run --fleet FILE`` (the ``fleet`` section's keys, at the
top level or under ``fleet:``; bounded YAML; a wrong key, type or range is a ``ConfigError``
naming the file and the key). ``FleetMember`` opens the Zenoh session, builds the
``FleetNode``, the ``FleetRunner`` thread and the ``FleetAirspace`` (take-off, transit and
landing rules), and makes the survey's waypoint source
(``make_source``) and separation source; ``close(log_dir)`` writes ``fleet.json``.
"""

from __future__ import annotations

from pathlib import Path

from mavwire.typed_config import CONFIG_YAML_LIMITS, ConfigError, from_dict
from mavwire.yamlsafe import load_yaml_file
from companion.fleet.airspace import FleetAirspace
from companion.fleet.node import FleetNode, next_map_version
from companion.fleet.runner import FleetRunner
from companion.fleet.settings import FleetConfig
from companion.fleet.source import FleetWaypoints

__all__ = ["load_fleet_file", "FleetMember"]


def load_fleet_file(path: str | Path, base: FleetConfig | None = None) -> FleetConfig:
    """The ``FleetConfig`` of ``path`` over ``base`` (module docstring); needs ``vehicle_id`` >= 1."""
    path = Path(path)
    data, _ = load_yaml_file(path, str(path), CONFIG_YAML_LIMITS, ConfigError, kind="fleet config")
    data = {} if data is None else data
    if isinstance(data, dict) and set(data) == {"fleet"}:
        data = data["fleet"]
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of fleet keys, got {type(data).__name__}")
    merged = dict(vars(base or FleetConfig()))
    merged.update(data)
    try:
        cfg = from_dict(FleetConfig, merged, "fleet.")
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    if cfg.vehicle_id < 1:
        raise ConfigError(f"{path}: fleet.vehicle_id: a fleet member needs an id from 1 to 65535")
    return cfg


class FleetMember:
    """One companion's part of the fleet (module docstring)."""

    def __init__(self, cfg: FleetConfig, umap, planner_config, *, altitude_m: float, bus=None) -> None:
        if bus is None:
            from companion.fleet.zenoh_bus import ZenohBus

            bus = ZenohBus(cfg)
        self.cfg = cfg
        self.planner_config = planner_config
        self.umap = umap
        self.node = FleetNode(cfg, bus, umap, altitude_m=altitude_m, map_version=next_map_version(umap, -1))  # a late joiner: the file's
        self.runner = FleetRunner(self.node)
        self.airspace = FleetAirspace(self.node, min_separation_m=cfg.min_separation_m,
                                      separation_buffer_m=cfg.separation_buffer_m)  # take-off, transit, landing
        self.source: FleetWaypoints | None = None
        self.runner.start()

    def make_source(self, start) -> FleetWaypoints:
        self.node.observe(start)
        self.source = FleetWaypoints(self.node, self.umap, self.planner_config, start,
                                     claim_radius_m=self.cfg.claim_radius_m,
                                     min_separation_m=self.cfg.min_separation_m,
                                     separation_buffer_m=self.cfg.separation_buffer_m)
        return self.source

    def close(self, log_dir: str | Path | None = None) -> None:
        self.runner.close(log_dir)
