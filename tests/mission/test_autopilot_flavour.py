"""The autopilot-flavour seam: PX4 mode names live in the flavour, not in the vehicle or mission."""

from __future__ import annotations

import ast
import pathlib

import pytest

from companion.mavlink_io.autopilots import FLAVOURS, flavour_named

ROOT = pathlib.Path(__file__).resolve().parents[2] / "companion"


def test_px4_roles_round_trip_through_its_mode_numbers():
    px4 = flavour_named("px4")
    for role in ("external", "hold", "land", "takeoff"):
        mode = px4.mode_for(role)
        main, sub = px4.encode_mode(mode)
        assert px4.decode_mode((main << 16) | (sub << 24)) == mode
        assert px4.role_of(mode) == role
    assert px4.mode_for("external") == "OFFBOARD"
    assert px4.role_of("POSCTL") == "other" and px4.role_of("UNKNOWN") == "unknown"
    assert px4.hover_thrust_param == "MPC_THR_HOVER"
    assert px4.mode_from_mavsdk("HOLD") == "AUTO.LOITER"
    with pytest.raises(ValueError, match="role"):
        px4.mode_for("dance")
    with pytest.raises(ValueError, match="known: px4"):
        flavour_named("ardupilot")
    assert set(FLAVOURS) == {"px4"}


@pytest.mark.parametrize("path", ["mavlink_io/vehicle.py", "mavlink_io/mavsdk_backend.py",
                                  *(f"mission/{p.name}" for p in (ROOT / "mission").glob("*.py"))])
def test_no_px4_mode_name_in_the_vehicle_backends_or_the_mission(path):
    tree = ast.parse((ROOT / path).read_text())
    docstrings = {id(n.value) for n in ast.walk(tree) if isinstance(n, ast.Expr)}
    strings = {n.value for n in ast.walk(tree)
               if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docstrings}
    modules = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert not strings & {"OFFBOARD", "AUTO.LOITER", "AUTO.LAND", "AUTO.TAKEOFF"}, path
    assert "companion.mavlink_io.px4_modes" not in modules, path


def test_no_mission_file_over_400_lines():
    for p in list((ROOT / "mission").glob("*.py")) + list((ROOT / "mavlink_io").rglob("*.py")):
        assert len(p.read_text().splitlines()) <= 400, p
