"""`companion bench follower --tick-cpu N` prints the CPU per tick of both tick paths."""

import re

from companion.cli import main


def test_tick_cpu_prints_both_paths(capsys):
    assert main(["bench", "follower", "--tick-cpu", "600"]) == 0
    out = capsys.readouterr().out
    assert "600 ticks of the survey spiral" in out
    for name in ("tick", "tick_reference"):
        m = re.search(rf"^\s+{name}\s+median\s+([\d.]+) us\s+p99\s+([\d.]+) us", out, re.M)
        assert m, out
        assert 0.0 < float(m.group(1)) <= float(m.group(2))
    gammas = re.findall(r"gamma ([\d.]+) of ", out)
    assert len(gammas) == 2 and gammas[0] == gammas[1] and float(gammas[0]) > 0.5  # same flight


def test_tick_cpu_bad_count_exits_2(capsys):
    assert main(["bench", "follower", "--tick-cpu", "5"]) == 2
    assert "--tick-cpu" in capsys.readouterr().err
