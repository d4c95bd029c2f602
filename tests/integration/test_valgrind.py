"""A short SIL run, and the scenario checker on every malformed scenario, under
valgrind memcheck: no memory error and no definitely-lost block in any of our
processes (docs/fuzzing.md, "Valgrind").

    make test-valgrind        (mk/san.mk; sets DAT_TEST_VALGRIND=1)

valgrind cannot run ASan builds, so this uses the plain build: $DAT_VALGRIND_BIN
(default build/host-double-dyn: `make build AGENT_LINK=dynamic`, whose dat-agent
is linked dynamically; valgrind cannot follow malloc in the default static
one), never the SAN=1 one.  dat-sil is started under
valgrind with --trace-children=yes, so the plant and every agent run under it
too (and dat-logger where the launcher uses it); lcm-logger (not ours) is
skipped.  Each process writes its own log (vg.<pid>.log); every log must say
"ERROR SUMMARY: 0 errors", and the logs must cover the launcher, the plant and
every agent.  Definitely-lost leaks count as errors
(--errors-for-leak-kinds=definite).  One suppression (valgrind.supp): the
GRecMutex that liblcm 1.3.1's lcm_handle() makes glib allocate and
lcm_destroy() never frees (56 bytes once per lcm_t; reproduced by a 10-line
liblcm-only program).  Still-reachable glib/liblcm globals are not errors.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("DAT_VALGRIND_BIN", REPO / "build" / "host-double-dyn"))
BAD = sorted((REPO / "tests" / "scenarios" / "bad").glob("*.scn"))
GOOD = sorted((REPO / "tests" / "scenarios" / "good").glob("*.scn")) + sorted((REPO / "sil" / "scenarios").glob("*.scn"))
ENV = dict(os.environ, PYTHONPATH=str(REPO / "build" / "gen" / "python"))

pytestmark = [
    pytest.mark.skipif(os.environ.get("DAT_TEST_VALGRIND") != "1",
                       reason="valgrind tests run by `make test-valgrind` (DAT_TEST_VALGRIND=1)"),
    pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind not installed"),
]

VALGRIND = ["valgrind", "--tool=memcheck", "--error-exitcode=99", "--trace-children=yes",
            "--trace-children-skip=*lcm-logger*", "--leak-check=full",
            "--errors-for-leak-kinds=definite", "--show-leak-kinds=definite", "--track-origins=yes",
            "--num-callers=30", "--suppressions=" + str(Path(__file__).with_name("valgrind.supp"))]

SCENARIO = """# valgrind run: small and short (3 agents, 0.2 s = 200 steps)
name      = vg-alg{alg}
algorithm = {alg}
n         = 3
p         = 2
{kappa}
alpha     = 20
gamma     = 5
beta      = 400
dt        = 0.001
duration  = 0.2
error_window = 0.1
x0        = 0.1*(i-2), -0.2*(i-2)
v0        = 0.2*(i-2),  0.1*(i-2)
r0        = 0.1*(i-2), -0.2*(i-2)
vr0       = 0.2*(i-2),  0.1*(i-2)
ar        = 0.1*(sin(5*t) + mod(t,2))*i, 0.1*(cos(5*t) + mod(t,2))*i
"""


def not_asan(binary: Path):
    res = subprocess.run(["nm", "-D", "--undefined-only", str(binary)], capture_output=True, text=True)
    if "__asan_init" in res.stdout:
        pytest.fail(f"{binary} is an ASan build; valgrind needs the plain one (DAT_VALGRIND_BIN)")
    # a static binary has no program interpreter: memcheck could not replace its malloc
    if b"/ld-linux" not in binary.read_bytes()[:4096]:
        pytest.fail(f"{binary} is linked statically; valgrind needs the AGENT_LINK=dynamic build (DAT_VALGRIND_BIN)")


def read_logs(logdir: Path) -> dict[str, list[dict]]:
    """program name -> [{pid, errors, definitely_lost, log}] for every valgrind log."""
    out: dict[str, list[dict]] = {}
    for log in sorted(logdir.glob("vg.*.log")):
        text = log.read_text(errors="replace")
        cmd = re.search(r"^==\d+== Command: (\S+)", text, re.M)
        summ = re.search(r"ERROR SUMMARY: (\d+) errors", text)
        lost = re.search(r"definitely lost: ([\d,]+) bytes", text)
        prog = Path(cmd.group(1)).name if cmd else "?"
        out.setdefault(prog, []).append({
            "log": str(log),
            "errors": int(summ.group(1)) if summ else None,
            "definitely_lost": int(lost.group(1).replace(",", "")) if lost else 0,
        })
    return out


def assert_clean(logs: dict[str, list[dict]]):
    bad = [(prog, e) for prog, es in logs.items() for e in es
           if e["errors"] is None or e["errors"] != 0 or e["definitely_lost"] != 0]
    assert not bad, "valgrind reports:\n" + "\n".join(
        f"{prog}: {e['errors']} errors, {e['definitely_lost']} bytes definitely lost, see {e['log']}"
        for prog, e in bad)


@pytest.mark.parametrize("alg", [1, 2])
def test_sil_run_under_valgrind(tmp_path, alg):
    for b in ("dat-sil", "dat-plant", "dat-agent"):
        not_asan(BIN / b)
    scn = tmp_path / f"vg-alg{alg}.scn"
    scn.write_text(SCENARIO.format(alg=alg, kappa="kappa     = 2" if alg == 2 else ""))
    logs = tmp_path / "vg"
    logs.mkdir()
    out = tmp_path / "out"
    # valgrind slows every process 20-50x: generous silence timeout, long test timeout
    cmd = VALGRIND + [f"--log-file={logs}/vg.%p.log", str(BIN / "dat-sil"), str(scn), "--out", str(out),
                      "--bin-dir", str(BIN), "--agent-timeout", "60", "--progress", "0"]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=ENV)
    assert res.returncode == 0, f"dat-sil under valgrind exited {res.returncode}:\n{res.stderr[-4000:]}"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["steps_done"] == summary["steps"] == 200
    found = read_logs(logs)
    # every process of ours ran under valgrind and wrote its summary
    assert len(found.get("dat-sil", [])) == 1, found
    assert len(found.get("dat-plant", [])) == 1, found
    assert len(found.get("dat-agent", [])) == 3 + 1, found  # the 3 agents and the check of agent 0's command line
    assert_clean(found)


def test_scenario_checker_under_valgrind(tmp_path):
    """Every malformed scenario: exit 2 with file:line, and no memory error on the error path;
    every valid one parses (--json) cleanly."""
    not_asan(BIN / "dat-scenario")
    assert len(BAD) >= 20
    logs = tmp_path / "vg"
    logs.mkdir()
    for f in BAD:
        res = subprocess.run(VALGRIND + [f"--log-file={logs}/vg.{f.stem}.%p.log", str(BIN / "dat-scenario"),
                                         "--check", str(f)], capture_output=True, text=True, timeout=120)
        assert res.returncode == 2, f"{f.name}: exit {res.returncode}: {res.stderr}"
        assert re.match(re.escape(str(f)) + r"(:\d+)?: ", res.stderr), res.stderr
    for f in GOOD:
        res = subprocess.run(VALGRIND + [f"--log-file={logs}/vg.{f.stem}.%p.log", str(BIN / "dat-scenario"),
                                         "--json", str(f)], capture_output=True, text=True, timeout=120)
        assert res.returncode == 0, f"{f.name}: exit {res.returncode}: {res.stderr}"
        json.loads(res.stdout)
    found = read_logs(logs)
    assert len(found.get("dat-scenario", [])) == len(BAD) + len(GOOD)
    assert_clean(found)
