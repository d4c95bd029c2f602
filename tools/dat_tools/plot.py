"""dat-plot: the paper's figures (Figs. 2-5 style) from an SIL run.

    dat-plot LOG|RUN_DIR [--pdf] [--out DIR]

Reads the TRUTH messages of LOG (or RUN_DIR/log.lcm; validated as by
dat-export, except that missing steps are only a warning) and writes, into RUN_DIR (the log's directory) or --out DIR:

  positions.png         x_i: component 0 vs 1, initial positions as squares,
                        the initial input average (1/n) sum r_j(0) as a dot,
                        and the trajectory of the input average (dashed)
  velocities.png        the same for v_i and the input velocity average
  tracking_error.png    max_i ||x_i - avg r||_inf and max_i ||v_i - avg vr||_inf
                        over time, log scale
  filter.png            the filter outputs w_i over time, one panel per component
  control.png           the control inputs u_i over time, one panel per component
                        (symlog y axis, linear below the late-time range, when
                        the initial transient is over 50x larger than that)

A diverged run is drawn too: an axis whose values grow by over 1e4x past
their early-time range (or exceed 1e100) gets a symlog scale, linear up to that
early range, so the growth shows as straight lines; values beyond +-1e300 and
+-inf are drawn at +-1e300 and marked with red crosses, NaN is left out (the
panel says how many), and the figure's title gives the peak and when it was
reached.  A figure that still cannot be drawn is reported on one line and the
others are written (exit 1).

Each figure is written whole or not at all (into a temporary file beside it,
renamed into place).  When one cannot be written (a full disk, no permission)
dat-plot stops (exit 1); whenever a figure was not drawn or not written, the
figure files of an older run that this run did not replace are removed (the
message names them), so that no stale figure sits beside the new ones.
--out DIR is created if missing; a regular file of that name is an error.

For p = 1 and p = 3, positions.png and velocities.png show the components
over time instead (one panel per component, initial values as squares and
dot at t = 0), in place of the 2-D plane plot of p = 2.
--pdf writes PDF instead of PNG.  The TRUTH at the final step carries
u = w = 0 (no command exists for it); it is left out of filter/control plots.
The title comes from RUN_DIR/summary.json when there is one of the log's run
(its `run`); a completed run's steps_done there is the final TRUTH step when
the log has lost its EVENT "end" (a warning, as for missing steps).
A TRUTH that does not decode is an error naming it (its index, log event,
byte and the step before it); --salvage skips it (a warning) and plots the rest.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import FixedLocator, NullLocator  # noqa: E402

from ._common import ToolError, log_path, parser, read_log, run_main  # noqa: E402
from .export import collect_truth, summary_of_log  # noqa: E402
from .summary import read_summary  # noqa: E402

FIGURES = ("positions", "velocities", "tracking_error", "filter", "control")


class Run:
    """TRUTH as arrays: t[K], x/v/r/vr/u/w[K, n, p]."""

    def __init__(self, msgs):
        self.n, self.p = msgs[0].n, msgs[0].dim
        self.t = np.array([m.t for m in msgs])
        self.step = np.array([m.step for m in msgs])
        for f in ("x", "v", "r", "vr", "u", "w"):
            setattr(self, f, np.array([getattr(m, f) for m in msgs], dtype=float)[:, :, : self.p])
        self.ravg = self.r.mean(axis=1)
        self.vravg = self.vr.mean(axis=1)

    def pos_err(self):
        return np.abs(self.x - self.ravg[:, None, :]).max(axis=(1, 2))

    def vel_err(self):
        return np.abs(self.v - self.vravg[:, None, :]).max(axis=(1, 2))

    def command_slice(self):
        """Rows with a command (the final TRUTH has u = w = 0)."""
        k = len(self.t)
        if k > 1 and not np.any(self.u[-1]) and not np.any(self.w[-1]):
            return slice(0, k - 1)
        return slice(0, k)


def _agent_colors(n):
    cmap = plt.get_cmap("tab10" if n <= 10 else "viridis")
    return [cmap(i if n <= 10 else i / max(1, n - 1)) for i in range(n)]


PLOT_LIMIT = 1e300  # larger values (and +-inf) are drawn at +-PLOT_LIMIT, marked
LINEAR_MAX = 1e100  # an axis with larger values is never linear
GROWTH = 1e4  # growth past the early-time range that makes an axis symlog
CLIP_STYLE = dict(ls="none", marker="x", color="red", ms=7, mew=1.5, zorder=5)
CLIP_LABEL = f"beyond $\\pm${PLOT_LIMIT:.0e} (drawn there)"


def _clip(a):
    """(copy of a with +-inf and |values| > PLOT_LIMIT at +-PLOT_LIMIT, mask of those)."""
    a = np.asarray(a, dtype=float)
    with np.errstate(invalid="ignore"):
        over = np.isinf(a) | (np.abs(a) > PLOT_LIMIT)
    return np.where(over, np.copysign(PLOT_LIMIT, a), a), over


def _row_max(data):
    """max |data[k]| per row k (NaN ignored; NaN for an all-NaN row)."""
    a = np.abs(_clip(data)[0]).reshape(len(data), -1)
    out = np.full(len(a), np.nan)
    ok = ~np.all(np.isnan(a), axis=1)
    out[ok] = np.nanmax(a[ok], axis=1)
    return out


def _growth(data):
    """(initial range, row of the peak) when data grows past GROWTH x its early
    range (the first tenth of the rows) or past LINEAR_MAX, i.e. when a linear
    axis would show only the last steps of a divergence; None otherwise.  The
    initial range is max |data[0]| (or of the first row that is not all 0)."""
    rm = _row_max(data)
    pos = np.flatnonzero(rm > 0)
    if not len(pos):
        return None
    k = int(np.nanargmax(rm))
    head = rm[: max(1, len(rm) // 10)]
    early = np.nanmax(head) if np.any(head > 0) else rm[pos[0]]
    if rm[k] > GROWTH * early or rm[k] > LINEAR_MAX:
        return float(rm[pos[0]]), k
    return None


def _scale(data, transient=False):
    """A symlog linthresh for an axis of data [K, ...], or None for linear: with
    `transient`, for an initial transient over 50x the late-time range (the
    high-gain first steps of u and w) that range, so the steady part stays
    visible; for a divergence (_growth) the initial range, so the start and the
    growth both do."""
    rm = _row_max(data)
    if transient and len(rm) >= 4 and np.any(rm > 0):
        late = rm[len(rm) // 2:]
        late = np.nanmax(late) if np.any(late > 0) else 0.0
        if late > 0 and np.nanmax(rm) > 50 * late:
            return float(late)
    g = _growth(data)
    return g[0] if g else None


def _set_scale(ax, which, data, transient=False):
    """Makes the x or y axis of ax symlog when _scale says so."""
    lt = _scale(data, transient)
    if lt is None:
        return
    ax.margins(**{which: 0})  # see _set_limits
    if which == "x":
        ax.set_xscale("symlog", linthresh=lt)
        ax.set_xlabel(ax.get_xlabel() + " (symlog)")
    else:
        ax.set_yscale("symlog", linthresh=lt)
        ax.set_ylabel(ax.get_ylabel() + " (symlog)")
    _set_limits(ax, which, data)


def _set_limits(ax, which, data):
    """Limits of a (sym)log axis around data with 5% padding, set here: the
    autoscaler pads in log space and overflows near PLOT_LIMIT."""
    c = _clip(data)[0]
    if which == "y" and ax.get_yscale() == "log":
        with np.errstate(invalid="ignore"):
            c = np.where(c > 0, c, np.nan)
    if np.all(np.isnan(c)):
        return
    ax.margins(**{which: 0})
    lo, hi = float(np.nanmin(c)), float(np.nanmax(c))
    tr = (ax.xaxis if which == "x" else ax.yaxis).get_transform()
    tlo, thi = tr.transform([lo, hi])
    pad = 0.05 * (thi - tlo) if thi > tlo else 0.5
    with np.errstate(over="ignore"):
        lim = tr.inverted().transform([tlo - pad, thi + pad])
    lim = np.clip(lim, -10 * PLOT_LIMIT, 10 * PLOT_LIMIT)
    axis = ax.xaxis if which == "x" else ax.yaxis
    (ax.set_xlim if which == "x" else ax.set_ylim)(lim[0], lim[1])
    if max(abs(lim[0]), abs(lim[1])) > LINEAR_MAX:  # matplotlib's locators overflow past 1e308 here
        linthresh = getattr(axis.get_transform(), "linthresh", None)
        axis.set_major_locator(FixedLocator(_decade_ticks(lim[0], lim[1], linthresh)))
        axis.set_minor_locator(NullLocator())


def _decade_ticks(lo, hi, linthresh=None, most=9):
    """Powers of 10 (every 1st, 2nd, 5th, 10th, ... decade, at most `most` of
    them) in [lo, hi]: on a log axis (linthresh None) or, with 0 and negative
    ones, a symlog axis."""
    def exps(a, b):  # decade exponents in [a, b], a, b > 0
        return np.arange(np.ceil(np.log10(a)), np.floor(np.log10(b)) + 1)

    if linthresh is None:
        pos, neg, zero = exps(max(lo, 1e-300), hi), np.array([]), False
    else:
        pos = exps(linthresh, hi) if hi >= linthresh else np.array([])
        neg = exps(linthresh, -lo) if -lo >= linthresh else np.array([])
        zero = lo <= 0 <= hi
    for stride in (1, 2, 5, 10, 20, 25, 50, 100, 200):
        keep = (lambda e: e % stride == 0) if linthresh is None or stride == 1 else \
            (lambda e: (e % stride == 0) & (e >= np.log10(linthresh) + stride / 2))  # not on top of 0
        p, n = pos[keep(pos)], neg[keep(neg)]
        if len(p) + len(n) + zero <= most:
            break
    return sorted([-(10.0 ** e) for e in n] + ([0.0] if zero else []) + [10.0 ** e for e in p])


def _clip_legend(ax, over_any):
    if over_any:
        ax.plot([], [], label=CLIP_LABEL, **CLIP_STYLE)


def _nan_note(ax, data):
    n = int(np.count_nonzero(np.isnan(np.asarray(data, dtype=float))))
    if n:
        ax.text(0.01, 0.02, f"{n} NaN value{'s' if n > 1 else ''} not drawn", transform=ax.transAxes,
                fontsize=8, color="red", va="bottom")


def _divergence_note(t, data, quantity):
    """'\\ndiverges: max |u_i| reaches 1.3e+308 at t = 1.68 s' (and when values
    became non-finite) for quantity '$|u_i|$', or '' for a run that does not diverge."""
    a = np.asarray(data, dtype=float)
    notes = []
    if _growth(a):
        fin = np.where(np.isfinite(a), np.abs(a), -1.0).reshape(len(a), -1).max(axis=1)
        k = int(np.argmax(fin))
        notes.append(f"diverges: max {quantity} reaches {fin[k]:.1e} at t = {t[k]:.3g} s")
    bad = ~np.isfinite(a).reshape(len(a), -1).all(axis=1)
    if bad.any():
        notes.append(f"non-finite {quantity} from t = {t[int(np.argmax(bad))]:.3g} s")
    return "\n" + "; ".join(notes) if notes else ""


def _plane(ax, run, states, avg, sym):
    cols = _agent_colors(run.n)
    cs, over = _clip(states)
    ca, aover = _clip(avg)
    for i in range(run.n):
        ax.plot(cs[:, i, 0], cs[:, i, 1], color=cols[i], lw=1.0, label=f"agent {i}")
        ax.plot(cs[0, i, 0], cs[0, i, 1], "s", color=cols[i], ms=6, mfc="none", mew=1.5)
    ax.plot(ca[:, 0], ca[:, 1], "k--", lw=1.5, label="input average")
    ax.plot(ca[0, 0], ca[0, 1], "ko", ms=6, label="initial input average")
    rows = over[:, :, :2].any(axis=2)
    if rows.any():
        ax.plot(cs[:, :, 0][rows], cs[:, :, 1][rows], **CLIP_STYLE)
    arows = aover[:, :2].any(axis=1)
    if arows.any():
        ax.plot(ca[arows, 0], ca[arows, 1], **CLIP_STYLE)
    _clip_legend(ax, rows.any() or arows.any())
    ax.set_xlabel(f"${sym}_{{i1}}$")
    ax.set_ylabel(f"${sym}_{{i2}}$")
    for k, which in ((0, "x"), (1, "y")):
        _set_scale(ax, which, np.concatenate([states[:, :, k], avg[:, k:k + 1]], axis=1))
    _nan_note(ax, states[:, :, :2])
    ax.grid(True, alpha=0.3)
    ax.set_aspect("auto")


def _components(fig, t, n, p, states, avg, sym, avg_label, transient=False):
    cols = _agent_colors(n)
    axes = fig.subplots(p, 1, sharex=True, squeeze=False)[:, 0]
    cs, over = _clip(states)
    if avg is not None:
        ca, aover = _clip(avg)
    for k, ax in enumerate(axes):
        for i in range(n):
            ax.plot(t, cs[:, i, k], color=cols[i], lw=1.0, label=f"agent {i}" if k == 0 else None)
        if avg is not None:
            ax.plot(t, ca[:, k], "k--", lw=1.5, label=avg_label if k == 0 else None)
        rows, cols_ = np.nonzero(over[:, :, k])
        if len(rows):
            ax.plot(t[rows], cs[rows, cols_, k], **CLIP_STYLE)
        if avg is not None and aover[:, k].any():
            ax.plot(t[aover[:, k]], ca[aover[:, k], k], **CLIP_STYLE)
        _clip_legend(ax, len(rows) or (avg is not None and aover[:, k].any()))
        ax.set_ylabel(f"${sym}_{{i{k + 1}}}$")
        _set_scale(ax, "y", states[:, :, k] if avg is None else
                   np.concatenate([states[:, :, k], avg[:, k:k + 1]], axis=1), transient)
        _nan_note(ax, states[:, :, k])
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t (s)")
    return axes


def _legend(ax, n):
    if n <= 12:
        ax.legend(fontsize=7, ncol=2, loc="best")


def _fig_states(run, title, name):
    states, avg, sym, what = {"positions": (run.x, run.ravg, "x", "positions"),
                              "velocities": (run.v, run.vravg, "v", "velocities")}[name]
    fig = plt.figure(figsize=(7, 6))
    if run.p == 2:
        ax = fig.subplots()
        _plane(ax, run, states, avg, sym)
        _legend(ax, run.n)
    else:
        axes = _components(fig, run.t, run.n, run.p, states, avg, sym,
                           "input average" if sym == "x" else "input velocity average")
        cs, ca = _clip(states)[0], _clip(avg)[0]
        for k, ax in enumerate(axes):  # initial values as squares, initial average as a dot
            for i in range(run.n):
                ax.plot(run.t[0], cs[0, i, k], "s", color=_agent_colors(run.n)[i], mfc="none")
            ax.plot(run.t[0], ca[0, k], "ko")
        _legend(axes[0], run.n)
    fig.suptitle(f"{title}: {what} of {run.n} agents and the input average"
                 + _divergence_note(run.t, states, f"$|{sym}_i|$"))
    return fig


def _fig_tracking_error(run, title, name):
    fig = plt.figure(figsize=(7, 4.5))
    ax = fig.subplots()
    over_any = False
    for err, label in ((run.pos_err(), r"$\max_i \|x_i - \frac{1}{n}\sum_j r_j\|_\infty$"),
                       (run.vel_err(), r"$\max_i \|v_i - \frac{1}{n}\sum_j v^r_j\|_\infty$")):
        e, over = _clip(err)
        with np.errstate(invalid="ignore"):
            ax.semilogy(run.t, np.where(e > 0, e, np.nan), label=label)
        if over.any():
            ax.plot(run.t[over], e[over], **CLIP_STYLE)
            over_any = True
    _clip_legend(ax, over_any)
    _set_limits(ax, "y", np.stack([run.pos_err(), run.vel_err()], axis=1))
    ax.set_xlabel("t (s)")
    ax.set_ylabel("tracking error")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.suptitle(f"{title}: tracking error" + _divergence_note(run.t, run.pos_err(), "position error"))
    return fig


def _fig_command(run, title, name):
    arr, sym, what = {"filter": (run.w, "w", "filter outputs"), "control": (run.u, "u", "control inputs")}[name]
    sl = run.command_slice()
    fig = plt.figure(figsize=(7, 2.2 + 2.0 * run.p))
    axes = _components(fig, run.t[sl], run.n, run.p, arr[sl], None, sym, None, transient=True)
    _legend(axes[0], run.n)
    fig.suptitle(f"{title}: {what} ${sym}_i$" + _divergence_note(run.t[sl], arr[sl], f"$|{sym}_i|$"))
    return fig


BUILDERS = {"positions": _fig_states, "velocities": _fig_states, "tracking_error": _fig_tracking_error,
            "filter": _fig_command, "control": _fig_command}


def make_figures(run: Run, title: str):
    """{name: Figure} for FIGURES."""
    return {name: BUILDERS[name](run, title, name) for name in FIGURES}


def _resolve(path):
    """(the log, its run directory); a missing log is named as read_log names it
    (for a run directory: "the directory ... has no log.lcm")."""
    log = log_path(path)
    if not log.is_file():
        read_log(path)  # raises ToolError with the message for path
    return log, log.parent


def _title(run_dir: Path, msgs):
    s = run_dir / "summary.json"
    if s.is_file():
        try:
            _, d = read_summary(s)
            if isinstance(d.get("run"), int) and d["run"] != msgs[0].run:
                raise ToolError("a summary of another run")  # its scenario and status are not this log's
            parts = [str(d.get("scenario", run_dir.name))]
            if "algorithm" in d:
                parts.append(f"Algorithm {d['algorithm']}")
            if isinstance(d.get("status"), str) and d["status"] != "ok":
                parts.append(d["status"])  # e.g. "agent error": the run stopped early
            return ", ".join(parts)
        except (ToolError, AttributeError):  # unreadable (dat-summary's reasons), or not an object
            pass
    return f"{run_dir.name or 'run'} (run {msgs[0].run})"


def _save(fig, f, pdf):
    """Writes fig to f whole or not at all: into a temporary file beside f
    (named .<name>.*.tmp), renamed over f when complete; the temporary file
    is removed if that fails."""
    fd, tmp = tempfile.mkstemp(prefix=f".{f.name}.", suffix=".tmp", dir=f.parent)
    try:
        try:  # what open() would give a new file, not mkstemp's 0600
            umask = os.umask(0)
            os.umask(umask)
            os.fchmod(fd, 0o666 & ~umask)
        except OSError:
            pass  # a file system without modes: best effort
        with os.fdopen(fd, "wb") as fh:
            fd = None
            fig.savefig(fh, format=f.suffix[1:], dpi=120, bbox_inches="tight",
                        metadata={"CreationDate": None} if pdf else {"Software": None})
        os.replace(tmp, f)
        tmp = None
    finally:
        if fd is not None:
            os.close(fd)
        if tmp is not None:
            os.unlink(tmp)


def _remove_stale(out, ext, written):
    """Removes the figure files of FIGURES in out that this run did not write
    (an older run's: they must not look like this one's); returns what to add
    to the message about them."""
    gone, kept = [], []
    for name in FIGURES:
        f = out / f"{name}.{ext}"
        if f in written or (f.is_dir() and not f.is_symlink()):
            continue  # (a directory is no figure of an older run: one that blocked a write is named for that)
        try:
            f.unlink()
            gone.append(f.name)
        except FileNotFoundError:
            pass
        except OSError as e:
            kept.append(f"{f.name} ({e.strerror or e})")
    # dat-plot cannot tell whose they are (an older run's, or this log's from an earlier dat-plot):
    # not written now, they must not look like this run's figures
    return ((f"; removed {', '.join(gone)} (not written by this dat-plot, so possibly of an older run)" if gone else "")
            + (f"; could not remove {', '.join(kept)}: not written by this dat-plot, possibly of an older run"
               if kept else ""))


def plot(path, out_dir=None, pdf=False, salvage=False):
    """Writes FIGURES; returns their files.  Each is written whole or not at
    all (a temporary file renamed into place).  A figure that cannot be drawn
    is reported on stderr and the others are written; then a ToolError names
    it.  A figure that cannot be written stops the run: a ToolError.  Either
    way the figure files that this run did not write (an older run's) are
    removed, so that none of them looks current, and the message says so."""
    log, run_dir = _resolve(path)
    summ = summary_of_log(log)
    msgs = collect_truth(read_log(log, salvage=salvage), allow_gaps=True,
                         warn=lambda m: print(f"dat-plot: warning: {m} (plotted without them)", file=sys.stderr),
                         end_step=summ["end_step"], end_run=summ["run"], salvage=salvage,
                         hint=" (--salvage skips it and plots the rest)")
    run = Run(msgs)
    out = Path(out_dir) if out_dir else run_dir
    if out.exists() and not out.is_dir():
        raise ToolError(f"--out {out}: not a directory (a file of that name exists)")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError) as e:
        # e.filename is the directory being made; the file in the way is the first existing non-directory
        blocker = next((q for q in [out, *out.parents] if q.exists() and not q.is_dir()), out)
        raise ToolError(f"cannot create the output directory {out}: {blocker} is not a directory") from e
    except OSError as e:
        raise ToolError(f"cannot create the output directory {out}: {e.strerror or e}") from e
    ext = "pdf" if pdf else "png"
    title = _title(run_dir, msgs)
    written, failed = [], []

    def wrote():
        return f"; wrote {', '.join(str(f) for f in written)}" if written else ""

    def removed():
        return _remove_stale(out, ext, written)

    for name in FIGURES:
        f = out / f"{name}.{ext}"
        fig = None
        try:
            fig = BUILDERS[name](run, title, name)
            _save(fig, f, pdf)
        except OSError as e:
            raise ToolError(f"cannot write {f}: {e.strerror or e}{removed()}{wrote()}") from e
        except Exception as e:  # a matplotlib failure on odd data: report it, draw the rest
            print(f"dat-plot: error: cannot draw {f.name}: {type(e).__name__}: {e}", file=sys.stderr)
            failed.append(f.name)
            continue
        finally:
            if fig is not None:
                plt.close(fig)
        written.append(f)
    if failed:
        raise ToolError(f"{len(failed)} of {len(FIGURES)} figures not drawn ({', '.join(failed)}){removed()}"
                        + wrote())
    return written


def _main(argv):
    ap = parser("dat-plot", __doc__)
    ap.add_argument("path", metavar="LOG|DIR", help="log.lcm or the run directory holding it")
    ap.add_argument("--pdf", action="store_true", help="PDF instead of PNG")
    ap.add_argument("--out", metavar="DIR", help="output directory (default: the run directory)")
    ap.add_argument("--salvage", action="store_true", help="skip damaged stretches of the log (a bad event header with whole events after it) with a warning each, instead of stopping there; also skip TRUTH messages that do not decode, one warning counting them")
    a = ap.parse_args(argv)
    files = plot(a.path, a.out, a.pdf, a.salvage)
    print(f"dat-plot: wrote {', '.join(str(f) for f in files)}", file=sys.stderr)
    return 0


def main(argv=None):
    return run_main("dat-plot", _main, argv)


if __name__ == "__main__":
    sys.exit(main())
