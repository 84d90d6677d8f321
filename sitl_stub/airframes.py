"""Airframes of the stub: PX4-like multicopters from a YAML file each (``sitl_stub/airframes/``).

An airframe file is a partial stub config: optional ``name`` and ``description`` and the
``vehicle`` and ``control`` sections of ``configs/vehicle.yaml`` (mass, inertia, rotors, drag;
the attitude and rate gains and limits that give the frame its attitude time constant).
``sitl-stub --airframe NAME`` picks a shipped one, ``--vehicle FILE`` reads one written by
hand; any key it leaves out keeps the default (PX4 SIH quadx, ``sih_quadx``).
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from mavwire.typed_config import CONFIG_YAML_LIMITS, ConfigError
from mavwire.yamlsafe import load_yaml_file, load_yaml_text

__all__ = ["DEFAULT_AIRFRAME", "Airframe", "airframe_names", "load_airframe", "read_vehicle_file"]

DEFAULT_AIRFRAME = "sih_quadx"
_SECTIONS = ("vehicle", "control")


@dataclass(frozen=True)
class Airframe:
    """One frame: its name, a one-line description and its config sections (plain mappings)."""

    name: str
    description: str
    sections: dict


def _folder():
    return resources.files("sitl_stub") / "airframes"


def airframe_names() -> list[str]:
    """Names of the shipped airframes, sorted (the default first)."""
    names = sorted(p.name[:-5] for p in _folder().iterdir() if p.name.endswith(".yaml"))
    return sorted(names, key=lambda n: n != DEFAULT_AIRFRAME)


def load_airframe(name: str) -> Airframe:
    """A shipped airframe by name; an unknown name is a ``ConfigError`` listing the known."""
    names = airframe_names()
    if name not in names:
        raise ConfigError(f"--airframe: unknown airframe {name!r} (known: {', '.join(names)})")
    path = _folder() / f"{name}.yaml"
    return _parse(path.read_text(encoding="utf-8"), f"airframe {name}", name)


def read_vehicle_file(path: str | Path) -> Airframe:
    """An airframe written by hand (same format as the shipped ones)."""
    path = Path(path)
    data, _ = load_yaml_file(path, str(path), CONFIG_YAML_LIMITS, ConfigError, kind="vehicle")
    return _check(data, str(path), path.stem)


def _parse(text: str, where: str, default_name: str) -> Airframe:
    return _check(load_yaml_text(text, where, CONFIG_YAML_LIMITS, ConfigError), where, default_name)


def _check(data, where: str, default_name: str) -> Airframe:
    """The airframe of a parsed YAML document (bounded reads: ``mavwire.yamlsafe``)."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a mapping, got {type(data).__name__}")
    unknown = sorted(set(map(str, data)) - {"name", "description", *_SECTIONS})
    if unknown:
        raise ConfigError(f"{where}: {unknown[0]}: unknown key (known: name, description, "
                          f"{', '.join(_SECTIONS)})")
    sections: dict[str, Any] = {}
    for key in _SECTIONS:
        value = data.get(key, {})
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: {key}: expected a mapping, got {type(value).__name__}")
        sections[key] = dict(value)
    name, description = data.get("name", default_name), data.get("description", "")
    for key, value in (("name", name), ("description", description)):
        if not isinstance(value, str):
            raise ConfigError(f"{where}: {key}: expected text, got {type(value).__name__}")
    return Airframe(name, description, sections)
