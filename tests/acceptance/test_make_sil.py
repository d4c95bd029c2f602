"""`make sil` itself, as the README tells a user to run it (issue 7, acceptance 1 and 2).

Runs the real `make sil` (paper case 1 through the lockstep SIL, then dat-export,
dat-plot, dat-summary) into a temporary SIL_OUT and checks what a user gets:

- every figure dat-plot promises is a PNG of the expected pixel size that is
  not blank (enough non-background pixels and colours: curves were drawn);
- dat-inspect on the run's log.lcm names the right LCM type for every channel
  and its counts match the run: TRUTH has steps/truth_every + 1 distinct steps
  with none missing, each per-step channel that is logged has one message per
  step; HELLO has every agent; --decode prints one JSON object per message;
- a mistyped SCENARIO= stops with a message naming it and the scenarios there are.

Slow (one 20 s case-1 run): selected by `make test-make-sil`.
"""

from __future__ import annotations

import json
import os
import re
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
VENV_BIN = Path(sys.executable).parent
ENV = dict(os.environ, PYTHONPATH=str(REPO / "build" / "gen" / "python"))
# `make sil` as the README runs it: the defaults, not what `make test SAN=1` or
# ARITH=float passed down (make exports command-line variables to its recipes)
for k in ("MAKEFLAGS", "MAKELEVEL", "MFLAGS", "SAN", "ARITH", "SCENARIO", "FORCE", "SIL_ARGS", "AGENT_LINK"):
    ENV.pop(k, None)

# figure name -> matplotlib figsize (inches) as dat_tools.plot draws it for p = 2
FIG_INCHES = {
    "positions": (7, 6), "velocities": (7, 6), "tracking_error": (7, 4.5),
    "filter": (7, 2.2 + 2.0 * 2), "control": (7, 2.2 + 2.0 * 2),
}
DPI = 120

TYPE_OF = {"TRUTH": "dat.truth_t", "HELLO": "dat.hello_t", "EVENT": "dat.event_t",
           "SENSOR": "dat.sensor_t", "FILTER": "dat.filter_t", "COMMAND": "dat.command_t",
           "RTSTATS": "dat.rtstats_t"}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("make-sil") / "paper-case1"
    res = subprocess.run(["make", "--no-print-directory", "-C", str(REPO), "sil", f"SIL_OUT={out}"],
                         capture_output=True, text=True, timeout=900, env=ENV, stdin=subprocess.DEVNULL)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    assert re.search(r"^result: scenario=paper-case1 .*dat_achieved=true", res.stdout, re.M), res.stdout[-2000:]
    scn = json.loads(subprocess.run([str(REPO / "build" / "host-double" / "dat-scenario"), "--json",
                                     str(REPO / "sil" / "scenarios" / "paper-case1.scn")],
                                    capture_output=True, text=True, check=True).stdout)
    insp = subprocess.run([str(VENV_BIN / "dat-inspect"), str(out / "log.lcm"), "--json"],
                          capture_output=True, text=True, env=ENV, timeout=600)
    assert insp.returncode == 0, insp.stderr
    return out, json.loads((out / "summary.json").read_text()), scn, json.loads(insp.stdout)["channels"]


def png_size(path: Path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path.name} is not a PNG"
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def test_make_sil_writes_every_figure_and_each_is_a_real_plot(run):
    import matplotlib.image as mpimg

    out, _, _, _ = run
    from dat_tools import plot
    assert set(plot.FIGURES) == set(FIG_INCHES), "dat-plot's figure list changed: update FIG_INCHES"
    for name, (w_in, h_in) in FIG_INCHES.items():
        f = out / f"{name}.png"
        assert f.is_file(), f"make sil did not write {f.name}"
        w, h = png_size(f)
        # bbox_inches="tight" trims or grows the margins a little, never by a third
        assert 0.75 * w_in * DPI <= w <= 1.25 * w_in * DPI, (name, w, h)
        assert 0.75 * h_in * DPI <= h <= 1.25 * h_in * DPI, (name, w, h)
        img = mpimg.imread(f)[..., :3]
        bg = img[0, 0]
        ink = np.any(np.abs(img - bg) > 0.1, axis=-1).mean()
        colours = len(np.unique((img * 31).astype(np.uint8).reshape(-1, 3), axis=0))
        assert ink > 0.02, f"{name}.png is (nearly) blank: {ink:.3%} non-background pixels"
        assert colours >= 8, f"{name}.png has only {colours} colours: no agent curves"


