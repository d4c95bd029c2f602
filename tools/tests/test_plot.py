import json
import os
import stat
import subprocess
from types import SimpleNamespace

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
    err = capsys.readouterr().err
    assert err == "dat-plot: wrote " + ", ".join(str(run_dir / f"{name}.png") for name in plot.FIGURES) + "\n", err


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


def test_out_that_cannot_be_a_directory_is_an_error(run_dir, tmp_path, capsys):
    (tmp_path / "afile").write_text("x")
    assert plot.main([str(run_dir / "log.lcm"), "--out", str(tmp_path / "afile")]) == 1  # was a traceback
    err = capsys.readouterr().err
    assert f"dat-plot: error: --out {tmp_path / 'afile'}: not a directory (a file of that name exists)" in err, err
    assert plot.main([str(run_dir / "log.lcm"), "--out", str(tmp_path / "afile" / "sub")]) == 1
    err = capsys.readouterr().err
    # the path in the way is named: afile, not the afile/sub being made
    assert (f"dat-plot: error: cannot create the output directory {tmp_path / 'afile' / 'sub'}: "
            f"{tmp_path / 'afile'} is not a directory\n") in err, err
    assert "File exists" not in err


def test_console_script(run_dir):
    r = subprocess.run([entry_point("dat-plot"), str(run_dir)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (run_dir / "tracking_error.png").exists()


def test_gaps_are_only_a_warning(tmp_path, dat, capsys):
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 10, 20, 40, 50], n=2, p=2))
    assert plot.main([str(tmp_path)]) == 0
    assert f"warning: {log}: missing TRUTH steps" in capsys.readouterr().err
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


def diverging_records(rows=80, n=3, p=2, growth=1e4, every=10):
    """A run going unstable like an SIL run with too large a dt: every state
    grows growth x per TRUTH, alternating in sign between agents, up to
    ~1e312: past the largest double, so x, v, u, w end in +-inf (and w in NaN),
    as a float run's TRUTH may; r, vr stay small."""
    recs = []
    sign = np.array([(-1) ** i * (i + 1) for i in range(n)], dtype=float)[:, None] * np.ones((n, p))
    sign[:, 1:] *= -1
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(rows):
            g = np.float64(growth) ** k
            x = 0.1 * sign * g
            recs.append(dict(step=k * every, t=k * every * 1e-3, x=x, v=10 * x, r=0.1 * sign, vr=0 * sign,
                             u=1e3 * x, w=np.where(np.isinf(x), np.nan, 5 * x)))
    assert np.isinf(recs[-1]["u"]).all() and np.isnan(recs[-1]["w"]).all()
    assert any(np.isfinite(r["u"]).all() and np.abs(r["u"]).max() > 1e300 for r in recs)  # finite, past the limit
    return recs


@pytest.mark.filterwarnings("error")  # nor any overflow warning from matplotlib
def test_diverged_run_is_drawn(tmp_path, dat, capsys):
    """A diverged run: every figure is written, exit 0, no traceback; its axes
    are symlog (the growth shows), values past the plotting limit (and +-inf)
    are marked, and the titles say where it diverges."""
    import matplotlib.pyplot as plt

    plt.close("all")  # figures other tests left open would warn
    d = tmp_path / "unstable"
    d.mkdir()
    write_truth_log(d / "log.lcm", dat, diverging_records())
    (d / "summary.json").write_text(json.dumps({"scenario": "unstable", "algorithm": 1,
                                                "status": "agent error"}))
    assert plot.main([str(d)]) == 0
    err = capsys.readouterr().err
    assert "Traceback" not in err and "error:" not in err and "Warning" not in err
    for name in plot.FIGURES:
        assert (d / f"{name}.png").read_bytes()[:8] == PNG, name


