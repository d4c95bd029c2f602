"""Restart experiment (issue 6, acceptance 3): one agent's firmware restarted
mid-run with fresh state, under Algorithm 1 (paper case 1) and Algorithm 2
(paper case 2), against the same runs without the restart.

    .venv/bin/python tools/experiments/restart.py [--agent 3] [--step 10000] [--out build/restart]

Runs each paper case twice through the real lockstep SIL (build/host-double/
dat-sil, `--restart-agent AGENT@STEP` for the second run: the agent process
exits at that step and the launcher starts a new one, whose core is freshly
initialised with the scenario's upsilon0; the plant keeps the agent's physical
state), exports both logs and prints, per case:

  err_before   max_i ||x_i - avg r||_inf over the 0.1 s before the restart
  peak_after   its maximum after the restart (and when it happens)
  recovered_s  time after the restart until the error is back within 2x of
               the run without the restart, for good (None: never)
  final        the error at the end, with and without the restart
  drift        max ||sum x_i - sum r_i||_inf over the run, with and without

Nothing is fitted or tuned: the figures are read off the two trajectories.
"""

from __future__ import annotations

import argparse
import csv
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]


def load(csv_path: Path):
    with open(csv_path) as f:
        rd = csv.reader(f)
        hdr = next(rd)
        data = np.array([[float(x) for x in row] for row in rd])
    n = 1 + max(int(h[1:].split("_")[0]) for h in hdr if h.startswith("x"))
    p = 1 + max(int(h.split("_")[1]) for h in hdr if h.startswith("x0_"))
    col = {h: k for k, h in enumerate(hdr)}

    def block(name):
        return np.stack([np.stack([data[:, col[f"{name}{i}_{d}"]] for d in range(p)], axis=1)
                         for i in range(n)], axis=1)  # [t, i, d]

    return data[:, 0], block("x"), block("v"), block("r"), block("vr")


def errors(csv_path: Path):
    t, x, v, r, vr = load(csv_path)
    avg_r, avg_vr = r.mean(axis=1, keepdims=True), vr.mean(axis=1, keepdims=True)
    pos = np.abs(x - avg_r).max(axis=(1, 2))
    vel = np.abs(v - avg_vr).max(axis=(1, 2))
    drift = np.abs(x.sum(axis=1) - r.sum(axis=1)).max(axis=1)
    return t, pos, vel, drift


def run(scn: str, out: Path, extra):
    env = dict(os.environ, PYTHONPATH=str(REPO / "build" / "gen" / "python"))
    res = subprocess.run([str(REPO / "build" / "host-double" / "dat-sil"), str(REPO / "sil" / "scenarios" / f"{scn}.scn"),
                          "--out", str(out), "--progress", "0", *extra], capture_output=True, text=True, env=env)
    if res.returncode != 0:
        sys.exit(f"restart.py: {scn} {' '.join(extra)} failed:\n{res.stderr}")
    exe = Path(sys.executable).parent / "dat-export"
    res = subprocess.run([str(exe), str(out / "log.lcm"), "-o", str(out / "trajectory.csv")],
                         capture_output=True, text=True, env=env)
    if res.returncode != 0:
        sys.exit(f"restart.py: dat-export {out}: {res.stderr}")
    return out / "trajectory.csv"


def compare(clean_csv: Path, restart_csv: Path, t_restart: float):
    t, pos0, vel0, drift0 = errors(clean_csv)
    t1, pos1, vel1, drift1 = errors(restart_csv)
    assert np.array_equal(t, t1)
    before = (t >= t_restart - 0.1) & (t < t_restart)
    after = t >= t_restart
    k_peak = np.argmax(np.where(after, pos1, -1))
    bad = after & (pos1 > 2 * np.maximum(pos0, 1e-12))
    recovered = None
    if not bad[-1]:
        last_bad = np.nonzero(bad)[0]
        recovered = float(t[last_bad[-1] + 1] - t_restart) if len(last_bad) else 0.0
    return {
        "err_before": float(pos1[before].max()),
        "peak_after": float(pos1[k_peak]), "peak_at_s": float(t[k_peak]),
        "vel_peak_after": float(vel1[after].max()),
        "recovered_s": recovered,
        "final": float(pos1[-1]), "final_clean": float(pos0[-1]),
        "drift": float(drift1.max()), "drift_clean": float(drift0.max()),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--agent", type=int, default=3)
    ap.add_argument("--step", type=int, default=10000)
    ap.add_argument("--out", default=str(REPO / "build" / "restart"))
    a = ap.parse_args()
    out = Path(a.out)
    for scn in ("paper-case1", "paper-case2"):
        clean = run(scn, out / f"{scn}-clean", [])
        rst = run(scn, out / f"{scn}-restart", ["--restart-agent", f"{a.agent}@{a.step}"])
        r = compare(clean, rst, a.step * 1e-3)
        print(f"{scn}: agent {a.agent} restarted at step {a.step} (t = {a.step * 1e-3:g} s)")
        for k, v in r.items():
            print(f"  {k:15s} {v if v is None else f'{v:.4g}'}")


if __name__ == "__main__":
    main()
