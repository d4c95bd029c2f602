"""`make sil` and `make batch` in a checkout whose path has a space and a quote.

Users clone into paths such as `~/My Projects/dat`. The Makefile's recipes hand
the checkout's absolute path (PYTHONPATH of the tools, DAT_BIN of the tests) and
the user's SCENARIO=, SIL_OUT=, BATCH_OUT= to the shell; unquoted, a space split
them (`make sil` failed after the run with "ace/m/build/gen/python: No such file
or directory", exit 127). This copies the source tree to such a path, builds
there and runs both goals' recipes on a short scenario whose file and output
directory have spaces too.

The copy uses this checkout's venv (VENV=): making a second one would only test
pip. Slow (a build of the host programs in the copy): selected by `make
test-make-sil`.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
VENV = Path(sys.executable).parent.parent
ENV = dict(os.environ)
for k in ("MAKEFLAGS", "MAKELEVEL", "MFLAGS", "SAN", "ARITH", "SCENARIO", "FORCE", "SIL_ARGS", "AGENT_LINK",
          "PYTHONPATH"):
    ENV.pop(k, None)

SHORT = (REPO / "sil" / "scenarios" / "paper-case1.scn").read_text().replace(
    "duration  = 20 ", "duration  = 0.2")


@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    assert "duration  = 0.2" in SHORT, "paper-case1.scn's duration line changed: update SHORT"
    top = tmp_path_factory.mktemp("paths") / "my projects" / "dat 'q'"
    # copy2 keeps the times: the copied tools/requirements.txt must not look newer than VENV's stamp
    shutil.copytree(REPO, top, symlinks=True, copy_function=shutil.copy2,
                    ignore=shutil.ignore_patterns("build", ".venv", ".git", "__pycache__", "*.pyc"))
    scn = top.parent / "short case.scn"
    scn.write_text(SHORT)
    return top, scn


def make(top: Path, *args: str, venv=VENV, env=None, timeout=900):
    """make in top with VENV=venv (None: the tree's own .venv) and the environment env (default ENV)."""
    res = subprocess.run(["make", "--no-print-directory", "-C", str(top), *([f"VENV={venv}"] if venv else []), *args],
                         capture_output=True, text=True, timeout=timeout, env=env or ENV, stdin=subprocess.DEVNULL)
    return res, res.stdout + res.stderr


@pytest.mark.parametrize("goal,outvar", [("sil-run", "SIL_OUT"), ("batch-run", "BATCH_OUT")])
def test_make_runs_in_a_path_with_spaces_and_quotes(tree, goal, outvar):
    top, scn = tree
    out = top.parent / f"out {goal}" / "it's here"
    res, text = make(top, goal, f"SCENARIO={scn}", f"{outvar}={out}")
    assert res.returncode == 0, text[-4000:]
    assert "No such file" not in text, text[-4000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["steps"] == 200 and summary["n"] == 10
    assert (out / "trajectory.csv").read_text().count("\n") == 22   # header + steps 0, 10, ..., 200 (truth_every 10)
    for fig in ("positions", "velocities", "tracking_error", "filter", "control"):
        assert (out / f"{fig}.png").stat().st_size > 1000, fig
    assert "result: scenario=paper-case1 " in res.stdout
    # VENV= is the venv make uses and checks: the copy made no second one (with pip)
    assert not (top / ".venv" / "pyvenv.cfg").exists()


def test_make_batch_default_output_of_a_scenario_with_spaces(tree):
    """Without BATCH_OUT= the output is build/batch/<the file's name without .scn>: make's
    notdir/basename split 'short case.scn' into 'short' and 'case' (build/batch/<dirs> short case)."""
    top, scn = tree
    res, text = make(top, "batch-run", f"SCENARIO={scn}")
    assert res.returncode == 0, text[-4000:]
    assert json.loads((top / "build" / "batch" / "short case" / "summary.json").read_text())["steps"] == 200


def test_make_names_a_missing_scenario_with_spaces(tree):
    top, _ = tree
    for goal in ("sil-run", "batch-run"):
        res, text = make(top, goal, "SCENARIO=no such case")
        assert res.returncode == 2, text[-2000:]
        first = f"make {goal[:-4]}: no scenario 'no such case': neither a file nor sil/scenarios/no such case.scn"
        assert first in res.stderr, res.stderr


def test_a_copied_trees_venv_is_not_taken_for_its_own(tree):
    """A copied or moved checkout's .venv names the old tree (its scripts' #! lines, the
    editable install of dat_tools): its stamp holds the venv's path, but make only compared
    file times, so `make venv` in the copy did nothing and every tool ran the other tree's code
    (or failed after the run: 'cannot execute: required file not found'). Now install-deps.sh
    is asked every time and makes a new venv. Here with the original's stamp and python in
    the copy, and PYTHON=/bin/false, so that making it fails at once instead of installing."""
    top, _ = tree
    (top / ".venv" / "bin").mkdir(parents=True, exist_ok=True)
    shutil.copy2(VENV / ".requirements.sha", top / ".venv" / ".requirements.sha")
    os.utime(top / ".venv" / ".requirements.sha")  # newer than the requirements, as in a copy of a made tree
    py = top / ".venv" / "bin" / "python"
    if not py.exists():
        py.symlink_to(VENV / "bin" / "python")
    res, _ = make(top, "venv", venv=None, env=dict(ENV, PYTHON="/bin/false"), timeout=300)
    assert f"install-deps: creating Python venv {top}/.venv" in res.stderr, res.stdout + res.stderr
    assert res.returncode != 0


def test_make_without_a_working_venv_starts_nothing(tree, tmp_path):
    """The tools make runs after the run (dat-export, dat-plot) and dat-gains before it need the
    venv: without one, make sil-run used to skip dat-gains without a word, run, and then fail
    at dat-export with exit 127 and no result line. Now: a message, exit 2, no run. (batch-run
    makes the venv VENV= names first, as make batch does: with PYTHON=/bin/false that fails,
    and nothing runs either.)"""
    top, scn = tree
    out = tmp_path / "sil"
    res, _ = make(top, "sil-run", f"SCENARIO={scn}", f"SIL_OUT={out}", venv=f"{tmp_path}/none")
    assert res.returncode == 2, res.stdout[-2000:] + res.stderr[-2000:]
    assert (f"make sil: {tmp_path}/none has no working dat_tools, which dat-gains, dat-export and "
            "dat-plot need (make venv makes it); nothing started") in res.stderr, res.stderr
    assert not out.exists()
    out = tmp_path / "batch"
    res, _ = make(top, "batch-run", f"SCENARIO={scn}", f"BATCH_OUT={out}", venv=f"{tmp_path}/none",
                  env=dict(ENV, PYTHON="/bin/false"))
    assert res.returncode != 0 and f"install-deps: creating Python venv {tmp_path}/none" in res.stderr, res.stderr
    assert not out.exists()


def test_a_venv_named_by_venv_is_never_remade_over(tree, tmp_path):
    """VENV= may name another tree's venv: when it did not match this tree's requirements,
    install-deps remade it (--clear) around this tree, and the two trees then kept remaking
    each other's. Now an existing one that does not match is refused, its files untouched."""
    top, _ = tree
    other = tmp_path / "other-venv"
    (other / "bin").mkdir(parents=True)
    (other / "keep").write_text("another tree's\n")
    res, _ = make(top, "venv", venv=other, timeout=300)
    assert res.returncode != 0
    assert f"install-deps: VENV={other} is not this tree's venv as it stands" in res.stderr, res.stderr
    assert (other / "keep").read_text() == "another tree's\n" and sorted(p.name for p in other.iterdir()) == ["bin", "keep"]
    res, _ = make(top, "venv", venv="/tmp/a b", timeout=300)
    assert res.returncode == 2 and "VENV must be one path without spaces (got '/tmp/a b')" in res.stderr
