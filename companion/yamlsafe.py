"""One bounded YAML loader for every file a user writes (maps, configs, scenarios, waypoints).

``yaml.safe_load`` on outside input can hang (billion-laughs aliases), recurse until a
``RecursionError`` (thousands of nested brackets) or build a value whose ``repr`` is huge.
``load_yaml_file`` / ``load_yaml_text`` refuse, with one line naming the file:

* files that are not regular files or larger than ``max_bytes`` (``companion.safefile``);
* nesting deeper than ``max_depth``, more than ``max_aliases`` aliases, a document that would
  expand (aliases followed) to more than ``max_nodes`` nodes, a recursive alias;
* parsing that takes longer than ``timeout_s`` (checked at every node);
* anything the YAML parser or safe constructor refuses, whatever the exception.

Numbers in exponent form without a dot (``1e-3``) are numbers, as in YAML 1.2.
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from companion.errors import InputError
from companion.safefile import FileStamp, read_regular_file

__all__ = ["YamlLimits", "load_yaml_text", "load_yaml_file"]


@dataclass(frozen=True)
class YamlLimits:
    """Bounds on one YAML document (SPEC: issue 14); every field is configurable."""

    max_bytes: int = field(default=16 * 1024 * 1024, metadata={"range": (1, None)})
    max_depth: int = field(default=64, metadata={"range": (1, 10_000)})
    max_aliases: int = field(default=100, metadata={"range": (0, None)})
    max_nodes: int = field(default=2_000_000, metadata={"range": (1, None)})
    timeout_s: float = field(default=2.0, metadata={"range": (0.001, None)})


class _Refused(Exception):
    """A limit of ``YamlLimits`` was hit (the message says which)."""


class _BoundedLoader(yaml.SafeLoader):
    """SafeLoader whose composer counts depth, aliases and time at every node."""

    def __init__(self, stream, limits: YamlLimits, deadline: float):
        super().__init__(stream)
        self._limits = limits
        self._deadline = deadline
        self._depth = 0
        self._aliases = 0
        self._nodes = 0

    def compose_node(self, parent, index):
        lim = self._limits
        self._nodes += 1
        if self._nodes & 0xFF == 0 and time.monotonic() > self._deadline:
            raise _Refused(f"parsing took longer than {lim.timeout_s:g} s")
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > lim.max_aliases:
                raise _Refused(f"more than {lim.max_aliases} aliases (*name)")
        self._depth += 1
        if self._depth > lim.max_depth:
            raise _Refused(f"nested deeper than {lim.max_depth} levels")
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


# YAML 1.1 reads 1e-3 (no dot) as a string; users mean a number (as YAML 1.2 reads it).
_BoundedLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float", re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"), list("-+0123456789")
)


def _expanded_size(root, limit: int) -> int:
    """Nodes of the document with every alias followed; refuses cycles and sizes over ``limit``."""
    sizes: dict[int, int] = {}
    active: set[int] = set()

    def size(node) -> int:
        key = id(node)
        if key in sizes:
            return sizes[key]
        if key in active:
            raise _Refused("a recursive alias (a value that contains itself)")
        active.add(key)
        n = 1
        if isinstance(node, yaml.SequenceNode):
            for child in node.value:
                n += size(child)
        elif isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                n += size(k) + size(v)
        active.discard(key)
        if n > limit:
            raise _Refused(f"expands to more than {limit} values (aliases followed)")
        sizes[key] = n
        return n

    return size(root)


def _one_line(text: str, limit: int = 160) -> str:
    line = " ".join(str(text).split())
    return line if len(line) <= limit else line[: limit - 3] + "..."


def load_yaml_text(text: str, what: str, limits: YamlLimits | None = None, error: type = InputError) -> Any:
    """Parse one YAML document from ``text`` within ``limits``; raises ``error`` naming ``what``."""
    limits = limits or YamlLimits()
    deadline = time.monotonic() + limits.timeout_s
    loader = _BoundedLoader(text, limits, deadline)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _expanded_size(node, limits.max_nodes)
        if time.monotonic() > deadline:
            raise _Refused(f"parsing took longer than {limits.timeout_s:g} s")
        return loader.construct_document(node)
    except _Refused as exc:
        raise error(f"{what}: refused YAML: {exc}") from None
    except yaml.YAMLError as exc:
        raise error(f"{what}: not valid YAML ({_one_line(str(exc).splitlines()[0] if str(exc) else type(exc).__name__)})") from None
    except RecursionError:
        raise error(f"{what}: refused YAML: nested too deeply") from None
    except MemoryError:
        raise error(f"{what}: refused YAML: too large to hold in memory") from None
    except Exception as exc:  # e.g. an integer of 100,000 digits (ValueError): refused, never a traceback
        raise error(f"{what}: not valid YAML ({type(exc).__name__}: {_one_line(exc)})") from None
    finally:
        loader.dispose()


def load_yaml_file(path, what: str | None = None, limits: YamlLimits | None = None,
                   error: type = InputError, empty_ok: bool = True, kind: str = "") -> tuple[Any, FileStamp]:
    """Read ``path`` (a regular file of at most ``limits.max_bytes``) and parse it as YAML.

    Returns ``(document, stamp)``; an empty document is ``None`` (or refused if not ``empty_ok``)."""
    limits = limits or YamlLimits()
    path = Path(path)
    what = what or str(path)
    data, stamp = read_regular_file(path, limits.max_bytes, what, error, kind)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise error(f"{what}: not a UTF-8 text file") from None
    if not text.strip():
        if empty_ok:
            return None, stamp
        raise error(f"{what}: the file is empty")
    return load_yaml_text(text, what, limits, error), stamp
