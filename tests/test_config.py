"""The typed configuration: thesis defaults, YAML overrides, errors that name the key."""

import pytest

from companion.config import CompanionConfig, ConfigError, load_config


def write(tmp_path, text):
    path = tmp_path / "c.yaml"
    path.write_text(text)
    return path


def test_defaults_are_thesis_values():
    cfg = load_config(None)
    assert cfg.follower.v_des == 0.7
    assert cfg.follower.kp == (5.5, 5.5, 4.5)
    assert cfg.planner.adaptive_a0 == 0.5 and cfg.planner.adaptive_up == 1.05
    assert cfg.planner.adaptive_down == 0.8 and cfg.planner.tol == 1e-4
    assert cfg.mission.altitude_m == 1.0


def test_yaml_overrides_and_keeps_other_defaults(tmp_path):
    cfg = load_config(write(tmp_path, "planner:\n  method: A+TM\n  tol: 1.0e-5\n"))
    assert cfg.planner.method == "A+TM"
    assert cfg.planner.tol == 1e-5
    assert cfg.planner.adaptive_a0 == CompanionConfig().planner.adaptive_a0


def test_integer_accepted_for_float(tmp_path):
    assert load_config(write(tmp_path, "follower:\n  v_des: 2\n")).follower.v_des == 2.0


@pytest.mark.parametrize(
    "text, key",
    [
        ("planner:\n  methd: A+HB\n", "planner.methd"),
        ("plannr: {}\n", "plannr"),
        ("planner:\n  tol: fast\n", "planner.tol"),
        ("planner:\n  max_iter: 2.5\n", "planner.max_iter"),
        ("planner:\n  method: Newton\n", "planner.method"),
        ("planner:\n  mode: random\n", "planner.mode"),
        ("planner:\n  adaptive_local: 1\n", "planner.adaptive_local"),
        ("planner:\n  tol: -1\n", "planner.tol"),
        ("follower:\n  kp: [1, 2]\n", "follower.kp"),
        ("follower:\n  v_des: .nan\n", "follower.v_des"),
        ("planner: 3\n", "planner"),
    ],
)
def test_bad_values_name_the_key(tmp_path, text, key):
    with pytest.raises(ConfigError) as info:
        load_config(write(tmp_path, text))
    assert key in str(info.value)


def test_not_a_mapping_and_bad_yaml(tmp_path):
    with pytest.raises(ConfigError, match="mapping"):
        load_config(write(tmp_path, "- a\n- b\n"))
    with pytest.raises(ConfigError, match="YAML"):
        load_config(write(tmp_path, "planner: [\n"))
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "missing.yaml")


def test_empty_file_gives_defaults(tmp_path):
    assert load_config(write(tmp_path, "")) == CompanionConfig()


def test_every_planner_method_of_the_config_exists():
    from companion.config import PLANNER_METHODS
    from companion.planner import METHODS

    assert set(PLANNER_METHODS) == set(METHODS)
