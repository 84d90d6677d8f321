"""Physics and inner-loop checks of the SITL stub, in-process (no sockets)."""

from __future__ import annotations

import math

import pytest

from sitl_stub.autopilot import AttitudeSetpoint, Mode
from sitl_stub.config import ConfigError, SimConfig, load_sim_config, sim_config_from_dict
from sitl_stub.inner_loop import euler_from_quat, quat_from_euler
from sitl_stub.model import hover_thrust
from sitl_stub.sim import Simulation
from sitl_stub.bench import roll_step_response

pytestmark = pytest.mark.timeout(60)


def _airborne_offboard(sim: Simulation, alt: float = 3.0) -> None:
    """Arm, take off with the autopilot, then hand over to offboard attitude at hover."""
    ap = sim.autopilot
    assert ap.arm(True, False, sim.time_s, sim.state) == 0
    ap.takeoff_alt_param = alt
    assert ap.takeoff(math.nan, sim.time_s, sim.state) == 0
    for _ in range(2000):
        sim.run_steps(5)
        if ap.mode == Mode.LOITER:
            break
    sim.run_steps(250 * 3)  # settle in hold
    level = AttitudeSetpoint(quat_from_euler(0.0, 0.0, 0.0), None, sim.hover)
    for _ in range(5):
        ap.offer_setpoint(level, sim.time_s)
        sim.run_steps(5)
    assert ap.set_mode(Mode.OFFBOARD, sim.time_s, sim.state) == 0


def test_defaults_are_px4_sih_quadx():
    cfg = SimConfig()
    v = cfg.vehicle
    assert (v.mass_kg, v.inertia_kgm2, v.max_thrust_n, v.max_torque_nm) == (1.0, (0.025, 0.025, 0.03), 5.0, 0.1)
    assert (v.arm_roll_m, v.motor_tau_s, v.drag_linear, v.drag_angular) == (0.2, 0.05, 1.0, 0.025)
    assert hover_thrust(v) == pytest.approx(0.4905, abs=1e-4)
    assert (cfg.control.roll_p, cfg.control.rate_p[0], cfg.control.rate_i[0], cfg.control.rate_d[0]) == (6.5, 0.15, 0.2, 0.003)


def test_hover_thrust_holds_altitude_10s():
    sim = Simulation(SimConfig())
    _airborne_offboard(sim)
    ap = sim.autopilot
    level = AttitudeSetpoint(quat_from_euler(0.0, 0.0, 0.0), None, sim.hover)
    z0 = sim.state[0][2]
    zs = []
    for _ in range(500):  # 10 s of 50 Hz setpoints
        ap.offer_setpoint(level, sim.time_s)
        sim.run_steps(5)
        zs.append(sim.state[0][2])
    assert ap.mode == Mode.OFFBOARD
    assert max(abs(z - z0) for z in zs) < 0.05


def test_roll_step_settles_like_px4():
    r = roll_step_response(SimConfig(), step_deg=10.0)
    # PX4 default gains on the SIH quad: ~0.1-0.3 s rise, modest overshoot, no steady error.
    assert 0.05 < r["rise_time_s"] < 0.4
    assert r["overshoot_pct"] < 25.0
    assert abs(r["final_deg"] - 10.0) < 0.5
    assert r["settling_time_s"] < 1.5


def test_free_fall_and_ground_contact():
    cfg = SimConfig()
    sim = Simulation(cfg)
    sim.dyn.reset_pose((0.0, 0.0, -5.0))
    sim.state = sim.dyn.state()
    sim.autopilot.landed = False
    sim.run_steps(int(0.3 / sim.dt))
    # Disarmed fall with linear drag k: v = g m/k (1 - exp(-k t / m)), NED z positive down.
    k, m, g, t = cfg.vehicle.drag_linear, cfg.vehicle.mass_kg, cfg.vehicle.gravity, sim.time_s
    v_expected = g * m / k * (1.0 - math.exp(-k * t / m))
    assert sim.state[1][2] == pytest.approx(v_expected, rel=0.02)
    sim.run_steps(int(4.0 / sim.dt))
    pos, vel, q, _ = sim.state
    # Comes to rest on its legs, level, not through the ground.
    assert pos[2] == pytest.approx(-cfg.vehicle.leg_height_m, abs=0.01)
    assert math.hypot(*vel) < 0.05
    assert abs(q[0]) > 0.999
    assert sim.autopilot.landed


def test_rests_on_ground_and_takes_off_and_lands():
    sim = Simulation(SimConfig())
    ap = sim.autopilot
    sim.run_steps(500)
    assert sim.state[0][2] == pytest.approx(-0.05, abs=0.005) and ap.landed
    ap.arm(True, False, sim.time_s, sim.state)
    ap.takeoff(math.nan, sim.time_s, sim.state)
    sim.run_steps(int(6.0 / sim.dt))
    assert ap.mode == Mode.LOITER and not ap.landed
    assert sim.state[0][2] == pytest.approx(-2.5, abs=0.15)
    ap.set_mode(Mode.LAND, sim.time_s, sim.state)
    sim.run_steps(int(8.0 / sim.dt))
    assert ap.landed and not ap.armed  # COM_DISARM_LAND = 2 s
    assert ap.mode == Mode.LOITER      # PX4: back to the last armable user mode
    assert ap.arm(True, False, sim.time_s, sim.state) == 0
    assert sim.state[0][2] == pytest.approx(-0.05, abs=0.01)