def test_dat_inspect_names_every_type_and_counts_match_the_steps(run):
    out, s, scn, ch = run
    steps, n = s["steps"], s["n"]
    assert s["steps_done"] == steps
    seen = set()
    for name, row in ch.items():
        m = re.fullmatch(r"DAT_\d+_([A-Z]+)(?:_(\d+))?", name)
        assert m, f"unexpected channel {name} in the log"
        kind, agent = m.group(1), m.group(2)
        assert row["type"] == TYPE_OF[kind], (name, row["type"])
        seen.add(kind)
        if kind == "TRUTH":
            assert row["stride"] == scn["truth_every"]
            assert row["steps"] == steps // scn["truth_every"] + 1, row
            assert row["missing"] == 0, row
        elif kind in ("SENSOR", "FILTER", "COMMAND"):
            assert 0 <= int(agent) < n
            # one message per step k = 0 .. steps-1, none lost (repeats are retransmissions)
            assert row["steps"] == steps, (name, row)
            assert row["missing"] == 0, (name, row)
        elif kind == "HELLO":
            assert row["count"] >= n
    assert {"TRUTH", "HELLO", "EVENT"} <= seen, seen
    # every agent announced itself
    dec = subprocess.run([str(VENV_BIN / "dat-inspect"), str(out / "log.lcm"), "--decode",
                          next(c for c in ch if c.endswith("_HELLO"))],
                         capture_output=True, text=True, env=ENV, timeout=600)
    assert dec.returncode == 0, dec.stderr
    hellos = [json.loads(line) for line in dec.stdout.splitlines()]
    assert {h["agent"] for h in hellos} == set(range(n))


def test_dat_inspect_decode_is_json_lines(run):
    out, _, _, ch = run
    name = next(c for c in ch if c.endswith("_TRUTH"))
    dec = subprocess.run([str(VENV_BIN / "dat-inspect"), str(out / "log.lcm"), "--decode", name],
                         capture_output=True, text=True, env=ENV, timeout=600)
    assert dec.returncode == 0, dec.stderr
    lines = dec.stdout.splitlines()
    assert len(lines) == ch[name]["count"]
    recs = [json.loads(line) for line in lines]
    assert recs[0]["step"] == 0 and recs[-1]["step"] == ch[name]["steps"] * ch[name]["stride"] - ch[name]["stride"]
    assert all(r["n"] == 10 and len(r["x"]) == 10 and len(r["x"][0]) == 3 for r in recs)
    assert [r["step"] for r in recs] == sorted({r["step"] for r in recs}), "TRUTH repeated or out of order"


def test_make_sil_names_a_missing_scenario_and_what_is_there(tmp_path):
    """A mistyped SCENARIO= stops with exit 2 before anything runs, naming what it
    looked for and the scenarios there are; no output directory is made."""
    out = tmp_path / "nope"
    res = subprocess.run(["make", "--no-print-directory", "-C", str(REPO), "sil", "SCENARIO=paper-case-1",
                          f"SIL_OUT={out}"], capture_output=True, text=True, timeout=900, env=ENV,
                         stdin=subprocess.DEVNULL)
    assert res.returncode != 0
    assert ("make sil: no scenario 'paper-case-1': neither a file nor sil/scenarios/paper-case-1.scn"
            in res.stderr), res.stderr[-2000:]
    assert re.search(r"\(there: .*\bpaper-case1\b.*\bpaper-case2\b", res.stderr), res.stderr[-2000:]
    assert not out.exists()


def test_a_failed_rerun_leaves_no_plots_of_the_last_run(run, tmp_path):
    """make sil into a directory that holds a good run's outputs, with a run that
    fails (agent 1 kills itself at step 500): the failure is the exit code and
    the directory holds no trajectory.csv or figure of the earlier run beside
    the new, failed run's log and summary."""
    import shutil
    good, _, _, _ = run
    out = tmp_path / "rerun"
    shutil.copytree(good, out)
    res = subprocess.run(["make", "--no-print-directory", "-C", str(REPO), "sil", f"SIL_OUT={out}",
                          "SIL_ARGS=--kill-agent 1@500"], capture_output=True, text=True, timeout=900, env=ENV,
                         stdin=subprocess.DEVNULL)
    assert res.returncode != 0
    left = sorted(p.name for p in out.iterdir())
    assert not [n for n in left if n == "trajectory.csv" or n.endswith(".png")], left
    assert json.loads((out / "summary.json").read_text())["steps_done"] < 1000
