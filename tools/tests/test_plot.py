import json
import subprocess

import numpy as np
import pytest

from conftest import entry_point, simulate_case1, synthetic_records, write_truth_log
from dat_tools import plot

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def case1_recs():
    return simulate_case1(steps=1500)


@pytest.fixture
def run_dir(tmp_path, dat, case1_recs):
    d = tmp_path / "paper-case1"
    d.mkdir()
    write_truth_log(d / "log.lcm", dat, case1_recs)
    (d / "summary.json").write_text(json.dumps({"scenario": "paper-case1", "algorithm": 1}))
    return d


def test_pngs_in_run_dir(run_dir, capsys):
    assert plot.main([str(run_dir)]) == 0
    for name in plot.FIGURES:
        f = run_dir / f"{name}.png"
        assert f.read_bytes()[:8] == PNG
        assert f.stat().st_size > 10_000
    assert "wrote" in capsys.readouterr().err


def test_pdf_and_out_dir(run_dir, tmp_path):
    out = tmp_path / "figs"
    assert plot.main([str(run_dir / "log.lcm"), "--pdf", "--out", str(out)]) == 0
    for name in plot.FIGURES:
        assert (out / f"{name}.pdf").read_bytes()[:5] == b"%PDF-"
    assert not list(run_dir.glob("*.png"))


def test_figure_content(dat, case1_recs):
    from conftest import truth_msg

    msgs = [truth_msg(dat, r) for r in case1_recs]
    run = plot.Run(msgs)
    n = 10
    x0 = case1_recs[0]["x"]
    # tracking errors computed from the raw records
    pe = [np.abs(r["x"] - r["r"].mean(axis=0)).max() for r in case1_recs]
    ve = [np.abs(r["v"] - r["vr"].mean(axis=0)).max() for r in case1_recs]
    assert np.allclose(run.pos_err(), pe) and np.allclose(run.vel_err(), ve)
    # the simulated paper case 1 does track: the errors shrink
    assert pe[-1] < 0.1 * pe[0] and ve[-1] < 0.5 * max(ve)
    figs = plot.make_figures(run, "case 1")
    ax = figs["positions"].axes[0]
    lines = ax.get_lines()
    assert len(lines) == 2 * n + 2
    squares = [l for l in lines if l.get_marker() == "s"]
    assert len(squares) == n
    assert np.allclose([(l.get_xdata()[0], l.get_ydata()[0]) for l in squares], x0[:, :2])
    dot = [l for l in lines if l.get_marker() == "o"]
    assert np.allclose([dot[0].get_xdata()[0], dot[0].get_ydata()[0]], case1_recs[0]["r"].mean(axis=0))
    avg = [l for l in lines if l.get_linestyle() == "--"][0]
    assert len(avg.get_xdata()) == len(case1_recs)
    te = figs["tracking_error"].axes[0]
    assert te.get_yscale() == "log" and len(te.get_lines()) == 2
    assert np.allclose(te.get_lines()[0].get_ydata(), pe)
    fa = figs["filter"].axes
    assert len(fa) == 2
    # the final TRUTH (u = w = 0) is left out of filter and control plots
    assert len(fa[0].get_lines()[0].get_xdata()) == len(case1_recs) - 1
    assert np.allclose(figs["control"].axes[1].get_lines()[3].get_ydata(),
                       [r["u"][3, 1] for r in case1_recs[:-1]])
    for f in figs.values():
        f.clf()


def test_p1_components_over_time(tmp_path, dat):
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 10, 20, 30], n=3, p=1))
    from dat_tools.export import collect_truth
    from dat_tools._common import read_log

    run = plot.Run(collect_truth(read_log(log)))
    figs = plot.make_figures(run, "p1")
    ax = figs["positions"].axes[0]
    assert len(figs["positions"].axes) == 1 and ax.get_xlabel() == "t (s)"
    first = ax.get_lines()[0]
    assert np.allclose(first.get_xdata(), [0, 0.01, 0.02, 0.03])
    assert np.allclose(first.get_ydata(), [0, 10, 20, 30])
    assert plot.main([str(log)]) == 0
    assert (tmp_path / "positions.png").read_bytes()[:8] == PNG


def test_errors(tmp_path, capsys):
    assert plot.main([str(tmp_path)]) == 1  # no log.lcm in it
    assert "no such log file" in capsys.readouterr().err


def test_console_script(run_dir):
    r = subprocess.run([entry_point("dat-plot"), str(run_dir)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (run_dir / "tracking_error.png").exists()


def test_gaps_are_only_a_warning(tmp_path, dat, capsys):
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 10, 20, 40, 50], n=2, p=2))
    assert plot.main([str(tmp_path)]) == 0
    assert "warning: missing TRUTH steps" in capsys.readouterr().err
    assert (tmp_path / "positions.png").read_bytes()[:8] == PNG


def test_p3_one_panel_per_component(tmp_path, dat):
    from dat_tools.export import collect_truth
    from dat_tools._common import read_log

    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 10, 20], n=2, p=3))
    run = plot.Run(collect_truth(read_log(log)))
    assert run.x.shape == (3, 2, 3)
    figs = plot.make_figures(run, "p3")
    for name in ("positions", "velocities", "filter", "control"):
        assert len(figs[name].axes) == 3
    z = figs["positions"].axes[2].get_lines()[1]  # agent 1, component 2 over time
    assert np.allclose(z.get_ydata(), [10.2, 20.2, 30.2])
