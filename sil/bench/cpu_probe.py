#!/usr/bin/env python3
"""The machine's state for `make bench`: how fast each CPU runs the firmware
core, alone and with every CPU busy at once.

  cpu_probe.py --bin DIR --out FILE --label LABEL [--rounds R]

Each round runs `dat-batch paper-case1.scn --core-bench` (the core's cost per
agent-step, its median over 11 samples of 2e5 agent-steps, about 0.15 s)
pinned to each allowed CPU in turn ("alone"), then one copy pinned to every
CPU at the same time ("together").  Medians over the rounds go into FILE
(JSON) under the label, next to what an earlier label wrote.

Why: this 2-CPU guest's CPUs are not always two whole cores.  Measured here
(2026-12-13, BENCHMARKS.md): at times two CPU-bound processes at once each run
at about half their speed alone (the two CPUs then share one physical core's
execution units, as SMT siblings do); at other times they do not slow each
other, but one CPU runs the core 1.3-1.7x slower than the other even alone (a
busy neighbour on its physical core, which /proc/stat does not count as
steal).  A run of `make bench` is read against these figures: they are
measured and reported, never used to correct a result.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
SCENARIO = REPO / "sil" / "scenarios" / "paper-case1.scn"
NS = re.compile(r'"ns_per_agent_step": ([0-9.eE+-]+)')


def bench_cmd(bindir: Path):
    return [str(bindir / "dat-batch"), str(SCENARIO), "--core-bench", "--repeat", "11"]


def pinned(cpu: int):
    return lambda: os.sched_setaffinity(0, {cpu})


def parse(out: str, cpu: int) -> float:
    m = NS.search(out)
    if not m:
        raise SystemExit(f"cpu_probe: no ns_per_agent_step in the output of the core bench on CPU {cpu}: {out[-300:]!r}")
    return float(m.group(1))


def run_alone(bindir: Path, cpu: int, timeout: float) -> float:
    res = subprocess.run(bench_cmd(bindir), capture_output=True, text=True, timeout=timeout, preexec_fn=pinned(cpu))
    if res.returncode != 0:
        raise SystemExit(f"cpu_probe: the core bench on CPU {cpu} exited with {res.returncode}: {res.stderr[-300:]}")
    return parse(res.stdout, cpu)


def run_together(bindir: Path, cpus, timeout: float) -> dict:
    procs = {c: subprocess.Popen(bench_cmd(bindir), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                 preexec_fn=pinned(c)) for c in cpus}
    out = {}
    try:
        for c, p in procs.items():
            so, se = p.communicate(timeout=timeout)
            if p.returncode != 0:
                raise SystemExit(f"cpu_probe: the core bench on CPU {c} (all CPUs at once) exited with "
                                 f"{p.returncode}: {se[-300:]}")
            out[c] = parse(so, c)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", required=True, type=Path, help="directory with dat-batch")
    ap.add_argument("--out", required=True, type=Path, help="JSON file (other labels in it are kept)")
    ap.add_argument("--label", required=True, help="key of this probe in the file (make bench: start, after-bench-batch, ...)")
    ap.add_argument("--rounds", type=int, default=5, help="rounds (default 5)")
    ap.add_argument("--timeout", type=float, default=60, help="seconds per core bench before giving up (default 60)")
    a = ap.parse_args(argv)
    if a.rounds < 1:
        ap.error(f"--rounds wants an integer >= 1, got {a.rounds}")
    if not (a.bin / "dat-batch").is_file():
        ap.error(f"--bin: no dat-batch in {a.bin}")
    cpus = sorted(os.sched_getaffinity(0))
    alone = {c: [] for c in cpus}
    together = {c: [] for c in cpus}
    t0 = time.time()
    try:
        for _ in range(a.rounds):
            for c in cpus:
                alone[c].append(run_alone(a.bin, c, a.timeout))
            for c, v in run_together(a.bin, cpus, a.timeout).items():
                together[c].append(v)
    except subprocess.TimeoutExpired as e:
        raise SystemExit(f"cpu_probe: the core bench took longer than {e.timeout:g} s") from None
    med = statistics.median
    probe = {
        "what": "dat-batch paper-case1 --core-bench (ns per agent-step, median of 11 samples) pinned to each CPU "
                "alone, then on every CPU at once; medians over the rounds",
        "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(t0)),
        "seconds": round(time.time() - t0, 2),
        "rounds": a.rounds,
        "cpus": cpus,
        "alone_ns": {str(c): med(alone[c]) for c in cpus},
        "together_ns": {str(c): med(together[c]) for c in cpus},
        # per round, the CPU's time with every CPU busy over its time alone (> 1: slower together)
        "together_over_alone": {str(c): med([t / s for t, s in zip(together[c], alone[c])]) for c in cpus},
        "runs": {"alone_ns": {str(c): alone[c] for c in cpus}, "together_ns": {str(c): together[c] for c in cpus}},
    }
    doc = {}
    if a.out.exists():
        try:
            doc = json.loads(a.out.read_text())
        except ValueError:
            doc = {}
    doc[a.label] = probe
    a.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = a.out.with_suffix(a.out.suffix + ".tmp")
    tmp.write_text(json.dumps(doc, indent=1) + "\n")
    tmp.replace(a.out)
    print(f"cpu probe ({a.label}): core step alone " +
          ", ".join(f"CPU {c} {probe['alone_ns'][str(c)]:.1f} ns" for c in cpus) +
          "; all CPUs at once " + ", ".join(f"CPU {c} {probe['together_ns'][str(c)]:.1f} ns" for c in cpus) +
          f" (medians of {a.rounds}, {probe['seconds']:.1f} s)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
