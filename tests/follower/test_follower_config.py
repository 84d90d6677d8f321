"""FollowerConfig: thesis defaults, the thesis-law switch, YAML keys of the additions."""

import pytest

from companion.config import ConfigError, FollowerConfig, from_dict
from companion.follower import Follower


def test_thesis_parameters_keep_thesis_values():
    cfg = FollowerConfig()
    assert cfg.v_des == 0.7 and cfg.sigmoid_c == 2.0 and cfg.max_acceleration == 3.0
    assert cfg.kp == (5.5, 5.5, 4.5) and cfg.ki == (0.5, 0.5, 0.75) and cfg.kv == (2.0, 2.0, 1.0)


def test_thesis_law_switches_every_addition_off():
    cfg = FollowerConfig.thesis_law(v_des=2.0)
    assert cfg.law == "thesis" and cfg.v_des == 2.0
    assert cfg.max_lateral_acceleration == 0 and cfg.start_acceleration == 0
    assert cfg.braking_deceleration == 0 and cfg.approach_speed == 0
    assert not cfg.hover_estimator and not cfg.drag_estimator
    fol = Follower(cfg)
    assert not fol.compensated and fol.drag is None
    assert fol.law.lag == (0.0, 0.0, 0.0) and fol.law.approach_speed == 0.0


def test_additions_load_from_a_mapping_and_bad_values_name_the_key():
    cfg = from_dict(FollowerConfig, {"law": "thesis", "inner_loop_tau_s": 0.15, "drag_estimator": False})
    assert cfg.law == "thesis" and cfg.inner_loop_tau_s == 0.15 and not cfg.drag_estimator
    with pytest.raises(ConfigError, match="follower.law"):
        from_dict(FollowerConfig, {"law": "magic"}, prefix="follower.")
    with pytest.raises(ConfigError, match="follower.approach_speed"):
        from_dict(FollowerConfig, {"approach_speed": -1}, prefix="follower.")
