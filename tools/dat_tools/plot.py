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

For p = 1 and p = 3, positions.png and velocities.png show the components
over time instead (one panel per component, initial values as squares and
dot at t = 0), in place of the 2-D plane plot of p = 2.
--pdf writes PDF instead of PNG.  The TRUTH at the final step carries
u = w = 0 (no command exists for it); it is left out of filter/control plots.
The title comes from RUN_DIR/summary.json when there is one.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ._common import ToolError, read_log, run_main  # noqa: E402
from .export import collect_truth  # noqa: E402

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


def _plane(ax, run, states, avg, sym):
    cols = _agent_colors(run.n)
    for i in range(run.n):
        ax.plot(states[:, i, 0], states[:, i, 1], color=cols[i], lw=1.0, label=f"agent {i}")
        ax.plot(states[0, i, 0], states[0, i, 1], "s", color=cols[i], ms=6, mfc="none", mew=1.5)
    ax.plot(avg[:, 0], avg[:, 1], "k--", lw=1.5, label="input average")
    ax.plot(avg[0, 0], avg[0, 1], "ko", ms=6, label="initial input average")
    ax.set_xlabel(f"${sym}_{{i1}}$")
    ax.set_ylabel(f"${sym}_{{i2}}$")
    ax.grid(True, alpha=0.3)
    ax.set_aspect("auto")


def _components(fig, t, n, p, states, avg, sym, avg_label):
    cols = _agent_colors(n)
    axes = fig.subplots(p, 1, sharex=True, squeeze=False)[:, 0]
    for k, ax in enumerate(axes):
        for i in range(n):
            ax.plot(t, states[:, i, k], color=cols[i], lw=1.0, label=f"agent {i}" if k == 0 else None)
        if avg is not None:
            ax.plot(t, avg[:, k], "k--", lw=1.5, label=avg_label if k == 0 else None)
        ax.set_ylabel(f"${sym}_{{i{k + 1}}}$")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t (s)")
    return axes


def _symlog_if_transient(ax, data):
    """A symmetric-log y axis when an initial transient dwarfs the rest (the
    high-gain first steps of u and w), so the steady part stays visible."""
    if len(data) < 4:
        return
    peak = float(np.max(np.abs(data)))
    late = float(np.max(np.abs(data[len(data) // 2:])))
    if late > 0 and peak > 50 * late:
        ax.set_yscale("symlog", linthresh=late)
        ax.set_ylabel(ax.get_ylabel() + " (symlog)")


def _legend(ax, n):
    if n <= 12:
        ax.legend(fontsize=7, ncol=2, loc="best")


def make_figures(run: Run, title: str):
    """{name: Figure} for FIGURES."""
    figs = {}
    for name, states, avg, sym, what in (("positions", run.x, run.ravg, "x", "positions"),
                                         ("velocities", run.v, run.vravg, "v", "velocities")):
        fig = plt.figure(figsize=(7, 6))
        if run.p == 2:
            ax = fig.subplots()
            _plane(ax, run, states, avg, sym)
            _legend(ax, run.n)
        else:
            axes = _components(fig, run.t, run.n, run.p, states, avg, sym,
                               "input average" if sym == "x" else "input velocity average")
            for k, ax in enumerate(axes):  # initial values as squares, initial average as a dot
                for i in range(run.n):
                    ax.plot(run.t[0], states[0, i, k], "s", color=_agent_colors(run.n)[i], mfc="none")
                ax.plot(run.t[0], avg[0, k], "ko")
            _legend(axes[0], run.n)
        fig.suptitle(f"{title}: {what} of {run.n} agents and the input average")
        figs[name] = fig

    fig = plt.figure(figsize=(7, 4.5))
    ax = fig.subplots()
    pe, ve = run.pos_err(), run.vel_err()
    ax.semilogy(run.t, np.where(pe > 0, pe, np.nan), label=r"$\max_i \|x_i - \frac{1}{n}\sum_j r_j\|_\infty$")
    ax.semilogy(run.t, np.where(ve > 0, ve, np.nan), label=r"$\max_i \|v_i - \frac{1}{n}\sum_j v^r_j\|_\infty$")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("tracking error")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.suptitle(f"{title}: tracking error")
    figs["tracking_error"] = fig

    sl = run.command_slice()
    for name, arr, sym, what in (("filter", run.w, "w", "filter outputs"), ("control", run.u, "u", "control inputs")):
        fig = plt.figure(figsize=(7, 2.2 + 2.0 * run.p))
        axes = _components(fig, run.t[sl], run.n, run.p, arr[sl], None, sym, None)
        for k, ax in enumerate(axes):
            _symlog_if_transient(ax, arr[sl][:, :, k])
        _legend(axes[0], run.n)
        fig.suptitle(f"{title}: {what} ${sym}_i$")
        figs[name] = fig
    return figs


def _resolve(path):
    p = Path(path)
    if p.is_dir():
        return p / "log.lcm", p
    return p, p.parent


def _title(run_dir: Path, msgs):
    s = run_dir / "summary.json"
    if s.is_file():
        try:
            d = json.loads(s.read_text())
            parts = [str(d.get("scenario", run_dir.name))]
            if "algorithm" in d:
                parts.append(f"Algorithm {d['algorithm']}")
            return ", ".join(parts)
        except (json.JSONDecodeError, OSError, AttributeError):
            pass
    return f"{run_dir.name or 'run'} (run {msgs[0].run})"


def plot(path, out_dir=None, pdf=False):
    log, run_dir = _resolve(path)
    msgs = collect_truth(read_log(log), allow_gaps=True,
                         warn=lambda m: print(f"dat-plot: warning: {m} (plotted without them)", file=sys.stderr))
    run = Run(msgs)
    out = Path(out_dir) if out_dir else run_dir
    out.mkdir(parents=True, exist_ok=True)
    ext = "pdf" if pdf else "png"
    written = []
    figs = make_figures(run, _title(run_dir, msgs))
    for name in FIGURES:
        f = out / f"{name}.{ext}"
        fig = figs[name]
        try:
            fig.savefig(f, dpi=120, bbox_inches="tight",
                        metadata={"CreationDate": None} if pdf else {"Software": None})
        except OSError as e:
            raise ToolError(f"cannot write {f}: {e}") from e
        finally:
            plt.close(fig)
        written.append(f)
    return written


def _main(argv):
    ap = argparse.ArgumentParser(prog="dat-plot", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("path", metavar="LOG|DIR", help="log.lcm or the run directory holding it")
    ap.add_argument("--pdf", action="store_true", help="PDF instead of PNG")
    ap.add_argument("--out", metavar="DIR", help="output directory (default: the run directory)")
    a = ap.parse_args(argv)
    files = plot(a.path, a.out, a.pdf)
    print(f"dat-plot: wrote {', '.join(str(f) for f in files)}", file=sys.stderr)
    return 0


def main(argv=None):
    return run_main("dat-plot", _main, argv)


if __name__ == "__main__":
    sys.exit(main())
