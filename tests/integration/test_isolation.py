"""Two SIL runs on one host at the same time do not hear each other (issue 6, isolation).

Starts the same 6-agent scenario twice at once (each picks its own run id and
port block; both use the default run bus for the loggers) and checks that
both complete, their port blocks differ, and each one's trajectory is
byte-identical to a run made alone: nothing of one run was used by the other.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("DAT_BIN", REPO / "build" / "host-double"))
SCN = REPO / "tests" / "scenarios"
VENV_BIN = Path(sys.executable).parent
ENV = dict(os.environ, PYTHONPATH=str(REPO / "build" / "gen" / "python"))


def scenario(tmp_path: Path) -> Path:
    text = (SCN / "good" / "small-alg1.scn").read_text()
    text = re.sub(r"^n\s*=.*$", "n = 6", text, flags=re.M)
    text = re.sub(r"^duration\s*=.*$", "duration = 10", text, flags=re.M)
    p = tmp_path / "iso.scn"
    p.write_text(text)
    return p


def start(scn: Path, out: Path):
    return subprocess.Popen([str(BIN / "dat-sil"), str(scn), "--out", str(out), "--progress", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)


def finish(proc, out: Path):
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    m = re.search(r"run (\d+), ports (\d+)\.\.(\d+)", err)
    assert m, err
    res = subprocess.run([str(VENV_BIN / "dat-export"), str(out / "log.lcm"), "-o", str(out / "trajectory.csv")],
                         capture_output=True, text=True, env=ENV, timeout=120)
    assert res.returncode == 0, res.stderr
    return (int(m.group(1)), int(m.group(2)), int(m.group(3))), (out / "trajectory.csv").read_bytes(), \
        json.loads((out / "summary.json").read_text())


def test_two_runs_side_by_side_do_not_hear_each_other(tmp_path):
    scn = scenario(tmp_path)
    _, alone, s0 = finish(start(scn, tmp_path / "alone"), tmp_path / "alone")
    a, b = start(scn, tmp_path / "a"), start(scn, tmp_path / "b")
    (run_a, lo_a, hi_a), csv_a, sa = finish(a, tmp_path / "a")
    (run_b, lo_b, hi_b), csv_b, sb = finish(b, tmp_path / "b")
    assert run_a != run_b
    assert hi_a < lo_b or hi_b < lo_a, "the two runs share inbox ports"
    assert len(alone) > 10_000
    assert csv_a == alone and csv_b == alone
    for s in (s0, sa, sb):
        assert s["status"] == "ok" and s["steps_done"] == s["steps"]
        # no other run's message reached an inbox (per-run ports): nothing to reject
        assert s["rejected"] == 0, s["rejected_per_agent"]
