"""Typed configuration helpers: frozen dataclasses built from (YAML) mappings.

``from_dict(cls, data)`` builds the dataclass ``cls``: an unknown key, a value of the wrong type
or outside the range declared in the field's metadata (``{"range": (lo, hi)}`` or
``{"choices": ...}``) is a ``ConfigError`` naming the key (``planner.method``, ...). Nested
dataclass fields take nested mappings. ``load_config_file(path, build)`` reads a YAML file of
sections and builds it, naming the file in every error. ``value_range(lo, hi)`` is the field
metadata of a range. Used by the companion's and the stub's configs.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import types
import typing
from pathlib import Path
from typing import Any, Callable, Literal, TypeVar


from mavwire.errors import InputError
from mavwire.safefile import short
from mavwire.yamlsafe import YamlLimits, load_yaml_file

#: A config file is small: 1 MiB at most.
CONFIG_YAML_LIMITS = YamlLimits(max_bytes=1024 * 1024)

__all__ = ["ConfigError", "from_dict", "Check", "value_range", "load_config_file"]

T = TypeVar("T")


class ConfigError(InputError):
    """A configuration value is missing, unknown, of the wrong type or out of range."""


#: A cross-field check: ``check(obj, prefix)`` raises ``ConfigError`` for a refused combination.
Check = Callable[[Any, str], None]


def value_range(lo: float | None, hi: float | None) -> dict:
    """Field metadata: the value (each value of a tuple) must be within [lo, hi] (None: open)."""
    return {"range": (lo, hi)}


def load_config_file(path: str | Path, build: Callable[[dict], T], limits: YamlLimits | None = None) -> T:
    """``build(mapping)`` of the YAML file ``path`` (empty file: ``{}``), read with the bounded
    loader (``mavwire.yamlsafe``); ``ConfigError`` naming the file if it cannot be read, is not
    YAML within the limits, not a mapping, or ``build`` refuses it."""
    path = Path(path)
    data, _ = load_yaml_file(path, str(path), limits or CONFIG_YAML_LIMITS, ConfigError, kind="config")
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of sections, got {type(data).__name__}")
    try:
        return build(data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    if origin is tuple:
        args = typing.get_args(tp)
        return f"a list of {len(args)} numbers"
    return getattr(tp, "__name__", str(tp))


def _convert(value: Any, tp: Any, key: str, check: Check | None) -> Any:
    """Check ``value`` against the annotation ``tp``; return it in the field's type."""
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if value is None:
            value = {}
        if not isinstance(value, dict):
            raise ConfigError(f"{key}: expected a mapping of settings, got {type(value).__name__}")
        return from_dict(tp, value, prefix=key + ".", check=check)
    if origin is Literal:
        choices = typing.get_args(tp)
        if value not in choices:
            raise ConfigError(f"{key}: expected {_type_name(tp)}, got {short(value)}")
        return value
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _convert(value, arg, key, check)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(errors[0] if errors else f"{key}: invalid value {short(value)}")
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key}: expected {_type_name(tp)}, got {short(value)}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{key}[{i}]", check) for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{key}: expected {_type_name(tp)}, got {len(value)} values")
        return tuple(_convert(v, a, f"{key}[{i}]", check) for i, (v, a) in enumerate(zip(value, args)))
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: expected true or false, got {short(value)}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}: expected an integer, got {short(value)}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key}: expected a number, got {short(value)}")
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f"{key}: expected a finite number, got {short(value)}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {short(value)}")
        return value
    raise ConfigError(f"{key}: unsupported setting type {tp!r}")  # a bug in a dataclass, not input


def _check_metadata(value: Any, meta: typing.Mapping, key: str) -> None:
    if "choices" in meta and value not in meta["choices"]:
        raise ConfigError(
            f"{key}: expected one of {', '.join(map(str, meta['choices']))}, got {short(value)}"
        )
    if "range" in meta:
        lo, hi = meta["range"]
        values = value if isinstance(value, tuple) else (value,)
        for v in values:
            if lo is not None and meta.get("above_min") and not v > lo:
                raise ConfigError(f"{key}: {short(v)} must be above {lo}")
            if lo is not None and v < lo:
                raise ConfigError(f"{key}: {short(v)} is below the minimum {lo}")
            if hi is not None and v > hi:
                raise ConfigError(f"{key}: {short(v)} is above the maximum {hi}")


def from_dict(cls: type, data: typing.Mapping[str, Any], prefix: str = "",
              check: Check | None = None) -> Any:
    """Build the dataclass ``cls`` from a mapping, refusing unknown keys and wrong types.

    ``check(obj, prefix)``, if given, is called on every dataclass built (nested ones too)
    and raises ``ConfigError`` for a combination of values that is refused.
    """
    if not isinstance(data, typing.Mapping):
        raise ConfigError(f"{prefix.rstrip('.') or 'config'}: expected a mapping")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(map(str, data)) - set(fields))
    if unknown:
        close = difflib.get_close_matches(unknown[0], list(fields), n=1)
        known = ", ".join(sorted(fields))
        hint = f"did you mean {close[0]}?" if close else "known: " + (known if len(known) < 200 else known[:197] + "...")
        raise ConfigError(f"{prefix}{unknown[0][:60]}: unknown setting ({hint})")
    kwargs = {}
    for name, value in data.items():
        key = prefix + name
        converted = _convert(value, hints[name], key, check)
        _check_metadata(converted, fields[name].metadata, key)
        kwargs[name] = converted
    try:
        obj = cls(**kwargs)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{prefix.rstrip('.') or 'config'}: {exc}") from exc
    if check is not None:
        check(obj, prefix)
    return obj
