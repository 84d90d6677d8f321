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


def test_bench_follower_identification_table(capsys):
    args = ["bench", "follower", "--shapes", "test2", "--speeds", "0.7", "--laws", "ours",
            "--identification"]
    assert main(args) == 0
    out = capsys.readouterr().out
    rows = [line.split() for line in out.splitlines() if line.startswith("test2 ")]
    ident_rows = [r for r in rows if len(r) == 9 and r[3] in ("on", "off")]
    assert len(ident_rows) == 18  # 3 lags x 3 hover thrusts x on/off
    for r in ident_rows:
        assert r[3] in ("on", "off") and float(r[4]) > 0.0
    # With the identification on, a 0.2 s lag on a 0.49 vehicle is identified within 30 %.
    on = next(r for r in ident_rows if r[1:4] == ["0.20", "0.49", "on"])
    assert abs(float(on[7].split("/")[0]) - 0.2) <= 0.06

