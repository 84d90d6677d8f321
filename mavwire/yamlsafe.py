"""One bounded YAML loader for every file a user writes (maps, configs, scenarios, waypoints).

``yaml.safe_load`` on outside input can hang (billion-laughs aliases), recurse until a
``RecursionError`` (thousands of nested brackets) or build a value whose ``repr`` is huge.
``load_yaml_file`` / ``load_yaml_text`` refuse, with one line naming the file:

* files that are not regular files or larger than ``max_bytes`` (``mavwire.safefile``);
* nesting deeper than ``max_depth``, more than ``max_aliases`` aliases, a list or mapping of
  more than ``max_items`` items, a document that would expand (aliases followed) to more than
  ``max_nodes`` nodes, a recursive alias: all found in one pass over the parser's events
  (libyaml's when installed) before any value is built;
* parsing that takes longer than ``timeout_s`` (checked every 1024 events);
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

from mavwire.errors import InputError
from mavwire.safefile import FileStamp, read_regular_file

__all__ = ["YamlLimits", "load_yaml_text", "load_yaml_file"]


@dataclass(frozen=True)
class YamlLimits:
    """Bounds on one YAML document (SPEC: issue 14); every field is configurable."""

    max_bytes: int = field(default=16 * 1024 * 1024, metadata={"range": (1, None)})
    max_depth: int = field(default=64, metadata={"range": (1, 10_000)})
    max_aliases: int = field(default=100, metadata={"range": (0, None)})
    max_nodes: int = field(default=2_000_000, metadata={"range": (1, None)})
    max_items: int = field(default=100_000, metadata={"range": (1, None)})  # per list or mapping
    timeout_s: float = field(default=2.0, metadata={"range": (0.001, None)})


class _Refused(Exception):
    """A limit of ``YamlLimits`` was hit (the message says which)."""


_Fast = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml's parser when it is there


class _Loader(_Fast):  # type: ignore[misc, valid-type]
    """The safe loader (libyaml's parser when available) used once the limits were checked."""


# YAML 1.1 reads 1e-3 (no dot) as a string; users mean a number (as YAML 1.2 reads it).
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float", re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"), list("-+0123456789")
)

_STD = "tag:yaml.org,2002:"
_MERGE = _STD + "merge"
_COLLECTION_TAGS = (None, "!", _STD + "seq", _STD + "map")
_MERGE_KEY = object()  # the key "<<" of a merge


class _Frame:
    """An open list or mapping while the events are read."""

    __slots__ = ("value", "anchor", "size", "items", "per_item", "key", "has_key", "merges")

    def __init__(self, value, anchor, per_item):
        self.value, self.anchor, self.per_item = value, anchor, per_item
        self.size, self.items, self.key, self.has_key, self.merges = 1, 0, None, False, []


