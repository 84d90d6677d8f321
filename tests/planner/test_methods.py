"""The registry of local methods: one module declares a method, everything else follows."""

import sys
import textwrap

import numpy as np
import pytest

from companion.config import ConfigError, CompanionConfig, PlannerConfig, from_dict
from companion.maps import GaussianMixture
from companion.planner import METHODS, maximize
from companion.planner.local_method import LocalMethod, LocalMethodSpec
from companion.planner.methods import discover, hybrid_methods, local_methods, local_spec


def test_registry_holds_the_thesis_methods_and_ours():
    assert list(local_methods()) == ["GD", "HB", "NE", "TM", "TRN"]
    assert hybrid_methods() == ("Adaptive", "A+GD", "A+HB", "A+NE", "A+TM", "A+TRN")
    assert set(METHODS) == set(hybrid_methods())
    assert local_spec("Adaptive") is None and local_spec("A+TM").name == "TM"


def test_config_choices_come_from_the_registry():
    cfg = from_dict(CompanionConfig, {"planner": {"method": "A+NE", "coverage_method": "A+GD"}})
    assert (cfg.planner.method, cfg.planner.coverage_method) == ("A+NE", "A+GD")
    for key in ("method", "coverage_method"):
        with pytest.raises(ConfigError) as err:
            from_dict(CompanionConfig, {"planner": {key: "A+XYZ"}})
        msg = str(err.value)
        assert f"planner.{key}" in msg and "A+XYZ" in msg
        assert all(name in msg for name in hybrid_methods())
    with pytest.raises(ValueError, match="planner.method"):  # refused when built, not at survey start
        PlannerConfig(method="A+XYZ")


def test_unknown_method_for_the_optimizer_lists_the_choices():
    gm = GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[1.0, 1.0]])
    with pytest.raises(ValueError, match="A\\+TRN"):
        maximize(gm, [1.0, 1.0], "A+XYZ")


@pytest.mark.parametrize("method", hybrid_methods())
def test_every_registered_method_climbs_to_the_peak(method):
    gm = GaussianMixture.from_std([1.0], [[1.0, -2.0]], [[1.5, 2.5]])
    res = maximize(gm, [3.0, 0.5], method, tol=1e-6, max_iter=3000)
    assert np.linalg.norm(res.x - [1.0, -2.0]) < 0.05


def test_a_new_local_method_is_one_module(tmp_path, monkeypatch):
    """A package with one module declaring LOCAL_METHODS yields that method; built from a
    context, it satisfies the LocalMethod protocol and climbs with step(surface)."""
    pkg = tmp_path / "extra_methods"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "ascent.py").write_text(
        textwrap.dedent(
            """
            import numpy as np
            from companion.planner.local_method import LocalMethodSpec

            class Ascent:
                name = "ASC"
                def __init__(self, step):
                    self.a, self.x = step, np.zeros(2)
                def reset(self, x):
                    self.x = np.array(x, dtype=float)
                def step(self, surface):
                    self.x = self.x + self.a * surface.gradient(self.x)
                    return self.x

            LOCAL_METHODS = (LocalMethodSpec("ASC", "plain ascent", lambda ctx: Ascent(1.0 / ctx.L)),)
            """
        )
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    found = discover("extra_methods", [str(pkg)])
    assert list(found) == ["ASC"] and isinstance(found["ASC"], LocalMethodSpec)
    assert found["ASC"].hybrid_name == "A+ASC"
    from companion.planner.local_method import LocalContext

    gm = GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[1.0, 1.0]])
    method = found["ASC"].build(LocalContext(gm, L=1 / (2 * np.pi), m=0.01))
    assert isinstance(method, LocalMethod)
    method.reset([0.5, -0.5])
    for _ in range(200):
        x = method.step(gm)
    assert np.linalg.norm(x) < 0.05
    sys.modules.pop("extra_methods.ascent", None)
    sys.modules.pop("extra_methods", None)


def test_a_module_without_the_declaration_is_refused(tmp_path, monkeypatch):
    pkg = tmp_path / "bad_methods"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "helper.py").write_text("X = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(TypeError, match="bad_methods.helper declares no LOCAL_METHODS"):
        discover("bad_methods", [str(pkg)])
    sys.modules.pop("bad_methods.helper", None)
    sys.modules.pop("bad_methods", None)
