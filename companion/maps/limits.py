"""Limits on every map read (issue 14): the ``maps`` section of the companion config.

A map file is refused (``MapError`` naming the file and the limit) when it is not a regular
file, is larger than ``max_file_bytes`` (``max_text_bytes`` for YAML and CSV), takes longer
than ``parse_timeout_s`` to read, parse and check, nests YAML deeper than ``max_yaml_depth``
or uses more than ``max_yaml_aliases`` aliases, has more than ``max_components`` mixture
components or more than ``max_grid_cells`` grid cells. Defaults hold every map of the thesis
with room to spare and refuse the hostile ones fast.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from companion.errors import InputError
from mavwire.yamlsafe import YamlLimits

__all__ = ["MapLimits"]


@dataclass(frozen=True)
class MapLimits:
    """Bounds on one map read (units in the names)."""

    max_file_bytes: int = field(default=256 * 1024 * 1024, metadata={"range": (1, None)})
    max_text_bytes: int = field(default=16 * 1024 * 1024, metadata={"range": (1, None)})
    max_components: int = field(default=10_000, metadata={"range": (1, None)})
    max_grid_cells: int = field(default=25_000_000, metadata={"range": (16, None)})
    max_yaml_depth: int = field(default=64, metadata={"range": (4, 10_000)})
    max_yaml_aliases: int = field(default=100, metadata={"range": (0, None)})
    parse_timeout_s: float = field(default=10.0, metadata={"range": (0.01, 3600.0)})
    # A map whose mass inside its bounds is below this fraction of its total is refused.
    min_mass_in_bounds: float = field(default=1e-3, metadata={"range": (0.0, 1.0)})

    def __post_init__(self):
        for name in ("max_file_bytes", "max_text_bytes", "max_components", "max_grid_cells", "max_yaml_depth"):
            if getattr(self, name) < 1:
                raise InputError(f"maps.{name}: must be at least 1, got {getattr(self, name)!r}")
        if not self.parse_timeout_s > 0:
            raise InputError(f"maps.parse_timeout_s: must be positive, got {self.parse_timeout_s!r}")

    def yaml(self) -> YamlLimits:
        """The YAML limits of a map file."""
        return YamlLimits(
            max_bytes=self.max_text_bytes,
            max_depth=self.max_yaml_depth,
            max_aliases=self.max_yaml_aliases,
            max_nodes=max(1000, 20 * self.max_components + 1000),
            max_items=max(1000, self.max_components),  # a components list longer than this is refused before it is built
            timeout_s=self.parse_timeout_s,
        )
