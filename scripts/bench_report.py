#!/usr/bin/env python3
"""The last step of `make bench`: merges what the bench targets wrote
(build/bench/target.json from bench-target, sil.json from bench-sil,
batch.json from bench-batch, build/target/size.txt from size, cpus.json from
sil/bench/cpu_probe.py at the start and after each part) into
build/bench/bench.json and prints one table of every figure with its issue
target and whether this run met it.

It only reads and compares measured figures; a missing input is reported as
missing, never filled in.
"""

from __future__ import annotations

import json
import os
import platform
import re
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "build" / "bench"


def load(name):
    p = BENCH / name
    if not p.exists():
        return None
    with open(p) as f:
        return json.load(f)


def machine():
    cpu = "?"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "nproc": os.cpu_count(), "platform": platform.platform(),
            "loadavg_at_report": list(os.getloadavg())}


def rows_target(t, size_txt):
    rows = []
    budgets = {"cortex-m4f": 300, "cortex-m3": 600}
    if t:
        for tgt, b in budgets.items():
            if tgt in t:
                v = t[tgt]["core_insn_per_step"]
                rows.append(("4", f"{tgt} ({t[tgt]['arith']}) core instructions/step", f"{v:.0f}", f"<= {b}", v <= b))
        for tgt in t:  # targets issue 4 set no limit for (cortex-m0): reported only
            if tgt not in budgets:
                v = t[tgt]["core_insn_per_step"]
                rows.append(("4", f"{tgt} ({t[tgt]['arith']}) core instructions/step", f"{v:.0f}", "no limit", None))
    if size_txt:
        for line in size_txt.splitlines():
            m = re.match(r"(cortex-m\S+)\s+\S+\s+\d+\s+\d+\s+\d+\s+\d+\s+(\d+)/(\d+)\s+(\d+)/(\d+)", line)
            if m:
                fl, flmax, ram, rammax = (int(m.group(k)) for k in range(2, 6))
                rows.append(("4", f"{m.group(1)} flash / RAM (B)", f"{fl} / {ram}", f"<= {flmax} / {rammax}",
                             fl <= flmax and ram <= rammax))
    return rows


def rows_sil(s):
    rows = []
    if not s:
        return rows
    ls = {e["n"]: e for e in s.get("lockstep", [])}
    for n, e in sorted(ls.items()):
        rows.append(("5", f"lockstep n={n} us/step (rtf)", f"{e['median_us_per_step']:.0f} ({e['median_rtf']:.2f}x)",
                     {10: "rtf >= 4", 100: "rtf >= 0.5"}.get(n, "-"),
                     {10: e["median_rtf"] >= 4, 100: e["median_rtf"] >= 0.5}.get(n)))
        rows.append(("5", f"lockstep n={n} / raw-UDP floor", f"{e['ratio_to_floor']:.2f} ({e['floor_median_us_per_step']:.0f} us)",
                     "<= 2" if n in (10, 100) else "-", e["ratio_to_floor"] <= 2 if n in (10, 100) else None))
    for e in s.get("naive_single_group_lcm", []):
        n = e["n"]
        if n in ls:
            sp = e["phases3_median_us_per_step"] / ls[n]["median_us_per_step"]
            rows.append(("5", f"naive single-group LCM n={n} us/step (speed-up)",
                         f"{e['phases3_median_us_per_step']:.0f} ({sp:.1f}x)", ">= 3x" if n == 10 else "-",
                         sp >= 3 if n == 10 else None))
    if 10 in ls and 100 in ls:
        r = ls[100]["us_per_agent_step"] / ls[10]["us_per_agent_step"]
        rows.append(("5", "per-agent cost n=100 / n=10", f"{r:.2f}", "<= 1.5", r <= 1.5))
    floor = s.get("realtime_floor") or {}
    for key, label, fkey in (("realtime", "real-time n=10 normal priority", "normal"),
                             ("realtime_rt_priority", "real-time n=10 SCHED_FIFO (default)", "default")):
        rt = s.get(key)
        if not rt:
            continue
        rows.append(("5", f"{label} missed periods", f"{100 * rt['median_missed_rate']:.2f} %", "<= 0.5 %",
                     rt["median_missed_rate"] <= 0.005))
        if fkey in floor:
            rows.append(("5", f"  its floor: 11 idle 1 kHz tasks, missed periods",
                         f"{100 * floor[fkey]['median_missed_rate']:.2f} %", "report", None))
        rows.append(("5", f"{label} jitter p50 / p99 / max (us)",
                     f"{rt['median_agent_jitter_p50_us']:.0f} / {rt['median_agent_jitter_p99_us']:.0f} / "
                     f"{rt['median_worst_jitter_max_us']:.0f}", "report", None))
        rows.append(("5", f"{label} max_pos_err / sum drift (m)",
                     f"{rt['median_max_pos_err']:.3g} / {rt['median_max_sum_drift']:.3g}", "report", None))
    return rows


