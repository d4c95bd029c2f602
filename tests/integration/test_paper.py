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
