"""sil/bench/cpu_probe.py, the machine-state probe at the start and the end of make bench:
one figure per allowed CPU, alone and with every CPU busy, labels kept side by side, bad
usage refused with a message naming the option."""
import json
import os
import subprocess
import sys
from pathlib import Path

from sil_helpers import BIN

PROBE = Path(__file__).resolve().parents[2] / "sil" / "bench" / "cpu_probe.py"


def run(*args, timeout=120):
    return subprocess.run([sys.executable, str(PROBE), *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


def test_one_figure_per_cpu_and_labels_side_by_side(tmp_path):
    out = tmp_path / "cpus.json"
    for label in ("start", "end"):
        r = run("--bin", BIN, "--out", out, "--label", label, "--rounds", 1)
        assert r.returncode == 0, r.stderr
        assert f"cpu probe ({label})" in r.stdout
    d = json.loads(out.read_text())
    assert set(d) == {"start", "end"}
    cpus = sorted(os.sched_getaffinity(0))
    for e in d.values():
        assert e["cpus"] == cpus and e["rounds"] == 1
        keys = {str(c) for c in cpus}
        assert set(e["alone_ns"]) == keys == set(e["together_ns"]) == set(e["together_over_alone"])
        for c in keys:
            # a measured cost per agent-step (its speed is the benchmark's business, not a test's:
            # only that it is a positive finite time, not a 0 or a unit mix-up of 1e3 or more)
            assert 0 < e["alone_ns"][c] < 1e6 and 0 < e["together_ns"][c] < 1e6
            assert e["runs"]["alone_ns"][c] == [e["alone_ns"][c]]


def test_bad_usage_names_the_option(tmp_path):
    r = run("--bin", tmp_path, "--out", tmp_path / "x.json", "--label", "start")
    assert r.returncode == 2 and "--bin: no dat-batch in" in r.stderr
    r = run("--bin", BIN, "--out", tmp_path / "x.json", "--label", "start", "--rounds", 0)
    assert r.returncode == 2 and "--rounds wants an integer >= 1" in r.stderr
    assert not (tmp_path / "x.json").exists()