def test_diverged_figure_content(dat):
    import matplotlib.pyplot as plt
    from conftest import truth_msg

    recs = diverging_records()
    run = plot.Run([truth_msg(dat, r) for r in recs])
    figs = plot.make_figures(run, "unstable")
    pos = figs["positions"].axes[0]
    assert pos.get_xscale() == pos.get_yscale() == "symlog"
    for name in ("filter", "control"):
        for ax in figs[name].axes:
            assert ax.get_yscale() == "symlog"
            lo, hi = ax.get_ylim()
            assert np.isfinite([lo, hi]).all() and hi >= plot.PLOT_LIMIT and lo <= -plot.PLOT_LIMIT
            crosses = [l for l in ax.get_lines() if l.get_marker() == "x" and len(l.get_xdata())]
            assert crosses and np.all(np.abs(crosses[0].get_ydata()) == plot.PLOT_LIMIT)
    # the initial positions stay where they are (inside the linear part of the axis)
    squares = [l for l in pos.get_lines() if l.get_marker() == "s"]
    assert np.allclose([(l.get_xdata()[0], l.get_ydata()[0]) for l in squares], recs[0]["x"])
    assert "diverges: max $|u_i|$ reaches" in figs["control"]._suptitle.get_text()
    assert "non-finite $|w_i|$ from t = 0.78 s" in figs["filter"]._suptitle.get_text()
    assert figs["tracking_error"].axes[0].get_ylim()[1] <= 10 * plot.PLOT_LIMIT
    assert "NaN values not drawn" in " ".join(t.get_text() for ax in figs["filter"].axes for t in ax.texts)
    for f in figs.values():
        plt.close(f)


def test_stable_run_keeps_linear_axes(dat, case1_recs):
    import matplotlib.pyplot as plt
    from conftest import truth_msg

    run = plot.Run([truth_msg(dat, r) for r in case1_recs])
    figs = plot.make_figures(run, "case 1")
    for name in ("positions", "velocities"):
        ax = figs[name].axes[0]
        assert ax.get_xscale() == ax.get_yscale() == "linear"
        assert "diverges" not in figs[name]._suptitle.get_text()
    for f in figs.values():
        plt.close(f)


def test_a_figure_that_cannot_be_drawn(run_dir, monkeypatch, capsys):
    """One line naming the figure and why, the others written, exit 1."""
    def broken(run, title, name):
        raise ValueError("arange: cannot compute length")

    (run_dir / "control.png").write_bytes(PNG + b"an older run's")  # not this run's: removed
    monkeypatch.setitem(plot.BUILDERS, "control", broken)
    assert plot.main([str(run_dir)]) == 1
    err = capsys.readouterr().err
    assert "dat-plot: error: cannot draw control.png: ValueError: arange: cannot compute length" in err
    assert ("1 of 5 figures not drawn (control.png); removed control.png (not written by this dat-plot, so "
            "possibly of an older run)") in err, err
    assert "Traceback" not in err
    assert not (run_dir / "control.png").exists()
    for name in ("positions", "velocities", "tracking_error", "filter"):
        assert (run_dir / f"{name}.png").read_bytes()[:8] == PNG


def test_decade_ticks():
    assert plot._decade_ticks(0.5, 2e3) == [1.0, 10.0, 100.0, 1000.0]
    t = plot._decade_ticks(-1e301, 1e301, linthresh=1.0)
    assert 0.0 in t and len(t) <= 9 and max(t) == 1e300 and min(t) == -1e300
    assert not any(0 < abs(v) < 1e50 for v in t)  # no decade label on top of 0


def test_title_from_the_summary_of_the_log_s_run_only(tmp_path):
    """The figures' title is the summary's scenario (and a failed run's
    status) when summary.json is of the log's run, or has no run (older
    summaries); a summary of another run next to the log is not used."""
    from types import SimpleNamespace

    d = tmp_path / "dir"
    d.mkdir()
    msgs = [SimpleNamespace(run=7)]
    (d / "summary.json").write_text(json.dumps({"scenario": "case", "algorithm": 1, "status": "agent died", "run": 7}))
    assert plot._title(d, msgs) == "case, Algorithm 1, agent died"
    (d / "summary.json").write_text(json.dumps({"scenario": "case", "algorithm": 2}))
    assert plot._title(d, msgs) == "case, Algorithm 2"
    (d / "summary.json").write_text(json.dumps({"scenario": "case", "algorithm": 1, "run": 8}))
    assert plot._title(d, msgs) == "dir (run 7)"


