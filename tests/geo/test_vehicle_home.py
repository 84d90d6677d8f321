"""Home from the vehicle (issue 19): HOME_POSITION / GLOBAL_POSITION_INT -> Home, and a
georeferenced map placed from it in the connect phase (``connect_reads.place_from_home``)."""

from __future__ import annotations

import asyncio
import math
from types import SimpleNamespace

import numpy as np
import pytest

from companion.errors import MapError
from companion.geo import Home, LocalFrame
from companion.geo.vehicle_home import HOME_IDS, HomeWatcher, PendingMap
from companion.mavlink_io.errors import LinkError
from companion.mission.connect_reads import place_from_home
from companion.scenario import builtin_path

TOPANGA = Home(34.0936, -118.6017, 310.0)


class Msg(SimpleNamespace):
    def get_msgId(self):  # noqa: N802 (pymavlink's name)
        return self.mid


def home_position(home: Home) -> Msg:
    return Msg(mid=242, latitude=round(home.lat_deg * 1e7), longitude=round(home.lon_deg * 1e7),
               altitude=round(home.alt_m * 1e3))


def test_home_position_gives_home():
    w = HomeWatcher()
    w.on_message(home_position(TOPANGA))
    assert w.source == "HOME_POSITION"
    assert w.home.lat_deg == pytest.approx(TOPANGA.lat_deg, abs=1e-7)
    assert w.home.lon_deg == pytest.approx(TOPANGA.lon_deg, abs=1e-7)
    assert w.home.alt_m == pytest.approx(310.0)


def test_global_position_is_moved_back_by_the_local_offset():
    """The vehicle 120 m north and 80 m east of home: home is recovered within 0.1 m."""
    frame = LocalFrame(TOPANGA, "px4_sphere")
    lat, lon = frame.ne_to_geodetic([[120.0, 80.0]])
    gpi = Msg(mid=33, lat=round(float(lat[0]) * 1e7), lon=round(float(lon[0]) * 1e7), alt=315_000, relative_alt=5_000)
    w = HomeWatcher(lambda: np.array([120.0, 80.0]), "px4_sphere")
    w.on_message(gpi)
    assert w.source == "GLOBAL_POSITION_INT"
    ne = frame.geodetic_to_ne(w.home.lat_deg, w.home.lon_deg)
    assert float(np.hypot(*np.ravel(ne))) < 0.1
    assert w.home.alt_m == pytest.approx(310.0)
    w.on_message(home_position(Home(34.1, -118.6, 300.0)))  # HOME_POSITION wins once seen
    assert w.source == "HOME_POSITION" and w.home.lat_deg == pytest.approx(34.1)
    w.on_message(gpi)
    assert w.source == "HOME_POSITION"


def test_bad_fields_are_counted_not_taken():
    w = HomeWatcher()
    w.on_message(Msg(mid=242, latitude=95 * 10**7, longitude=0, altitude=0))  # latitude 95 deg
    assert w.home is None and w.rejected == 1


def test_pending_map_is_checked_and_placed():
    pending = PendingMap(builtin_path("geo", "topanga_canyon_risk.tif"))
    provisional = pending.check()
    assert provisional.home_inside  # placed at its own centre
    umap, placement = pending.place(TOPANGA)
    b = umap.bounds
    assert b[0] < 0 < b[1] and b[2] < 0 < b[3]
    assert 990 < b[1] - b[0] < 1010 and placement.max_projection_error_m < 0.01
    with pytest.raises(MapError, match="does not contain home"):
        pending.place(Home(34.2, -118.6017))  # 12 km north


def _mission(timeout_s: float, messages=()):
    listeners = []
    vehicle = SimpleNamespace(backend="pymavlink", pose=None,
                              add_message_listener=lambda f, ids: listeners.append((f, ids)))
    placed = []
    survey = SimpleNamespace(pending_map=PendingMap(builtin_path("geo", "topanga_canyon_risk.tif")),
                             place_map=placed.append)
    events = []
    m = SimpleNamespace(vehicle=vehicle, survey=survey, outcome=SimpleNamespace(map_placement=None),
                        config=SimpleNamespace(mission=SimpleNamespace(home_timeout_s=timeout_s)),
                        event=lambda kind, text: events.append((kind, text)), stopping=lambda: False)

    async def feed():
        await asyncio.sleep(0.05)
        for f, ids in listeners:
            assert ids == HOME_IDS
            for msg in messages:
                f(msg)

    async def go():
        await asyncio.gather(place_from_home(m), feed())

    return m, placed, events, go


def test_connect_places_the_map_from_the_vehicles_home():
    m, placed, events, go = _mission(2.0, [home_position(TOPANGA)])
    asyncio.run(go())
    assert len(placed) == 1
    rec = m.outcome.map_placement
    assert rec["home"]["source"] == "HOME_POSITION"
    assert rec["home"]["lat_deg"] == pytest.approx(TOPANGA.lat_deg, abs=1e-7)
    assert math.isfinite(rec["max_projection_error_m"]) and rec["max_projection_error_m"] < 0.01
    assert any("placed from the vehicle's home" in text for _, text in events)


def test_connect_fails_clearly_without_a_home():
    m, placed, _, go = _mission(0.3, [])
    with pytest.raises(LinkError, match="no home position .* within 0.3 s"):
        asyncio.run(go())
    assert placed == []


def test_a_field_scenario_holds_its_georeferenced_map_until_connect(configs_dir):
    from companion.scenario import load_scenario

    sc = load_scenario(configs_dir / "scenarios" / "field_topanga_wind.yaml")
    assert sc.umap is None and sc.pending_map is not None
    assert sc.pending_map.path.name == "topanga_canyon_risk.tif"
    assert sc.config.follower.v_des == 8.0 and sc.config.planner.sensor_radius_m == 20.0


def test_run_refuses_home_from_the_vehicle_with_mavsdk(capsys, tmp_path):
    from companion.cli.main import main

    code = main(["run", "--url", "udp://:14540", "--map", str(builtin_path("geo", "topanga_canyon_risk.tif")),
                 "--backend", "mavsdk", "--log-dir", str(tmp_path / "log")])
    assert code == 2
    assert "needs --backend pymavlink" in capsys.readouterr().err


def test_run_refuses_a_missing_georeferenced_map(capsys, tmp_path):
    from companion.cli.main import main

    code = main(["run", "--url", "udp://:14540", "--map", str(tmp_path / "nowhere.tif"),
                 "--log-dir", str(tmp_path / "log")])
    assert code == 2
    assert "no such file" in capsys.readouterr().err