def _build(text: str, limits: YamlLimits, deadline: float) -> Any:
    """The document, built in one pass over the parser's events (libyaml's when installed)
    with every limit checked before anything grows: depth, aliases, items per collection,
    and the size with every alias followed (a billion-laughs document is never expanded)."""
    loader = _Loader("")
    constructor = yaml.constructor.SafeConstructor()
    stack: list[_Frame] = []
    anchors: dict[str, tuple[Any, int]] = {}
    aliases = 0
    root: list = []

    def add(value, size: int, tag: str | None = None) -> None:
        if not stack:
            if size > limits.max_nodes:
                raise _Refused(f"expands to more than {limits.max_nodes} values (aliases followed)")
            root.append(value)
            return
        top = stack[-1]
        top.size += size
        top.items += 1
        if top.size > limits.max_nodes:
            raise _Refused(f"expands to more than {limits.max_nodes} values (aliases followed)")
        if top.items > limits.max_items * top.per_item:
            raise _Refused(f"a list or mapping of more than {limits.max_items} items")
        if top.per_item == 1:
            top.value.append(value)
        elif not top.has_key:
            top.key, top.has_key = (_MERGE_KEY if tag == _MERGE else value), True
        else:
            top.has_key = False
            if top.key is _MERGE_KEY:
                top.merges.append(value)
                return
            try:
                top.value[top.key] = value
            except TypeError:
                raise _Refused("a mapping key that is a list or mapping") from None

    for n, ev in enumerate(yaml.parse(text, Loader=_Loader)):
        if n & 0x3FF == 0 and time.monotonic() > deadline:
            raise _Refused(f"parsing took longer than {limits.timeout_s:g} s")
        if isinstance(ev, yaml.ScalarEvent):
            tag = ev.tag if ev.tag not in (None, "!") else loader.resolve(yaml.ScalarNode, ev.value, ev.implicit)
            if tag == _STD + "str":
                value = ev.value
            elif tag == _MERGE:
                value = None
            else:
                value = constructor.construct_object(yaml.ScalarNode(tag, ev.value, ev.start_mark, ev.end_mark, ev.style))
            if ev.anchor:
                anchors[ev.anchor] = (value, 1)
            add(value, 1, tag)
        elif isinstance(ev, yaml.AliasEvent):
            aliases += 1
            if aliases > limits.max_aliases:
                raise _Refused(f"more than {limits.max_aliases} aliases (*name)")
            if ev.anchor not in anchors:
                raise _Refused(f"alias *{str(ev.anchor)[:40]} refers to an unknown or enclosing anchor (a recursive alias)")
            add(*anchors[ev.anchor])
        elif isinstance(ev, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
            if ev.tag not in _COLLECTION_TAGS:
                raise _Refused(f"tag {str(ev.tag)[:40]} is not allowed")
            if len(stack) >= limits.max_depth:
                raise _Refused(f"nested deeper than {limits.max_depth} levels")
            if ev.anchor:
                anchors.pop(ev.anchor, None)  # an alias to it from inside would be recursive
            seq = isinstance(ev, yaml.SequenceStartEvent)
            stack.append(_Frame([] if seq else {}, ev.anchor, 1 if seq else 2))
        elif isinstance(ev, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
            frame = stack.pop()
            value = frame.value
            for merged in frame.merges:  # "<<: *base" or "<<: [*a, *b]": explicit keys win
                for part in (merged if isinstance(merged, list) else [merged]):
                    if not isinstance(part, dict):
                        raise _Refused("a merge key (<<) whose value is not a mapping")
                    for k, v in part.items():
                        value.setdefault(k, v)
            if frame.anchor:
                anchors[frame.anchor] = (value, frame.size)
            add(value, frame.size)
    if len(root) > 1:
        raise _Refused(f"{len(root)} documents in one file (expected one)")
    return root[0] if root else None


def _one_line(text: str, limit: int = 160) -> str:
    line = " ".join(str(text).split())
    return line if len(line) <= limit else line[: limit - 3] + "..."


def load_yaml_text(text: str, what: str, limits: YamlLimits | None = None, error: type = InputError) -> Any:
    """Parse one YAML document from ``text`` within ``limits``; raises ``error`` naming ``what``."""
    limits = limits or YamlLimits()
    deadline = time.monotonic() + limits.timeout_s
    try:
        doc = _build(text, limits, deadline)
        if time.monotonic() > deadline:
            raise _Refused(f"parsing took longer than {limits.timeout_s:g} s")
        return doc
    except _Refused as exc:
        raise error(f"{what}: refused YAML: {exc}") from None
    except yaml.YAMLError as exc:
        if "flow level" in str(exc) or "nesting" in str(exc):  # libyaml's own depth limit (1000)
            raise error(f"{what}: refused YAML: nested deeper than {limits.max_depth} levels") from None
        raise error(f"{what}: not valid YAML ({_one_line(str(exc).splitlines()[0] if str(exc) else type(exc).__name__)})") from None
    except RecursionError:
        raise error(f"{what}: refused YAML: nested too deeply") from None
    except MemoryError:
        raise error(f"{what}: refused YAML: too large to hold in memory") from None
    except Exception as exc:  # e.g. an integer of 100,000 digits (ValueError): refused, never a traceback
        raise error(f"{what}: not valid YAML ({type(exc).__name__}: {_one_line(exc)})") from None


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
