"""The house (issue 10): no module over 400 lines, no import circle, the layers as drawn.

The planner and the follower never import each other nor the I/O layers; the product never
imports the test kit except `companion bench` (the CLI module that lists the benchmarks loads
them by name) and `companion demo` (which launches the stub as a user would).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("companion", "mavwire", "sitl_stub", "testkit")
MAX_LINES = 400


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


MODULES = _modules()


def _imported(name: str, path: Path) -> set[str]:
    """The project modules ``name`` imports at module level (lazy imports inside functions
    do not make a circle at import time, but are listed for the layer checks separately)."""
    tree = ast.parse(path.read_text(), str(path))
    pkg = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in tree.body:
        mods = []
        if isinstance(node, ast.Import):
            mods = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            mods = [base] + [f"{base}.{a.name}" for a in node.names]
        for m in mods:
            while m and m not in MODULES:
                m = m.rpartition(".")[0]
            if m and m != name:
                found.add(m)
    return found


def _all_imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), str(path))
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module)
    return out


def test_no_module_over_400_lines():
    long = {name: n for name, p in MODULES.items() if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert long == {}


def test_no_import_circle_at_module_level():
    graph = {name: _imported(name, path) for name, path in MODULES.items()}
    # a package importing its own submodules (re-exports) is not a circle with them
    graph = {n: {m for m in deps if not m.startswith(n + ".")} for n, deps in graph.items()}
    state: dict[str, int] = {}
    cycles = []

    def visit(n, stack):
        state[n] = 1
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 1:
                cycles.append(stack[stack.index(m):] + [m])
            elif m not in state:
                visit(m, stack)
        stack.pop()
        state[n] = 2

    for n in sorted(graph):
        if n not in state:
            visit(n, [])
    assert cycles == []


@pytest.mark.parametrize("package, forbidden", [
    ("companion.planner", ("companion.follower", "companion.mavlink_io", "companion.mission", "companion.cli")),
    ("companion.follower", ("companion.planner", "companion.mavlink_io", "companion.mission", "companion.cli")),
    ("companion.sensor", ("companion.planner", "companion.follower", "companion.mavlink_io", "companion.mission")),
    ("companion.mavlink_io", ("companion.mission", "companion.planner", "companion.follower", "companion.cli")),
])
def test_pure_layers_do_not_reach_up(package, forbidden):
    bad = {}
    for name, path in MODULES.items():
        if name == package or name.startswith(package + "."):
            hits = sorted(m for m in _all_imports(path) if m.startswith(forbidden))
            if hits:
                bad[name] = hits
    assert bad == {}


def test_the_product_reaches_the_test_kit_only_through_bench_and_demo():
    allowed = {"companion.cli.main", "companion.cli.demo"}
    bad = {n: sorted(m for m in _all_imports(p) if m.startswith("testkit"))
           for n, p in MODULES.items() if n.startswith("companion") and n not in allowed}
    assert {k: v for k, v in bad.items() if v} == {}
