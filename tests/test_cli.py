"""The command line: sub-commands offered, bad arguments exit 2 with one line."""

import pytest

from companion.cli import _join_negative_pairs, build_parser, main


def test_all_commands_and_benchmarks_are_offered():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert {"run", "plan", "demo", "report", "bench"} <= set(sub.choices)
    bench = next(a for a in sub.choices["bench"]._actions if a.dest == "benchmark")
    assert {"planner", "follower", "coverage", "e2e", "faults"} <= set(bench.choices)


def test_negative_start_pairs_are_values_not_options():
    assert _join_negative_pairs(["plan", "--start", "-9,9", "--out", "x"]) == ["plan", "--start=-9,9", "--out", "x"]
    args = build_parser().parse_args(_join_negative_pairs(["run", "--start", "-9,-4.5"]))
    assert args.start == "-9,-4.5"


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["run", "--url", "bogus://x"], "bogus://x"),
        (["run", "--start", "1,2,3"], "--start"),
        (["run", "--map", "/nonexistent/map.yaml"], "no such map file"),
        (["run", "--config", "/nonexistent/c.yaml"], "no such config file"),
        (["run", "--duration", "-3"], "--duration"),
        (["report", "/nonexistent-log-dir"], "not a flight log folder"),
    ],
)
def test_bad_input_exits_2_with_one_line(argv, fragment, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0], err


def test_unknown_option_exits_2(capsys):
    with pytest.raises(SystemExit) as info:
        main(["run", "--no-such-option"])
    assert info.value.code == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