def _old_figures(d):
    for name in plot.FIGURES:
        (d / f"{name}.png").write_bytes(PNG + b"an older run's " + name.encode())


def test_a_file_size_limit_leaves_no_truncated_or_stale_figure(run_dir):
    """`ulimit -f` below a figure's size: the write fails (EFBIG); no
    truncated positions.png is left (it was, beside the previous run's other
    four figures), the older figures are removed, the message says so, exit 1."""
    import resource
    import sys

    _old_figures(run_dir)
    r = subprocess.run([sys.executable, "-B", "-m", "dat_tools.plot", str(run_dir)], capture_output=True, text=True,
                       preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (8192, 8192)))
    assert r.returncode == 1, r.stderr
    assert "Traceback" not in r.stderr
    assert f"dat-plot: error: cannot write {run_dir / 'positions.png'}: File too large" in r.stderr, r.stderr
    assert "removed positions.png, velocities.png, tracking_error.png, filter.png, control.png " \
           "(not written by this dat-plot, so possibly of an older run)" in r.stderr, r.stderr
    assert sorted(f.name for f in run_dir.iterdir()) == ["log.lcm", "summary.json"]  # no temporary file either


def test_a_figure_that_cannot_be_written_leaves_no_stale_figure(run_dir, capsys):
    """tracking_error.png cannot be replaced (a directory of that name): the
    two figures before it are this run's, and filter.png and control.png of
    the previous run are removed (they were kept, looking current). The
    directory is named for blocking the write only: it is no older figure
    ('could not remove tracking_error.png (Is a directory): ... possibly of an
    older run' was said too)."""
    _old_figures(run_dir)
    (run_dir / "tracking_error.png").unlink()
    (run_dir / "tracking_error.png").mkdir()
    assert plot.main([str(run_dir)]) == 1
    err = capsys.readouterr().err
    assert f"dat-plot: error: cannot write {run_dir / 'tracking_error.png'}: Is a directory" in err, err
    assert "removed filter.png, control.png (not written by this dat-plot, so possibly of an older run)" in err, err
    assert "could not remove" not in err, err
    assert f"wrote {run_dir / 'positions.png'}, {run_dir / 'velocities.png'}" in err
    for name in ("positions", "velocities"):
        data = (run_dir / f"{name}.png").read_bytes()
        assert data[:8] == PNG and b"older run" not in data
    assert not (run_dir / "filter.png").exists() and not (run_dir / "control.png").exists()
    assert not list(run_dir.glob(".*.tmp"))


def test_an_older_figure_that_cannot_be_removed_is_named(run_dir, monkeypatch, capsys):
    """An older run's filter.png that cannot be removed (here unlink raises EACCES: as
    root no permission stops it) is named with the reason, after the write failure,
    so that it is not taken for this run's figure."""
    import errno
    import pathlib

    _old_figures(run_dir)
    (run_dir / "tracking_error.png").unlink()
    (run_dir / "tracking_error.png").mkdir()
    real_unlink = pathlib.Path.unlink

    def unlink(self, *a, **kw):
        if self.name == "filter.png":
            raise PermissionError(errno.EACCES, "Permission denied", str(self))
        return real_unlink(self, *a, **kw)

    monkeypatch.setattr(pathlib.Path, "unlink", unlink)
    assert plot.main([str(run_dir)]) == 1
    err = capsys.readouterr().err
    assert "; removed control.png (not written by this dat-plot, so possibly of an older run)" in err, err
    assert ("; could not remove filter.png (Permission denied): not written by this dat-plot, possibly of an "
            "older run") in err, err


