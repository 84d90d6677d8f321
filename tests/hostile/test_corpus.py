"""Issue 14: every hostile case is refused cleanly through `companion plan` / `companion run`.

Exit 2, one line on stderr that starts with ``companion: error:`` (or argparse's
``companion <cmd>: error:``) and names the file and the key, no traceback, nothing on stdout,
no flight log started. ``run`` uses a UDP URL on a closed port: it must refuse before the
link opens. Timing is not asserted here (``companion bench hostile`` prints it).
"""

from __future__ import annotations

import collections
import select
import socket
import subprocess

import pytest

from testkit.bench.hostile import closed_udp_url
from testkit.hostile_cases import GOOD_MAP, LAUGHS, Case, corpus, judge, materialize, run_case
from testkit.hostile_generated import generated_cases
from testkit.launch import script

CASES = corpus()
GENERATED = generated_cases(15, seed=7)


def test_the_corpus_is_big_and_covers_every_class():
    counts = collections.Counter(c.cls for c in CASES)
    assert len(CASES) + len(GENERATED) >= 150 and len(CASES) >= 150
    assert {"yaml/map", "yaml/config", "yaml/scenario", "file type", "map numerics", "grid arrays",
            "config values", "scenarios", "cli arguments"} <= set(counts)
    assert len({c.name for c in CASES + GENERATED}) == len(CASES) + len(GENERATED)


@pytest.mark.timeout(60)
@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_hostile_case_is_refused_cleanly(case, tmp_path):
    outcome = run_case(case, tmp_path / "case", closed_udp_url())
    assert judge(case, outcome, tmp_path / "case") is None, (judge(case, outcome, tmp_path / "case"), outcome)
    assert outcome.code == 2


@pytest.mark.timeout(120)
@pytest.mark.parametrize("case", GENERATED, ids=[c.name for c in GENERATED])
def test_generated_case_is_refused_cleanly_or_planned(case, tmp_path):
    outcome = run_case(case, tmp_path / "case", closed_udp_url())
    assert judge(case, outcome, tmp_path / "case") is None, (judge(case, outcome, tmp_path / "case"), outcome)


def test_the_judge_catches_what_it_should(tmp_path):
    """The judge itself: a valid map through plan is not a refusal of a hand-written case."""
    ok = Case("check", "valid", (("m.yaml", GOOD_MAP),),
              ("plan", "--map", "{dir}/m.yaml", "--out", "{dir}/out", "--budget", "2", "--quiet"), ("m.yaml",))
    outcome = run_case(ok, tmp_path / "c", closed_udp_url())
    assert outcome.code == 0 and judge(ok, outcome, tmp_path / "c") == "exit 0"
    wrong_name = Case("check", "name", (("m.yaml", "{"),), ok.argv, ("other.yaml",))
    outcome = run_case(wrong_name, tmp_path / "d", closed_udp_url())
    assert outcome.code == 2 and "does not name" in judge(wrong_name, outcome, tmp_path / "d")


@pytest.mark.timeout(90)
@pytest.mark.parametrize("name, files, option", [
    ("laughs_config", (("c.yaml", LAUGHS),), "--config"),
    ("fifo_map", (("m.yaml", "<fifo>"),), "--map"),
    ("deep_scenario", (("s.yaml", "[" * 5000 + "]" * 5000),), "--scenario"),
])
def test_as_a_real_process_nothing_is_sent(name, files, option, tmp_path):
    materialize(Case("p", name, files, ()), tmp_path)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        proc = subprocess.run(script("companion") + ["run", "--url", f"udpout://127.0.0.1:{port}", option,
                                                     str(tmp_path / files[0][0]), "--log-dir", str(tmp_path / "log")],
                              capture_output=True, text=True, timeout=80, stdin=subprocess.DEVNULL)
        ready, _, _ = select.select([s], [], [], 0.2)
    assert not ready, f"{name}: something was sent to the vehicle"
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1, proc.stderr
    assert files[0][0] in proc.stderr and "Traceback" not in proc.stderr and not (tmp_path / "log").exists()
