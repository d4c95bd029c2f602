"""dat-sil and dat-batch given input they cannot use: refused before anything
starts (exit 2, a message naming what), no output directory, no process left."""

from __future__ import annotations

import os
import signal
import subprocess
import time

from sil_helpers import BIN, ENV, SMALL


def run(argv, **kw):
    return subprocess.run([str(a) for a in argv], capture_output=True, text=True, timeout=120, env=ENV, **kw)


def test_a_scenario_from_a_pipe_is_refused_before_anything_starts(tmp_path):
    """dat-sil read a piped scenario (a <(...), /dev/stdin), started the logger and the
    agents, and then the plant, which reads the file again, found it empty: the run
    failed ('the plant exited with code 2') and left log.lcm and a summary."""
    out = tmp_path / "o"
    res = run(["bash", "-c", f'exec "$0" /dev/stdin --out "$1" < <(cat "$2")', BIN / "dat-sil", out, SMALL])
    assert res.returncode == 2, res.stderr
    assert ("dat-sil: /dev/stdin: not a regular file (a pipe); the plant reads the scenario again, so give a file; "
            "nothing started") in res.stderr, res.stderr
    assert not out.exists()
    res = run([BIN / "dat-sil", tmp_path, "--out", out])
    assert res.returncode == 2, res.stderr
    assert f"dat-sil: {tmp_path}: a directory, not a scenario file; nothing started" in res.stderr, res.stderr
    assert not out.exists()


def test_a_check_that_times_out_is_killed_with_its_children(tmp_path):
    """A --bin-dir dat-agent whose --check-only does not answer (a wrapper script that
    runs a program instead of exec'ing it): dat-sil killed only the script, and the
    program it ran stayed, an orphan holding dat-sil's stderr open (so a caller
    reading it, like this test, waited for that program's end)."""
    from sil_helpers import bin_dir_with

    marker = f"{time.time() % 1000:.6f}"
    real = BIN / "dat-agent"
    script = (f'#!/bin/sh\ncase "$*" in *--check-only*) sleep 1{marker}; exit 0;; esac\n'
              f'exec {real} "$@"\n')
    bindir = bin_dir_with(tmp_path, "dat-agent", script)
    out = tmp_path / "o"
    t0 = time.monotonic()
    res = run([BIN / "dat-sil", SMALL, "--out", out, "--bin-dir", bindir])
    assert res.returncode == 2, res.stderr
    assert "--check-only did not answer within 10 s; nothing started" in res.stderr, res.stderr
    assert time.monotonic() - t0 < 30
    assert not out.exists()
    left = subprocess.run(["pgrep", "-f", f"sleep 1{marker}"], capture_output=True, text=True).stdout.split()
    for pid in left:
        os.kill(int(pid), signal.SIGKILL)
    assert left == [], "the check's child was left running"
