"""The paper's Section V cases, run as the README's `make sil` runs them
(10 firmware processes, the plant and two lcm-loggers over real LCM).

Slow (about 20-40 s a run): selected by the Makefile target test-paper.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("DAT_BIN", REPO / "build" / "host-double"))
VENV_BIN = Path(sys.executable).parent
ENV = dict(os.environ, PYTHONPATH=str(REPO / "build" / "gen" / "python"))


def run_case(name: str, out: Path, *extra) -> dict:
    res = subprocess.run([str(BIN / "dat-sil"), str(REPO / "sil" / "scenarios" / f"{name}.scn"),
                          "--out", str(out), "--progress", "0", *extra],
                         capture_output=True, text=True, timeout=600, env=ENV)
    assert res.returncode == 0, res.stderr
    exp = subprocess.run([str(VENV_BIN / "dat-export"), str(out / "log.lcm"), "-o",
                          str(out / "trajectory.csv")], capture_output=True, text=True, env=ENV)
    assert exp.returncode == 0, exp.stderr
    return json.loads((out / "summary.json").read_text())


@pytest.fixture(scope="module")
def case1(tmp_path_factory):
    out = tmp_path_factory.mktemp("case1")
    return out, run_case("paper-case1", out)


def test_case1_meets_the_acceptance_bounds(case1):
    _, s = case1
    assert s["status"] == "ok" and s["steps_done"] == 20000
    assert s["max_pos_err"] <= 1e-3
    assert s["max_vel_err"] <= 0.05
    assert s["dat_achieved"] is True
    # Algorithm 1's sum property holds to rounding with the same-step exchange
    assert s["max_sum_drift"] < 1e-9


def test_case1_twice_gives_byte_identical_trajectory(case1, tmp_path):
    out, _ = case1
    run_case("paper-case1", tmp_path)
    a = (out / "trajectory.csv").read_bytes()
    b = (tmp_path / "trajectory.csv").read_bytes()
    assert len(a) > 100_000
    assert a == b


@pytest.mark.parametrize("faults", ["drop=0.01,seed=101", "drop=0.05,seed=105", "dup=0.02,reorder=0.02,seed=102"],
                         ids=["drop1pct", "drop5pct", "dup-reorder"])
def test_case1_under_injected_faults_is_byte_identical(case1, tmp_path, faults):
    """Issue 6, acceptance 1: seeded drops (1 %, 5 %), duplicates and
    reordering in the transport's send path; the lockstep recovers every loss
    (retransmission, idempotent replies) and never uses a stale value, so the
    trajectory is the loss-free one, byte for byte."""
    out, _ = case1
    s = run_case("paper-case1", tmp_path, "--faults", faults, "--retransmit-ms", "1")
    assert s["status"] == "ok" and s["steps_done"] == 20000
    t = s["transport"]
    for kind in ("drop", "dup", "reorder"):  # each kind asked for happened
        if f"{kind}=" in faults:
            assert t[f"plant_injected_{kind}s"] > 0, (kind, t)
    assert (tmp_path / "trajectory.csv").read_bytes() == (out / "trajectory.csv").read_bytes()
    # a repeat of a finished step or a duplicate is taken for what it is, not rejected (a plant that counted
    # the previous step's repeated COMMANDs as "step" rejections passed: 22 at drop=0.05)
    assert s["rejected_by_plant"] == 0 and sum(s["rejected_by_plant_reason"].values()) == 0, s


def test_case2_as_printed_reaches_consensus_but_not_the_average(tmp_path):
    """The finding reported in the README: Algorithm 2 as printed drives the
    agents to agree with each other, but their centroid does not follow the
    input average (sum x_i - sum r_i grows), so DAT is not achieved."""
    s = run_case("paper-case2", tmp_path)
    assert s["status"] == "ok"
    assert s["dat_achieved"] is False
    assert s["max_sum_drift"] > 50          # sum_i x_i - sum_i r_i, m
    import csv
    rows = list(csv.reader((tmp_path / "trajectory.csv").open()))
    head, last = rows[0], dict(zip(rows[0], map(float, rows[-1])))
    xs = [last[f"x{i}_1"] for i in range(10)]
    avg_r = sum(last[f"r{i}_1"] for i in range(10)) / 10
    assert max(xs) - min(xs) < 1e-2         # consensus among the agents
    assert abs(sum(xs) / 10 - avg_r) > 5    # but far from the input average


def case1_inputs(t):
    """Case 1's inputs in closed form (paper Section V), agents i = 1..10 by rows:
    a^r, and r, v^r integrated in continuous time from r_i(0) = x_i(0), v_i^r(0) = v_i(0).
    With m = floor(t/2), tau = mod(t, 2): int_0^t mod = 2m + tau^2/2, and its
    integral 2m(m-1) + 4m/3 + 2m tau + tau^3/6."""
    import numpy as np
    i = np.arange(1, 11, dtype=float)[:, None]
    b = i - 5
    m = np.floor(t / 2)
    tau = t - 2 * m
    s1 = 2 * m + tau ** 2 / 2
    s2 = 2 * m * (m - 1) + 4 * m / 3 + 2 * m * tau + tau ** 3 / 6
    ar = (0.1 * i * (np.sin(5 * t) + tau), 0.1 * i * (np.cos(5 * t) + tau))
    vr = (0.2 * b + 0.1 * i * ((1 - np.cos(5 * t)) / 5 + s1), 0.1 * b + 0.1 * i * (np.sin(5 * t) / 5 + s1))
    r = (0.1 * b + 0.2 * b * t + 0.1 * i * (t / 5 - np.sin(5 * t) / 25 + s2),
         -0.2 * b + 0.1 * b * t + 0.1 * i * ((1 - np.cos(5 * t)) / 25 + s2))
    return ar, r, vr


def held_sums(ar_k, r0, vr0, dt):
    """r, v^r at every t_k from the samples a^r(t_k) held over each period (the
    default input model; what Algorithm 1's sum property makes sum x follow)."""
    import numpy as np
    vr = vr0[:, None] + dt * np.concatenate([np.zeros((ar_k.shape[0], 1)), np.cumsum(ar_k[:, :-1], axis=1)], axis=1)
    inc = dt * vr[:, :-1] + 0.5 * dt * dt * ar_k[:, :-1]
    r = r0[:, None] + np.concatenate([np.zeros((ar_k.shape[0], 1)), np.cumsum(inc, axis=1)], axis=1)
    return r, vr


def test_case1_with_continuous_inputs_drifts_by_the_sampling_of_ar(case1, tmp_path):
    """README, "Finding: sampled a^r". paper-case1 (inputs = held) tracks r_i
    integrated from the samples a_i^r(t_k) held over each period: its r columns
    are those held sums. With inputs = continuous the plant integrates the
    expression itself (its r columns are the closed form to rounding), the
    agents still sense a_i^r(t_k), and sum x - sum r is exactly the difference
    between the held sums and the closed form (computed here from the paper's
    formulas, not by the plant): 0.55 m at 20 s, growing as t^2, so max_pos_err
    is about 0.055 m and DAT is not achieved."""
    import csv
    import numpy as np
    dt = 0.001
    k = np.arange(20001)
    ar_k, r_c, vr_c = case1_inputs(k * dt)
    _, r0, vr0 = case1_inputs(np.zeros(1))
    out, held = case1
    rows = np.array([list(map(float, r)) for r in list(csv.reader((out / "trajectory.csv").open()))[1:]])
    step = np.rint(rows[:, 0] / dt).astype(int)
    head = next(csv.reader((out / "trajectory.csv").open()))
    col = {name: j for j, name in enumerate(head)}
    for d in range(2):
        r_h, vr_h = held_sums(ar_k[d], r0[d][:, 0], vr0[d][:, 0], dt)
        for i in range(10):
            assert np.abs(rows[:, col[f"r{i}_{d}"]] - r_h[i, step]).max() < 1e-9
            assert np.abs(rows[:, col[f"vr{i}_{d}"]] - vr_h[i, step]).max() < 1e-10
    assert held["inputs"] == "held" and held["max_pos_err"] <= 1e-3

    s = run_case("paper-case1-continuous", tmp_path)
    assert s["status"] == "ok" and s["steps_done"] == 20000 and s["inputs"] == "continuous"
    rows = np.array([list(map(float, r)) for r in list(csv.reader((tmp_path / "trajectory.csv").open()))[1:]])
    step = np.rint(rows[:, 0] / dt).astype(int)
    for d in range(2):
        r_h, _ = held_sums(ar_k[d], r0[d][:, 0], vr0[d][:, 0], dt)
        for i in range(10):
            assert np.abs(rows[:, col[f"r{i}_{d}"]] - r_c[d][i, step]).max() < 1e-9
            assert np.abs(rows[:, col[f"vr{i}_{d}"]] - vr_c[d][i, step]).max() < 1e-10
        sum_x = rows[:, [col[f"x{i}_{d}"] for i in range(10)]].sum(axis=1)
        sum_r = rows[:, [col[f"r{i}_{d}"] for i in range(10)]].sum(axis=1)
        predicted = r_h.sum(axis=0)[step] - r_c[d].sum(axis=0)[step]  # held sums minus the signal
        assert np.abs((sum_x - sum_r) - predicted).max() < 1e-8
    assert 0.54 < s["max_sum_drift"] < 0.56 and 0.054 < s["max_pos_err"] < 0.056
    assert s["dat_achieved"] is False


def test_alg2_with_every_condition_of_theorem_4_2_met_does_not_track(tmp_path):
    """The finding on Algorithm 2 is not about case 2's gains or its unbounded r_i: with
    bounded inputs (r_i = -0.1 i (sin t, cos t), whose average is not 0) and gains that meet
    every sufficient condition of Theorem 4.2 (dat-gains: all met, loop stable, and its
    warning that the proof does not hold as printed), the agents agree, at the origin."""
    scn = REPO / "tests" / "scenarios" / "good" / "alg2-theorem-met.scn"
    g = subprocess.run([str(VENV_BIN / "dat-gains"), str(scn), "--scenario-bin", str(BIN / "dat-scenario")],
                       capture_output=True, text=True, env=ENV, timeout=120)
    assert g.returncode == 0, g.stderr
    assert g.stdout.count(": met") == 4 and "NOT met" not in g.stdout, g.stdout
    assert "WARNING: Theorem 4.2's proof does not hold as printed, whatever the gains" in g.stdout
    assert "result: the discretised linear loop is stable" in g.stdout
    res = subprocess.run([str(BIN / "dat-batch"), str(scn), "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=300, env=ENV)
    assert res.returncode == 0, res.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "ok" and s["dat_achieved"] is False
    assert 0.45 < s["max_pos_err"] < 0.55   # the input average's amplitude, 0.5 m: the agents stay at 0
    exp = subprocess.run([str(VENV_BIN / "dat-export"), str(tmp_path / "log.lcm"), "-o",
                          str(tmp_path / "trajectory.csv")], capture_output=True, text=True, env=ENV)
    assert exp.returncode == 0, exp.stderr
    import csv
    rows = list(csv.reader((tmp_path / "trajectory.csv").open()))
    last = dict(zip(rows[0], map(float, rows[-1])))
    for d in (0, 1):
        xs = [last[f"x{i}_{d}"] for i in range(9)]
        avg_r = sum(last[f"r{i}_{d}"] for i in range(9)) / 9
        assert max(xs) - min(xs) < 1e-2                  # consensus among the agents
        assert abs(sum(xs) / 9) < 1e-2                   # at the origin
    assert abs(sum(last[f"r{i}_0"] for i in range(9)) / 9) + abs(
        sum(last[f"r{i}_1"] for i in range(9)) / 9) > 0.2  # while the input average is not there