def test_mass_error_and_wind_are_off_by_default_and_work_when_set():
    sim = Simulation(SimConfig())
    assert sim.dyn.true_mass_kg == 1.0 and sim.dyn.wind_ned == (0.0, 0.0, 0.0)
    cfg = sim_config_from_dict({"disturbances": {"mass_error": 0.2, "wind_mean_ned": [2.0, 0.0, 0.0],
                                                 "wind_gust_std": 0.5, "pose_noise_pos_m": 0.1,
                                                 "pose_latency_s": 0.05}})
    sim = Simulation(cfg)
    assert sim.dyn.true_mass_kg == pytest.approx(1.2)
    ap = sim.autopilot
    ap.arm(True, False, sim.time_s, sim.state)
    ap.takeoff(math.nan, sim.time_s, sim.state)
    sim.run_steps(int(10.0 / sim.dt))
    # The position loop's integrator absorbs the heavier vehicle and the wind: it still holds.
    assert sim.state[0][2] == pytest.approx(-2.5, abs=0.3)
    assert abs(sim.state[0][0]) < 0.5
    noisy = sim.dyn.measured_state()
    assert noisy[0] != sim.state[0]


def test_config_errors_name_the_key(tmp_path):
    with pytest.raises(ConfigError, match="vehicle.mass_kgg"):
        sim_config_from_dict({"vehicle": {"mass_kgg": 1.0}})
    with pytest.raises(ConfigError, match="control.roll_p"):
        sim_config_from_dict({"control": {"roll_p": "fast"}})
    with pytest.raises(ConfigError, match="vehicle.max_thrust_n"):
        sim_config_from_dict({"vehicle": {"max_thrust_n": 2.0}})
    bad = tmp_path / "v.yaml"
    bad.write_text("vehicle: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_sim_config(bad)


def test_shipped_vehicle_yaml_loads(configs_dir):
    cfg = load_sim_config(configs_dir / "vehicle.yaml")
    assert cfg == SimConfig()


def test_offboard_position_velocity_and_rate_setpoints_are_flown():
    from sitl_stub.autopilot import PositionSetpoint
    sim = Simulation(SimConfig())
    _airborne_offboard(sim)
    ap = sim.autopilot
    go = PositionSetpoint((2.0, -1.0, -4.0), (None, None, None), (None, None, None), 0.5, None)
    for _ in range(50 * 8):
        ap.offer_setpoint(go, sim.time_s)
        sim.run_steps(5)
    pos = sim.state[0]
    assert max(abs(a - b) for a, b in zip(pos, (2.0, -1.0, -4.0))) < 0.1
    assert euler_from_quat(sim.state[2])[2] == pytest.approx(0.5, abs=0.05)
    vel = PositionSetpoint((None, None, None), (1.0, 0.0, 0.0), (None, None, None), None, None)
    for _ in range(50 * 6):
        ap.offer_setpoint(vel, sim.time_s)
        sim.run_steps(5)
    # PX4's velocity PI (I = 0.4) against SIH's linear drag converges slowly: within 20 % at 6 s.
    assert sim.state[1][0] == pytest.approx(1.0, abs=0.2) and abs(sim.state[1][2]) < 0.1
    # Body-rate setpoint (attitude ignored): yaw at 0.5 rad/s.
    spin = AttitudeSetpoint(None, (0.0, 0.0, 0.5), sim.hover)
    for _ in range(50 * 2):
        ap.offer_setpoint(spin, sim.time_s)
        sim.run_steps(5)
    assert sim.state[3][2] == pytest.approx(0.5, abs=0.05)


def test_pose_latency_delays_the_published_estimate():
    cfg = sim_config_from_dict({"disturbances": {"pose_latency_s": 0.1}})
    sim = Simulation(cfg)
    ap = sim.autopilot
    ap.arm(True, False, sim.time_s, sim.state)
    ap.takeoff(math.nan, sim.time_s, sim.state)
    history = []
    for _ in range(100):                      # 2 s of climbing, sampled at 50 Hz
        sim.run_steps(sim.pos_div)
        history.append((sim.time_s, sim.state[0][2]))
    measured = sim.dyn.measured_state()[0][2]
    t_now = sim.time_s
    delayed = min(history, key=lambda h: abs(h[0] - (t_now - 0.1)))
    assert measured == pytest.approx(delayed[1], abs=1e-9)
    assert abs(measured - sim.state[0][2]) > 0.05   # climbing at ~1.5 m/s


def test_yaw_setpoint_is_tracked_with_px4_yaw_weighting():
    sim = Simulation(SimConfig())
    _airborne_offboard(sim)
    ap = sim.autopilot
    sp = AttitudeSetpoint(quat_from_euler(0.0, 0.0, math.radians(90.0)), None, sim.hover)
    for _ in range(50 * 4):
        ap.offer_setpoint(sp, sim.time_s)
        sim.run_steps(5)
    roll, pitch, yaw = euler_from_quat(sim.state[2])
    assert math.degrees(yaw) == pytest.approx(90.0, abs=2.0)
    assert abs(math.degrees(roll)) < 1.0 and abs(math.degrees(pitch)) < 1.0
