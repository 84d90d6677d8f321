"""ONE registry of the hybrid algorithm's local methods (issue 10).

Every module of this package declares ``LOCAL_METHODS``, a tuple of
``companion.planner.local_method.LocalMethodSpec``; the registry imports them all once and
refuses duplicates. Adding a local optimizer is one module here (plus its test): the hybrid
algorithm, ``PlannerConfig``'s ``method`` / ``coverage_method`` choices and ``companion bench
planner`` all read ``local_methods()`` / ``hybrid_methods()``.

Hybrid names: ``"Adaptive"`` (the adaptive step alone, no local method) and ``"A+" + name``
for every registered local method, in name order.
"""

from __future__ import annotations

import importlib
import pkgutil
from types import MappingProxyType
from typing import Mapping

from companion.planner.local_method import LocalMethodSpec

__all__ = ["ADAPTIVE_ONLY", "discover", "local_methods", "hybrid_methods", "local_spec"]

ADAPTIVE_ONLY = "Adaptive"


def discover(package: str, path) -> Mapping[str, LocalMethodSpec]:
    """The specs declared by every module of ``package`` (directories ``path``), by name."""
    found: dict[str, LocalMethodSpec] = {}
    for info in sorted(pkgutil.iter_modules(path), key=lambda i: i.name):
        module = importlib.import_module(f"{package}.{info.name}")
        if "LOCAL_METHODS" not in vars(module):
            raise TypeError(f"{module.__name__} declares no LOCAL_METHODS (a tuple of LocalMethodSpec)")
        for spec in vars(module)["LOCAL_METHODS"]:
            if not isinstance(spec, LocalMethodSpec):
                raise TypeError(f"{module.__name__}.LOCAL_METHODS holds {spec!r}, not a LocalMethodSpec")
            if spec.name in found or spec.hybrid_name == ADAPTIVE_ONLY:
                raise ValueError(f"local method {spec.name!r} registered twice ({module.__name__})")
            found[spec.name] = spec
    return MappingProxyType(dict(sorted(found.items())))


_REGISTRY = discover(__name__, __path__)  # immutable, built once at import from this package's modules


def local_methods() -> Mapping[str, LocalMethodSpec]:
    """Short name (``GD``, ``HB``, ``NE``, ``TM``, ``TRN``, ...) -> spec, in name order."""
    return _REGISTRY


def hybrid_methods() -> tuple[str, ...]:
    """The hybrid algorithm's method names: ``Adaptive`` then ``A+<name>`` per local method."""
    return (ADAPTIVE_ONLY,) + tuple(spec.hybrid_name for spec in _REGISTRY.values())


def local_spec(method: str) -> LocalMethodSpec | None:
    """The local method of hybrid method ``method`` (None for ``Adaptive``); ValueError naming
    the choices for an unknown name."""
    if method == ADAPTIVE_ONLY:
        return None
    for spec in _REGISTRY.values():
        if spec.hybrid_name == method:
            return spec
    raise ValueError(f"unknown method {method!r} (choose from {', '.join(hybrid_methods())})")