def test_figures_are_the_same_bytes_as_before(run_dir, tmp_path):
    """Through the temporary file: the same bytes as matplotlib writes to the
    path itself (the figures of a good run are unchanged), with a new file's mode."""
    import matplotlib.pyplot as plt
    from dat_tools._common import read_log
    from dat_tools.export import collect_truth

    old = os.umask(0o022)
    try:
        assert plot.main([str(run_dir), "--out", str(tmp_path / "a")]) == 0
    finally:
        os.umask(old)
    run = plot.Run(collect_truth(read_log(run_dir / "log.lcm")))
    fig = plot.BUILDERS["control"](run, plot._title(run_dir, [SimpleNamespace(run=4242)]), "control")
    fig.savefig(tmp_path / "ref.png", dpi=120, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)
    assert (tmp_path / "a" / "control.png").read_bytes() == (tmp_path / "ref.png").read_bytes()
    assert stat.S_IMODE(os.stat(tmp_path / "a" / "control.png").st_mode) == 0o644


def test_command_slice_drops_only_a_final_row_without_a_command(dat):
    """The final TRUTH (u = w = 0) is left out; a last row with a command is not."""
    from conftest import truth_msg

    recs = synthetic_records([0, 10, 20, 30], n=2, p=2)  # u = 1, w = 0.5 on every row
    run = plot.Run([truth_msg(dat, r) for r in recs])
    assert run.command_slice() == slice(0, 4)
    recs[-1]["u"] = 0 * recs[-1]["u"]
    run = plot.Run([truth_msg(dat, r) for r in recs])
    assert run.command_slice() == slice(0, 4)  # w is not 0: a command
    recs[-1]["w"] = 0 * recs[-1]["w"]
    run = plot.Run([truth_msg(dat, r) for r in recs])
    assert run.command_slice() == slice(0, 3)


def test_a_cut_off_log_of_a_completed_run_warns_of_its_lost_end(tmp_path, dat, capsys):
    """No EVENT end (lost in the cut): the summary of the log's run, status ok,
    steps_done 50, says where the last TRUTH must be: a warning, figures drawn."""
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 10, 20, 30], n=2, p=2))
    (tmp_path / "summary.json").write_text(json.dumps({"run": 4242, "status": "ok", "steps_done": 50}))
    assert plot.main([str(tmp_path)]) == 0
    err = capsys.readouterr().err
    assert (f"dat-plot: warning: {log}: missing TRUTH steps at the end: last TRUTH step 30, run ended at step 50"
            in err), err
    assert (tmp_path / "control.png").read_bytes()[:8] == PNG


def test_a_run_directory_without_a_log_is_named_as_such(tmp_path, capsys):
    """A run directory without log.lcm (dat-batch --no-log): the message says so,
    as dat-export's and dat-inspect's do (it said only 'DIR/log.lcm: no such log file')."""
    (tmp_path / "nolog").mkdir()
    assert plot.main([str(tmp_path / "nolog")]) == 1
    err = capsys.readouterr().err
    assert f"{tmp_path / 'nolog' / 'log.lcm'}: no such log file (the directory {tmp_path / 'nolog'} has no log.lcm)" \
        in err, err


def test_an_undecodable_truth_is_named_and_salvage_plots_the_rest(run_dir, capsys):
    """A TRUTH whose n is 100000 failed the plot with 'undecodable dat.truth_t:
    unpack requires a buffer of 24 bytes', naming no message. Now its index,
    log event, byte and the step before it (exit 1, nothing drawn); with
    --salvage it is skipped with a warning and the rest are plotted."""
    from conftest import PREFIX, patch_message, set_truth_n

    log = run_dir / "log.lcm"
    ev = patch_message(log, PREFIX + "TRUTH", 7, set_truth_n)
    pos = (f"channel {PREFIX}TRUTH: TRUTH message 7 (log event {ev.num} at byte {ev.byte}, after step 60) "
           "does not decode as dat.truth_t (")
    assert plot.main([str(run_dir)]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"dat-plot: error: {log}: {pos}") and err.endswith(
        " (--salvage skips it and plots the rest)\n") and err.count("\n") == 1, err
    assert not list(run_dir.glob("*.png"))
    assert plot.main([str(run_dir), "--salvage"]) == 0
    err = capsys.readouterr().err
    assert f"dat-plot: warning: {log}: {pos.replace('TRUTH message 7', 'skipped 1 undecodable TRUTH message(s) of 151: TRUTH message 7')}" in err, err
    assert all((run_dir / f"{name}.png").read_bytes()[:8] == PNG for name in plot.FIGURES)


