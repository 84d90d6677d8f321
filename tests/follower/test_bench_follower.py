"""`companion bench follower` runs and prints the table with the goal verdicts."""

from companion.cli import main


def test_bench_follower_prints_rows_and_verdicts(capsys):
    assert main(["bench", "follower", "--shapes", "test1", "--speeds", "0.7", "--laws", "thesis,ours"]) == 0
    out = capsys.readouterr().out
    rows = [line for line in out.splitlines() if line.startswith("test1")]
    assert len(rows) == 2
    ours = next(r for r in rows if " ours " in r).split()
    assert float(ours[4]) <= 0.05 and ours[-1] == "met"  # RMSE column, verdict
    assert "tick (ours): median" in out


def test_bench_follower_bad_arguments_exit_2(capsys):
    assert main(["bench", "follower", "--shapes", "bogus"]) == 2
    assert "unknown shape 'bogus'" in capsys.readouterr().err
    assert main(["bench", "follower", "--speeds", "fast"]) == 2
