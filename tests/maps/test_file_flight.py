"""Issue 12 item 1 end to end: `companion run --map FILE` with an unchanged file never replans.

Before, the first poll of the file source parsed the unchanged file and reported it as new:
the mission logged "new map received" ~10 s into every file flight, replanned from scratch and
reset the coverage union (report.json's score was the second map's). Now the flight keeps one
map: no "new map" event and one map in the flight log.
"""

from __future__ import annotations

import subprocess

import pytest

from companion.logs.flightlog import read_flight_log
from companion.scenario import builtin_path
from testkit.launch import StubProcess, script


@pytest.mark.timeout(240)
def test_a_file_flight_with_an_unchanged_map_keeps_its_map(tmp_path):
    watched = tmp_path / "live.yaml"
    watched.write_bytes(builtin_path("maps", "default.yaml").read_bytes())
    log_dir = tmp_path / "log"
    with StubProcess(50.0, True, None, log_file=tmp_path / "ground_truth.npz", output=tmp_path / "stub.out") as stub:
        proc = subprocess.run(script("companion") + ["run", "--url", stub.companion_url, "--map", str(watched),
                                                     "--start=-4,-5", "--duration", "25", "--log-dir", str(log_dir), "--quiet"],
                              capture_output=True, text=True, timeout=200, stdin=subprocess.DEVNULL)
    assert (log_dir / "events.json").is_file(), proc.stdout[-1500:] + proc.stderr[-1500:]
    rec = read_flight_log(log_dir)
    news = [e for e in rec.events if "new map" in str(e)]
    assert news == [], news
    assert len(rec.maps) == 1 and proc.returncode == 0, proc.stdout[-1500:]


MAP_B = """type: gaussian_mixture
bounds: [-10, 10, -10, 10]
components:
  - {weight: 0.6, mean: [5.0, 5.0], std: [1.5, 1.5]}
  - {weight: 0.4, mean: [-5.0, 4.0], std: [2.0, 1.0]}
"""


@pytest.mark.timeout(300)
def test_map_publish_during_a_file_flight_is_exactly_one_update(tmp_path):
    watched = tmp_path / "live.yaml"
    watched.write_bytes(builtin_path("maps", "default.yaml").read_bytes())
    new_map = tmp_path / "b.yaml"
    new_map.write_text(MAP_B)
    log_dir = tmp_path / "log"
    publish = script("companion") + ["map-publish", str(new_map), "--to", str(watched)]
    with StubProcess(10.0, True, None, log_file=tmp_path / "ground_truth.npz", output=tmp_path / "stub.out") as stub:
        proc = subprocess.Popen(script("companion") + ["run", "--url", stub.companion_url, "--map", str(watched),
                                                       "--start=-4,-5", "--duration", "40", "--log-dir", str(log_dir)],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, stdin=subprocess.DEVNULL)
        lines = []
        for line in proc.stdout:
            lines.append(line)
            if "survey for up to" in line:
                break
        published = [subprocess.run(publish, capture_output=True, text=True, timeout=60) for _ in range(3)]  # same map 3 times
        out = "".join(lines) + proc.stdout.read()
        proc.wait(timeout=200)
    assert all(p.returncode == 0 for p in published), [p.stderr for p in published]
    rec = read_flight_log(log_dir)
    news = [e for e in rec.events if "new map" in str(e)]
    assert len(news) == 1, (news, out[-2000:])
    assert len(rec.maps) == 2