# ---------------------------------------------------------------- from a hand mutation audit
def test_axis_scale_thresholds():
    """The documented thresholds of the symlog axes (plot._scale, linthresh or None for linear):
    growth by over 1e4x past the early range (the first tenth of the rows), or values past 1e100,
    linear up to the initial range;
    with transient (u, w), an initial transient over 50x the late-time range (the second half)."""
    K = 100
    k = np.arange(K)

    def rows(v):  # [K] -> [K, 2 agents, 2 components], the row maxima v (signs mixed)
        a = np.zeros((K, 2, 2))
        a[:, 0, 0], a[:, 1, 1] = v, -0.5 * v
        return a

    # 1 over the first tenth, then exponential growth to 2e4 (1e4 x the early range is exceeded;
    # the first half's maximum, 2e4 ** (39/89) = 77, is not the early range)
    grow = np.where(k < 10, 1.0, 2e4 ** ((k - 10) / 89.0))
    assert plot._scale(rows(grow)) == pytest.approx(1.0)
    assert plot._scale(rows(grow / 4.0 * np.where(k < 10, 4.0, 1.0))) is None  # to 5e3: linear
    # the linthresh is the initial range: max |data[0]|, or of the first row not all 0 (here 0.5,
    # while the early range that the growth is measured against is 1)
    late_start = np.where(k < 10, 1.0, 1e5)
    late_start[:3] = 0.0, 0.0, 0.5
    assert plot._scale(rows(late_start)) == pytest.approx(0.5)
    # past LINEAR_MAX without 1e4x growth: 1e98 -> 1e101 (1000x)
    big = np.where(k < 10, 1e98, 1e101)
    assert plot._scale(rows(big)) == pytest.approx(1e98)
    assert plot._scale(rows(big / 10.0)) is None  # 1e97 -> 1e100: not past it
    # an initial transient: 1000 over 5 rows, then 1 (the last row 0.5): linthresh = the late range, 1
    tr = np.where(k < 5, 1000.0, 1.0)
    tr[-1] = 0.5
    assert plot._scale(rows(tr), transient=True) == pytest.approx(1.0)
    assert plot._scale(rows(tr)) is None  # not transient: the early range is the transient's
    assert plot._scale(rows(np.where(k < 5, 40.0, 1.0)), transient=True) is None  # 40x: linear


def _synthetic_run(dat, steps, n, p):
    from conftest import truth_msg

    return plot.Run([truth_msg(dat, r) for r in synthetic_records(steps, n=n, p=p)])


