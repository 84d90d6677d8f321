"""The wire package is shared, not a back door: mavwire imports neither side, and the stub never
imports the companion (issue 10)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), str(path))
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module.split(".")[0])
    return out


def _files(package: str):
    for path in sorted((ROOT / package).rglob("*.py")):
        yield path


@pytest.mark.parametrize("package, forbidden", [("mavwire", {"companion", "sitl_stub"}),
                                                ("sitl_stub", {"companion"}),
                                                ("companion", {"sitl_stub"})])
def test_no_import_across_the_sides(package, forbidden):
    bad = {str(p.relative_to(ROOT)): sorted(_imports(p) & forbidden) for p in _files(package)}
    assert {k: v for k, v in bad.items() if v} == {}


def test_mavwire_depends_on_pymavlink_pyyaml_and_the_standard_library_only():
    import sys

    allowed = {"pymavlink", "fastcrc", "yaml", "mavwire"} | set(sys.stdlib_module_names)
    used = set().union(*(_imports(p) for p in _files("mavwire")))
    assert used - allowed == set()