def rows_batch(b):
    rows = []
    if not b:
        return rows
    for e in b.get("batch", []):
        goal = {10: 2000, 1000: 20}.get(e["n"])
        rows.append(("5", f"batch n={e['n']} rtf ({e['mode']})", f"{e['median_rtf']:.0f}x",
                     f">= {goal}" if goal else "-", e["median_rtf"] >= goal if goal else None))
    for e in b.get("core_step", []):
        rows.append(("5", f"host core step ({e['arith']}) ns/agent-step", f"{e['ns_per_agent_step']:.1f}", "report", None))
    return rows


def rows_cpus(c):
    """The machine's state at the start of the run and after each part (cpu_probe.py), in the
    order the probes ran."""
    rows = []
    if not c:
        return rows
    for label, e in c.items():
        cpus = [str(x) for x in e["cpus"]]
        rows.append(("-", f"machine ({label}): core step alone per CPU (ns)",
                     " / ".join(f"{e['alone_ns'][k]:.1f}" for k in cpus), "report", None))
        rows.append(("-", f"machine ({label}): every CPU busy at once (ns)",
                     " / ".join(f"{e['together_ns'][k]:.1f}" for k in cpus), "report", None))
    return rows


USAGE = "usage: bench_report.py   (no arguments; make bench runs it last)"


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    # an argument is a question (--help) or a mistake: answer it without writing
    # build/bench/bench.json, which `--help` used to replace from whatever inputs were there
    if argv:
        if argv[0] in ("-h", "--help"):
            try:
                print(USAGE + "\n\n" + __doc__.strip(), flush=True)
            except BrokenPipeError:  # (| head)
                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            return 0
        print(f"{USAGE}\nbench_report.py: unexpected argument {argv[0]!r}; nothing written", file=sys.stderr)
        return 2
    t, s, b = load("target.json"), load("sil.json"), load("batch.json")
    c = load("cpus.json")
    size_p = ROOT / "build" / "target" / "size.txt"
    size_txt = size_p.read_text() if size_p.exists() else None
    rows = rows_cpus(c) + rows_target(t, size_txt) + rows_sil(s) + rows_batch(b)
    missing = [n for n, v in (("cpus.json", c), ("target.json", t), ("sil.json", s), ("batch.json", b),
                              ("size.txt", size_txt)) if v is None]
    doc = {"command": "make bench", "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "machine": machine(), "missing_inputs": missing,
           "rows": [{"issue": i, "what": w, "measured": m, "target": g, "met": ok} for i, w, m, g, ok in rows],
           "target": t, "sil": s, "batch": b, "size": size_txt, "cpus": c}
    BENCH.mkdir(parents=True, exist_ok=True)
    with open(BENCH / "bench.json", "w") as f:
        json.dump(doc, f, indent=1)
    w = max(len(r[1]) for r in rows) if rows else 10
    print(f"\nmake bench summary ({doc['machine']['cpu']}, {doc['machine']['nproc']} cores, "
          f"load {doc['machine']['loadavg_at_report'][0]:.1f})")
    print(f"{'issue':5}  {'what':{w}}  {'measured':>28}  {'target':>14}  met")
    for i, what, m, g, ok in rows:
        print(f"{i:5}  {what:{w}}  {m:>28}  {g:>14}  {'-' if ok is None else ('yes' if ok else 'NO')}")
    if missing:
        print(f"missing inputs: {', '.join(missing)}")
    print(f"wrote {BENCH / 'bench.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