def test_agent_colours_and_legend_up_to_their_limits(dat):
    """Up to 10 agents are drawn in tab10's colours (agent i in colour i), more along viridis
    (first to last); up to 12 agents have a legend, more none (it would cover the plot)."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import to_rgba

    for n in (10, 11, 12, 13):
        figs = plot.make_figures(_synthetic_run(dat, [0, 10, 20], n, 2), "colours")
        ax = figs["positions"].axes[0]
        agents = [l for l in ax.get_lines() if str(l.get_label()).startswith("agent ")]
        assert [l.get_label() for l in agents] == [f"agent {i}" for i in range(n)]
        cols = [to_rgba(l.get_color()) for l in agents]
        if n <= 10:
            assert cols == [plt.get_cmap("tab10")(i) for i in range(n)], n
        else:
            assert cols == [plt.get_cmap("viridis")(i / (n - 1)) for i in range(n)], n
        assert (ax.get_legend() is not None) == (n <= 12), n
        assert (figs["control"].axes[0].get_legend() is not None) == (n <= 12), n
        for f in figs.values():
            plt.close(f)


def test_one_nan_is_one_value_and_an_ok_status_is_not_in_the_title(tmp_path, dat):
    """The panel's note counts NaN values: '1 NaN value not drawn', '2 NaN values ...'; a summary
    whose status is "ok" gives the title scenario and algorithm only (a failed run's status is added)."""
    import matplotlib.pyplot as plt

    run = _synthetic_run(dat, [0, 10, 20, 30], 2, 2)
    run.x[1, 0, 0] = np.nan
    run.v[1, 0, 0] = run.v[2, 1, 1] = np.nan
    figs = plot.make_figures(run, "nan")
    assert [t.get_text() for t in figs["positions"].axes[0].texts] == ["1 NaN value not drawn"]
    assert [t.get_text() for t in figs["velocities"].axes[0].texts] == ["2 NaN values not drawn"]
    for f in figs.values():
        plt.close(f)
    (tmp_path / "summary.json").write_text(json.dumps({"scenario": "case", "algorithm": 1, "status": "ok", "run": 7}))
    assert plot._title(tmp_path, [SimpleNamespace(run=7)]) == "case, Algorithm 1"


def test_p1_initial_values_are_squares_and_the_initial_average_a_dot_at_t_0(dat):
    """For p = 1 (components over time) the squares are each agent's value at t = 0 and the dot
    the input average at t = 0 (r = 2x: 2 * mean x(0)), not the values at the end."""
    import matplotlib.pyplot as plt

    run = _synthetic_run(dat, [0, 10, 20, 30], 3, 1)  # x_i(t) = step + 10 i
    for name, x0, avg0 in (("positions", [0.0, 10.0, 20.0], 20.0), ("velocities", [0.0, -10.0, -20.0], 10.0 / 3)):
        fig = plot.make_figures(run, "p1")[name]
        lines = fig.axes[0].get_lines()
        squares = [l for l in lines if l.get_marker() == "s"]
        assert np.allclose([(l.get_xdata()[0], l.get_ydata()[0]) for l in squares], [(0.0, v) for v in x0]), name
        dots = [l for l in lines if l.get_marker() == "o"]
        assert len(dots) == 1 and np.allclose((dots[0].get_xdata()[0], dots[0].get_ydata()[0]), (0.0, avg0)), name
        plt.close("all")


def test_tracking_error_limits_pad_the_data_by_5_percent_in_log_space(dat):
    """The tracking error's y axis (log) spans its positive values with 5% of their decades
    added on each side (set by _set_limits, not the autoscaler)."""
    import matplotlib.pyplot as plt

    run = _synthetic_run(dat, [0, 10, 20, 30], 2, 2)
    run.x[:, :, :] = run.ravg[:, None, :] + np.array([1e-3, 1e-2, 1e-1, 1.0])[:, None, None]
    run.v[:, :, :] = run.vravg[:, None, :] + 0.5
    fig = plot.make_figures(run, "te")["tracking_error"]
    lo, hi = fig.axes[0].get_ylim()
    span = 3.0  # decades, 1e-3 to 1
    assert (np.log10(lo), np.log10(hi)) == pytest.approx((-3 - 0.05 * span, 0.05 * span))
    plt.close("all")


def test_one_truth_with_u_and_w_0_is_its_own_command_row(dat):
    """A run of a single TRUTH (u = w = 0) keeps it in filter and control (the final row is left
    out only when there is another): one point, not an empty plot that cannot be drawn."""
    import matplotlib.pyplot as plt

    run = _synthetic_run(dat, [0], 2, 2)
    run.u[:] = 0.0
    run.w[:] = 0.0
    assert run.command_slice() == slice(0, 1)
    figs = plot.make_figures(run, "one")
    assert [len(l.get_xdata()) for l in figs["control"].axes[0].get_lines()] == [1, 1]
    plt.close("all")


def test_short_transients_and_the_decade_tick_count(tmp_path):
    """A transient needs 4 rows (1000 then 1, 1, 1: linthresh 1; 3 rows: linear); _decade_ticks
    keeps every decade up to 9 of them (1 to 1e8) and every 2nd from 10 on (1 to 1e9); a summary
    that is not an object (a JSON array) gives the title from the directory, not a traceback."""
    def rows(v):
        a = np.zeros((len(v), 1, 1))
        a[:, 0, 0] = v
        return a

    assert plot._scale(rows([1000.0, 1.0, 1.0, 1.0]), transient=True) == pytest.approx(1.0)
    assert plot._scale(rows([1000.0, 1.0, 1.0]), transient=True) is None
    assert plot._decade_ticks(1.0, 1e8) == [10.0 ** e for e in range(9)]
    assert plot._decade_ticks(1.0, 1e9) == [1.0, 1e2, 1e4, 1e6, 1e8]
    (tmp_path / "summary.json").write_text("[1, 2]")
    assert plot._title(tmp_path, [SimpleNamespace(run=7)]) == f"{tmp_path.name} (run 7)"


def test_a_diverged_run_s_axis_labels_crosses_of_both_signs_and_its_peak(dat):
    """A symlog axis says so in its label; values past -1e300 (and -inf) are drawn at -1e300,
    those past +1e300 at +1e300 (crosses of both signs); the control title gives the peak finite
    |u| and when: agent 2's u = 100 * 3 * 1e4**k is 3e306 at row 76 (t = 0.76 s), inf after."""
    import matplotlib.pyplot as plt
    from conftest import truth_msg

    assert [list(x) for x in plot._clip([np.inf, -np.inf, -2e300, 5.0])] == \
        [[1e300, -1e300, -1e300, 5.0], [True, True, True, False]]
    run = plot.Run([truth_msg(dat, r) for r in diverging_records()])
    figs = plot.make_figures(run, "unstable")
    pos = figs["positions"].axes[0]
    assert (pos.get_xlabel(), pos.get_ylabel()) == ("$x_{i1}$ (symlog)", "$x_{i2}$ (symlog)")
    for ax in figs["control"].axes:
        assert ax.get_ylabel().endswith(" (symlog)"), ax.get_ylabel()
        ys = np.concatenate([l.get_ydata() for l in ax.get_lines() if l.get_marker() == "x" and len(l.get_xdata())])
        assert set(ys) == {-plot.PLOT_LIMIT, plot.PLOT_LIMIT}
    assert "diverges: max $|u_i|$ reaches 3.0e+306 at t = 0.76 s" in figs["control"]._suptitle.get_text(), \
        figs["control"]._suptitle.get_text()
    for f in figs.values():
        plt.close(f)


def test_decade_ticks_at_the_ends_of_a_symlog_range():
    """On a symlog axis, 0 is a tick when the range starts at 0, and -linthresh when the range
    reaches down to it exactly (both ends are inside [lo, hi])."""
    assert plot._decade_ticks(0.0, 1e5, linthresh=1.0) == [0.0, 1.0, 10.0, 100.0, 1e3, 1e4, 1e5]
    assert plot._decade_ticks(-1.0, 1e5, linthresh=1.0) == [-1.0, 0.0, 1.0, 10.0, 100.0, 1e3, 1e4, 1e5]
    assert plot._decade_ticks(-1e5, 0.0, linthresh=1.0) == [-1e5, -1e4, -1e3, -100.0, -10.0, -1.0, 0.0]


def test_a_figure_not_drawn_with_no_older_file_names_nothing_to_remove(run_dir, monkeypatch, capsys):
    """A figure that cannot be drawn and has no file of an older run: the message names it and
    the figures written, and no file it 'could not remove' (there was none: not an error)."""
    def broken(run, title, name):
        raise ValueError("no")

    monkeypatch.setitem(plot.BUILDERS, "control", broken)
    assert plot.main([str(run_dir)]) == 1
    err = capsys.readouterr().err
    written = ", ".join(str(run_dir / f"{name}.png") for name in plot.FIGURES[:4])
    assert err.endswith(f"dat-plot: error: 1 of 5 figures not drawn (control.png); wrote {written}\n"), err
    assert "remove" not in err
