"""Wind in the stub: Dryden-like gusts with the configured spread and correlation, steady wind
through the frame's drag, and the stub's own position hold drifting then holding."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sitl_stub.config import ConfigError, load_sim_config, sim_config_from_dict
from sitl_stub.sim import Simulation
from sitl_stub.wind import WindModel

pytestmark = pytest.mark.timeout(120)


def _sample(model: WindModel, n: int, dt: float, velocity=(0.0, 0.0, 0.0)) -> np.ndarray:
    return np.array([model.step(dt, velocity) for _ in range(n)])


def test_gust_std_matches_sigma_over_a_long_sample():
    sigma, dt = 1.5, 0.02
    model = WindModel((5.0, -2.0, 0.0), sigma, scale_lengths_m=(20.0, 20.0, 5.0), seed=7)
    # hovering vehicle: airspeed = |wind| ~ 5.4 m/s, correlation times L/V ~ 3.7 s and 0.9 s
    w = _sample(model, 200_000, dt)
    std = w.std(axis=0)
    assert np.all(np.abs(std - sigma) < 0.2 * sigma), std
    assert np.allclose(w.mean(axis=0), (5.0, -2.0, 0.0), atol=0.3)


def test_gust_correlation_time_is_scale_length_over_airspeed():
    dt = 0.05
    model = WindModel((0.0, 0.0, 0.0), 1.0, scale_lengths_m=(50.0, 50.0, 50.0),
                      airspeed_min=1.0, seed=3)
    w = _sample(model, 100_000, dt, velocity=(10.0, 0.0, 0.0))   # flying 10 m/s: T = 5 s
    lag = int(round(5.0 / dt))
    x = w[:, 1] - w[:, 1].mean()
    rho = float(np.dot(x[:-lag], x[lag:]) / np.dot(x, x))
    assert rho == pytest.approx(math.exp(-1.0), abs=0.1)


def test_gusts_are_seeded_and_off_by_default():
    a = _sample(WindModel(sigma=1.0, seed=11), 50, 0.02)
    b = _sample(WindModel(sigma=1.0, seed=11), 50, 0.02)
    c = _sample(WindModel(sigma=1.0, seed=12), 50, 0.02)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    calm = WindModel((1.0, 2.0, 0.0))
    assert np.array_equal(_sample(calm, 5, 0.02), np.tile((1.0, 2.0, 0.0), (5, 1)))
    with pytest.raises(ValueError, match="sigma"):
        WindModel(sigma=-1.0)
    with pytest.raises(ConfigError, match="wind_gust_scale_m"):
        sim_config_from_dict({"disturbances": {"wind_gust_scale_m": [10.0, 0.0, 5.0]}})
    with pytest.raises(ConfigError, match="wind_mean_ned"):
        sim_config_from_dict({"disturbances": {"wind_mean_ned": [float("nan"), 0.0, 0.0]}})


def test_steady_wind_acts_through_the_linear_drag():
    """A vehicle left free (motors off, in the air) reaches the wind's speed: drag acts on the
    air-relative velocity; its acceleration at rest is drag * wind / mass."""
    cfg = load_sim_config(airframe="cine_7in", overrides={"vehicle": {"gravity": 0.0}})
    sim = Simulation(cfg)
    sim.dyn.reset_pose((0.0, 0.0, -10.0))
    sim.dyn.set_wind_mean((0.0, 3.0, 0.0))
    sim.dyn.step(1)
    v1 = sim.dyn.state()[1][1]
    k, m = cfg.vehicle.drag_linear, cfg.vehicle.mass_kg
    assert v1 / sim.dt == pytest.approx(k * 3.0 / m, rel=0.02)
    sim.dyn.step(int(20.0 / sim.dt))          # 20 s >> m / k = 1.5 s
    assert sim.dyn.state()[1][1] == pytest.approx(3.0, abs=0.01)


@pytest.mark.parametrize("name", ["sih_quadx", "heavy_lift"])
def test_position_hold_in_5ms_wind_drifts_then_holds(name):
    sim = Simulation(load_sim_config(airframe=name))
    ap = sim.autopilot
    ap.arm(True, False, sim.time_s, sim.state)
    ap.takeoff(math.nan, sim.time_s, sim.state)
    sim.run_steps(int(10.0 / sim.dt))
    assert ap.mode == "AUTO.LOITER"
    hold = sim.state[0]
    sim.dyn.set_wind_mean((5.0, 0.0, 0.0))
    track = []
    for _ in range(400):  # 40 s
        sim.run_steps(int(0.1 / sim.dt))
        track.append(np.subtract(sim.state[0], hold))
    track = np.array(track)
    assert track[:, 0].max() > 0.5               # pushed downwind (north) first
    assert np.abs(track[:150]).max() < 3.0       # never blown away
    assert np.abs(track[-50:]).max() < 0.05      # holds again within 35 s
    assert math.hypot(*sim.state[1][:2]) < 0.02
    assert ap.mode == "AUTO.LOITER"


def test_gusty_hold_stays_near_the_hold_point():
    cfg = load_sim_config(overrides={"disturbances": {"wind_mean_ned": [3.0, 0.0, 0.0],
                                                      "wind_gust_std": 1.0, "seed": 5}})
    sim = Simulation(cfg)
    ap = sim.autopilot
    ap.arm(True, False, sim.time_s, sim.state)
    ap.takeoff(math.nan, sim.time_s, sim.state)
    sim.run_steps(int(40.0 / sim.dt))
    winds = set()
    errs = []
    for _ in range(200):  # 20 s
        sim.run_steps(int(0.1 / sim.dt))
        winds.add(sim.dyn.wind_ned)
        errs.append(math.dist(sim.state[0][:2], ap.hold_position[:2]))
    assert len(winds) == 200                    # the gusts move
    assert 0.01 < max(errs) < 1.5
