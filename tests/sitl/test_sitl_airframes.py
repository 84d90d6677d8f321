"""Airframes of the stub: the shipped frames span the issue's envelope, each hovers at its own
hover thrust, the mixer saturates like real rotors, the CLI lists and picks them."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest
import yaml

from sitl_stub.airframes import DEFAULT_AIRFRAME, airframe_names, load_airframe
from sitl_stub.autopilot import AttitudeSetpoint, Mode
from sitl_stub.bench import attitude_time_constant
from sitl_stub.config import ConfigError, SimConfig, load_sim_config
from sitl_stub.inner_loop import Mixer, quat_from_euler
from sitl_stub.sim import Simulation

pytestmark = pytest.mark.timeout(120)

NAMES = airframe_names()


def _hover_from_yaml(name: str) -> float:
    """m g / (4 T_max) from the airframe file itself (not from the code under test)."""
    v = load_airframe(name).sections["vehicle"]
    return v["mass_kg"] * 9.81 / (4.0 * v["max_thrust_n"])


def _offboard_hover(sim: Simulation) -> None:
    ap = sim.autopilot
    assert ap.arm(True, False, sim.time_s, sim.state) == 0
    ap.takeoff_alt_param = 3.0
    assert ap.takeoff(math.nan, sim.time_s, sim.state) == 0
    sim.run_steps(int(10.0 / sim.dt))
    assert ap.mode == Mode.LOITER and not ap.landed
    level = AttitudeSetpoint(quat_from_euler(0.0, 0.0, 0.0), None, sim.hover)
    ap.offer_setpoint(level, sim.time_s)
    assert ap.set_mode(Mode.OFFBOARD, sim.time_s, sim.state) == 0


def test_at_least_six_frames_span_the_envelope():
    assert len(NAMES) >= 6 and NAMES[0] == DEFAULT_AIRFRAME == "sih_quadx"
    cfgs = {n: load_sim_config(airframe=n) for n in NAMES}
    hovers = [_hover_from_yaml(n) for n in NAMES]
    masses = [c.vehicle.mass_kg for c in cfgs.values()]
    rotors = [c.vehicle.motor_tau_s for c in cfgs.values()]
    drags = [c.vehicle.drag_linear for c in cfgs.values()]
    assert min(hovers) <= 0.105 and max(hovers) >= 0.745
    assert min(masses) <= 0.3 and max(masses) >= 3.0
    assert min(rotors) <= 0.02 and max(rotors) >= 0.10
    assert len(set(drags)) >= 4 and min(drags) > 0.0
    taus = [attitude_time_constant(c) for c in cfgs.values()]
    assert min(taus) <= 0.055 and max(taus) >= 0.19, taus
    assert all(0.04 <= t <= 0.21 for t in taus), taus


def test_default_airframe_is_todays_default():
    assert load_sim_config(airframe=DEFAULT_AIRFRAME) == SimConfig()
    assert _hover_from_yaml(DEFAULT_AIRFRAME) == pytest.approx(0.49, abs=0.005)


@pytest.mark.parametrize("name", NAMES)
def test_each_frame_hovers_at_its_hover_thrust(name):
    sim = Simulation(load_sim_config(airframe=name))
    assert sim.hover == pytest.approx(_hover_from_yaml(name), abs=1e-3)
    _offboard_hover(sim)
    ap = sim.autopilot
    level = AttitudeSetpoint(quat_from_euler(0.0, 0.0, 0.0), None, sim.hover)
    z0 = sim.state[0][2]
    dev = 0.0
    for _ in range(500):  # 10 s of 50 Hz setpoints
        ap.offer_setpoint(level, sim.time_s)
        sim.run_steps(sim.pos_div)
        dev = max(dev, abs(sim.state[0][2] - z0))
    assert ap.mode == Mode.OFFBOARD
    assert dev < 0.05


@pytest.mark.parametrize("airmode", [0, 1])
def test_mixer_saturates_at_zero_and_one_roll_pitch_first(airmode):
    mix = Mixer(airmode).mix
    for thrust in (0.0, 0.02, 0.5, 0.98, 1.0):
        for torque in ((0.0, 0.0, 0.0), (0.4, 0.0, 0.0), (-0.9, 0.6, 0.0), (0.2, 0.1, 0.3)):
            u = mix(torque, thrust)
            assert all(0.0 <= x <= 1.0 for x in u), (thrust, torque, u)
    # Full thrust and a roll command: thrust gives way, the roll differential is kept.
    u = mix((0.4, 0.0, 0.0), 1.0)
    assert max(u) == pytest.approx(1.0)
    left, right = (u[1] + u[2]) / 2.0, (u[0] + u[3]) / 2.0     # motors 2, 3 left; 1, 4 right
    assert left - right == pytest.approx(2 * 0.7071 * 0.4, abs=1e-3)
    # Near zero thrust the motors never go negative; MC_AIRMODE 0 (PX4's default) keeps the
    # thrust and shrinks roll, 1 raises the thrust and keeps the full roll differential.
    u = mix((0.2, 0.0, 0.0), 0.02)
    diff = (u[1] + u[2]) - (u[0] + u[3])
    assert min(u) == pytest.approx(0.0) and diff > 0.0
    if airmode:
        assert diff == pytest.approx(4 * 0.7071 * 0.2, abs=1e-3) and sum(u) / 4 > 0.1
    else:
        assert sum(u) / 4 == pytest.approx(0.02) and diff < 4 * 0.7071 * 0.2 / 2


@pytest.mark.parametrize("name", ["heavy_lift", "racer_5in"])
def test_rotors_saturate_in_flight_at_full_and_zero_thrust(name):
    sim = Simulation(load_sim_config(airframe=name))
    _offboard_hover(sim)
    ap = sim.autopilot
    cfg = sim.cfg.vehicle
    full = AttitudeSetpoint((1.0, 0.0, 0.0, 0.0), None, 1.0)
    vz0 = sim.state[1][2]
    t0 = sim.time_s
    for _ in range(25):  # 0.5 s at full thrust
        ap.offer_setpoint(full, sim.time_s)
        sim.run_steps(sim.pos_div)
        assert all(0.0 <= m <= 1.0 + 1e-9 for m in sim.dyn.motor_outputs())
    climb = -(sim.state[1][2] - vz0) / (sim.time_s - t0)
    a_max = (4 * cfg.max_thrust_n - cfg.mass_kg * cfg.gravity) / cfg.mass_kg
    assert 0.5 * a_max < climb <= a_max * 1.001
    idle = AttitudeSetpoint((1.0, 0.0, 0.0, 0.0), None, 0.0)
    for _ in range(25):  # 0.5 s = 5 rotor time constants of the slowest frame
        ap.offer_setpoint(idle, sim.time_s)
        sim.run_steps(sim.pos_div)
        assert all(m >= 0.0 for m in sim.dyn.motor_outputs())
    assert min(sim.dyn.motor_outputs()) < 0.05     # rotors spin down, never pull


def test_vehicle_file_and_config_layering(tmp_path):
    frame = tmp_path / "mine.yaml"
    frame.write_text(yaml.safe_dump({"name": "mine", "vehicle": {"mass_kg": 2.0,
                                                                  "max_thrust_n": 10.0}}))
    cfg = load_sim_config(vehicle=frame)
    assert (cfg.vehicle.mass_kg, cfg.vehicle.max_thrust_n) == (2.0, 10.0)
    over = tmp_path / "over.yaml"
    over.write_text("vehicle: {drag_linear: 0.5}\ndisturbances: {wind_gust_std: 1.0}\n")
    cfg = load_sim_config(over, airframe="x500", overrides={"disturbances": {"seed": 3}})
    assert cfg.vehicle.mass_kg == 2.0 and cfg.vehicle.drag_linear == 0.5
    assert (cfg.disturbances.wind_gust_std, cfg.disturbances.seed) == (1.0, 3)
    with pytest.raises(ConfigError, match="unknown airframe 'nope'.*sih_quadx"):
        load_sim_config(airframe="nope")
    frame.write_text("vehicle: {mass_kgg: 2.0}\n")
    with pytest.raises(ConfigError, match="mine.yaml: vehicle.mass_kgg"):
        load_sim_config(vehicle=frame)
    frame.write_text("wheels: 4\n")
    with pytest.raises(ConfigError, match="wheels: unknown key"):
        load_sim_config(vehicle=frame)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "sitl_stub.cli", *args], capture_output=True,
                          text=True, timeout=60)


def test_cli_lists_airframes_and_refuses_bad_ones(tmp_path):
    r = _cli("--list-airframes")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert "tau_att" in lines[0] and len(lines) == 1 + len(NAMES)
    assert all(any(line.startswith(n) for line in lines) for n in NAMES)
    r = _cli("--help")
    assert r.returncode == 0 and all(n in r.stdout for n in NAMES)
    for bad, needle in ((["--airframe", "nope"], "unknown airframe"),
                        (["--airframe", "x500", "--vehicle", "f.yaml"], "not allowed with"),
                        (["--vehicle", str(tmp_path / "missing.yaml")], "missing.yaml"),
                        (["--wind", "5,nan"], "--wind"), (["--wind", "5"], "--wind"),
                        (["--gusts", "-1"], "--gusts")):
        r = _cli(*bad, "--duration", "0.1")
        assert r.returncode == 2, (bad, r.stdout, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1 and needle in r.stderr, r.stderr


def test_cli_flies_the_chosen_frame_in_wind():
    r = _cli("--airframe", "racer_5in", "--wind", "3,-1", "--gusts", "0.5", "--speed", "inf",
             "--duration", "0.5", "--url", "udpin://127.0.0.1:0")
    assert r.returncode == 0, r.stderr
    first = r.stdout.splitlines()[0]
    assert "racer_5in (hover thrust 0.100)" in first
    assert "wind 3,-1,0 m/s NED, gusts sigma 0.5 m/s" in first
