#!/usr/bin/env python3
"""make bench-sil: the host SIL benchmarks of issue 5, in one run, medians over
repeats, written to build/bench/sil.json (docs/transport.md explains them).

  lockstep   dat-sil (agents + plant + run-bus lcm-logger) at n = 10 (paper
             case 1, 20 s), 30 and 100 (ring, 1 ms, case-1 gains; scenarios
             generated here, shorter durations)
  floor      dat-bench-pattern --mode raw: the same processes and message
             pattern over plain UDP, interleaved run by run with the lockstep;
             three receive variants (plain poll + recvmmsg; with one sched_yield
             before blocking; yield and blocking in recvmmsg itself, as dtp
             does), each at normal priority: the fastest median is the floor
  naive      dat-bench-pattern --mode lcm-single: one liblcm udpm group for
             everything, at n = 10 and 30, with the same three-phase pattern
             and with the two-phase pattern of issue 5's measurement
  lcm-inbox  dat-bench-pattern --mode lcm-inbox: liblcm with one URL per
             inbox (why the SIL does not use liblcm for the control traffic)
  realtime   dat-sil --realtime on paper case 1 (n = 10, 1 kHz, 20 s), at normal
             priority (--rt-priority 0) and with dat-sil's default (SCHED_FIFO 10
             for agents and plant where permitted; the policy each run used is
             recorded)
  timer      dat-bench-timer: real-time mode's floor, 11 processes (the 10 agents'
             tasks and the plant's) each on its own 1 kHz timerfd doing nothing,
             under the same two policies, 20 s, interleaved with the real-time
             runs: the missed periods this machine's scheduling alone gives

Timing on a shared 2-core machine is noisy: every figure is a median, and the
lockstep and its floor are measured alternately so that they see the same load.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def sh(cmd, timeout=900, env=None):
    res = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=timeout, env=env)
    if res.returncode != 0:
        sys.stderr.write(res.stderr[-3000:])
        raise SystemExit(f"bench-sil: FAILED: {' '.join(map(str, cmd))} exited with {res.returncode}")
    return res


def ring_scenario(out: Path, n: int, duration: float) -> Path:
    text = (REPO / "sil" / "scenarios" / "paper-case1.scn").read_text()
    text = re.sub(r"^name\s*=.*$", f"name = bench-ring{n}", text, flags=re.M)
    text = re.sub(r"^n\s*=.*$", f"n = {n}", text, flags=re.M)
    text = re.sub(r"^duration\s*=.*$", f"duration = {duration:g}", text, flags=re.M)
    text = text.replace("(i-5)", "(i-n/2)")
    path = out / f"bench-ring{n}.scn"
    path.write_text(text)
    return path


FAILURES = []


def sil_run(bindir: Path, scn: Path, out: Path, *extra) -> dict:
    """One dat-sil run; a failed run (e.g. an agent unscheduled for longer than
    the agent timeout on an overloaded host) is recorded and run again, twice at most."""
    for attempt in range(3):
        res = subprocess.run([str(c) for c in (bindir / "dat-sil", scn, "--out", out, "--progress", "0", *extra)],
                             capture_output=True, text=True, timeout=900)
        if res.returncode == 0:
            return json.loads((out / "summary.json").read_text())
        FAILURES.append({"run": str(out), "attempt": attempt, "rc": res.returncode,
                         "stderr": res.stderr.strip().splitlines()[-3:], "loadavg": os.getloadavg()})
        print(f"bench-sil: run {out.name} failed (rc {res.returncode}), again: {res.stderr.strip().splitlines()[-3:]}",
              flush=True)
    raise SystemExit(f"bench-sil: FAILED: {out} failed 3 times")


def pattern(bindir: Path, mode: str, n: int, steps: int, phases: int = 3, *extra) -> dict:
    res = sh([bindir / "dat-bench-pattern", "--mode", mode, "--n", n, "--steps", steps, "--phases", phases, *extra])
    return json.loads(res.stdout.strip().splitlines()[-1])


def med(xs):
    return statistics.median(xs) if xs else None


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True, type=Path)
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--rt-repeat", type=int, default=5, help="real-time runs of each policy (alternating)")
    ap.add_argument("--quick", action="store_true", help="short runs (a smoke test of the benchmark itself)")
    args = ap.parse_args()
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    work = out / "sil-work"
    work.mkdir(exist_ok=True)
    R = args.repeat
    quick = args.quick
    t_start = time.time()

    cases = [  # n, scenario, steps
        (10, REPO / "sil" / "scenarios" / "paper-case1.scn" if not quick else ring_scenario(work, 10, 0.5)),
        (30, ring_scenario(work, 30, 5 if not quick else 0.3)),
        (100, ring_scenario(work, 100, 2 if not quick else 0.2)),
    ]
    lockstep = []
    for n, scn in cases:
        runs = []
        floor_variants = {"raw": [], "raw_yield": ["--yield"], "raw_yield_waitonce": ["--yield", "--wait-once"]}
        floors = {k: [] for k in floor_variants}
        for r in range(R):
            s = sil_run(args.bin, scn, work / f"lockstep-n{n}-{r}")
            assert s["status"] == "ok" and s["steps_done"] == s["steps"], s
            runs.append(s)
            for k, opt in floor_variants.items():
                floors[k].append(pattern(args.bin, "raw", n, s["steps"], 3, *opt)["us_per_step"])
        us = med([s["us_per_step"] for s in runs])
        floor_medians = {k: med(v) for k, v in floors.items()}
        floor_best = min(floor_medians, key=floor_medians.get)
        fl = floor_medians[floor_best]  # the fastest raw variant is the floor
        lockstep.append({
            "n": n, "scenario": runs[0]["scenario"], "steps": runs[0]["steps"], "repeats": R,
            "median_us_per_step": us, "median_rtf": med([s["rtf"] for s in runs]),
            "us_per_agent_step": us / n,
            "runs_us_per_step": [s["us_per_step"] for s in runs],
            "retransmits": [s["retransmits"] for s in runs],
            "floor_median_us_per_step": fl,
            "floor_variant": floor_best,
            "floor_medians_us_per_step": floor_medians,
            "floor_runs_us_per_step": floors,
            "ratio_to_floor": us / fl,
        })
        print(f"lockstep n={n:4d}: {us:8.1f} us/step  rtf {lockstep[-1]['median_rtf']:.2f}  "
              f"floor {fl:8.1f} us/step ({floor_best}; "
              + ", ".join(f"{k} {v:.0f}" for k, v in floor_medians.items()) + f")  ratio {us / fl:.2f}", flush=True)

    naive = []
    for n, steps in ((10, 5000 if not quick else 500), (30, 1000 if not quick else 100)):
        row = {"n": n, "steps": steps}
        for phases in (3, 2):
            xs = [pattern(args.bin, "lcm-single", n, steps, phases)["us_per_step"] for _ in range(R)]
            row[f"phases{phases}_median_us_per_step"] = med(xs)
            row[f"phases{phases}_runs"] = xs
        naive.append(row)
        print(f"naive single-group LCM n={n}: 3-phase {row['phases3_median_us_per_step']:.1f} us/step, "
              f"2-phase {row['phases2_median_us_per_step']:.1f} us/step", flush=True)
    inbox = []
    for n, steps in ((10, 5000 if not quick else 500),):
        xs = [pattern(args.bin, "lcm-inbox", n, steps, 3)["us_per_step"] for _ in range(R)]
        inbox.append({"n": n, "steps": steps, "median_us_per_step": med(xs), "runs": xs})
        print(f"liblcm inboxes n={n}: {med(xs):.1f} us/step", flush=True)

    # real-time runs: the two policies alternate (normal priority explicitly,
    # then dat-sil's default, SCHED_FIFO 10 where permitted), so that both see
    # the same load; --rt-repeat of each (their misses come from whole-machine
    # stalls, so they scatter more than the lockstep figures)
    RT = args.rt_repeat if not quick else 1
    TF = min(RT, 3)  # timer-floor runs of each policy, interleaved with the first TF rounds
    rt_runs = {"normal": [], "default": []}
    tf_runs = {"normal": [], "default": []}
    for r in range(RT):
        for key, extra in (("normal", ("--rt-priority", "0")), ("default", ())):
            s = sil_run(args.bin, cases[0][1], work / f"realtime-{key}-{r}", "--realtime", *extra)
            assert s["status"] == "ok", s
            rt_runs[key].append(s)
            if r < TF:
                # dat-sil's default priority is 10 (launcher.c); 0 is normal priority
                tf = json.loads(sh([args.bin / "dat-bench-timer", "--n", 11, "--duration", 20 if not quick else 2,
                                    "--rt-priority", 0 if key == "normal" else 10]).stdout)
                tf_runs[key].append(tf)

    def realtime(key, *extra):
        runs = rt_runs[key]
        rt = {
            "scenario": runs[0]["scenario"], "n": runs[0]["n"], "repeats": len(runs),
            "options": ["--realtime", *extra],
            "policy": sorted({s["realtime"].get("policy", "?") for s in runs}),
            "memory_locked": sorted({s["realtime"].get("memory_locked", False) for s in runs}),
            "median_missed_rate": med([s["realtime"]["missed_rate"] for s in runs]),
            "median_plant_missed": med([s["realtime"]["plant_missed"] for s in runs]),
            "median_agent_jitter_p50_us": med([med([a["jitter_us"]["p50"] for a in s["realtime"]["agents"] if a])
                                               for s in runs]),
            "median_agent_jitter_p99_us": med([med([a["jitter_us"]["p99"] for a in s["realtime"]["agents"] if a])
                                               for s in runs]),
            "median_worst_jitter_max_us": med([s["realtime"]["worst_jitter_max_us"] for s in runs]),
            "median_max_pos_err": med([s["max_pos_err"] for s in runs]),
            "median_max_vel_err": med([s["max_vel_err"] for s in runs]),
            "median_max_sum_drift": med([s["max_sum_drift"] for s in runs]),
            "median_sum_u_minus_sum_ar_rms": med([s["realtime"]["sum_u_minus_sum_ar"]["rms"] for s in runs]),
            # the agents' missed periods by stretch length, summed over agents, median over runs
            "median_missed_by_stretch": {k: med([s["realtime"]["missed_by_stretch"][k] for s in runs])
                                         for k in runs[0]["realtime"]["missed_by_stretch"]},
            "runs": [{k: s[k] for k in ("max_pos_err", "max_vel_err", "max_sum_drift", "dat_achieved")} |
                     {"missed_rate": s["realtime"]["missed_rate"], "late_commands": s["realtime"]["late_commands"],
                      "plant_missed": s["realtime"]["plant_missed"],
                      "sum_u_minus_sum_ar": s["realtime"]["sum_u_minus_sum_ar"],
                      "worst_jitter_p99_us": s["realtime"]["worst_jitter_p99_us"],
                      "worst_jitter_max_us": s["realtime"]["worst_jitter_max_us"]} for s in runs],
        }
        print(f"real-time n=10 {' '.join(['--realtime', *extra])} ({', '.join(rt['policy'])}): missed {100 * rt['median_missed_rate']:.3f} %  "
              f"jitter p50 {rt['median_agent_jitter_p50_us']:.1f} us  p99 {rt['median_agent_jitter_p99_us']:.1f} us  "
              f"max {rt['median_worst_jitter_max_us']:.0f} us  max_pos_err {rt['median_max_pos_err']:.3g}  "
              f"max|sum x - sum r| {rt['median_max_sum_drift']:.3g}; missed periods by stretch length "
              f"{', '.join(f'{k}: {v:g}' for k, v in rt['median_missed_by_stretch'].items())}", flush=True)
        return rt

    # normal priority explicitly, then dat-sil's default (SCHED_FIFO 10 where permitted)
    rt = realtime("normal", "--rt-priority", "0")
    rt_prio = realtime("default")

    def timer_floor(key):
        runs = tf_runs[key]
        bins = {g: med([x["missed_by_stretch"][g] for x in runs]) for g in runs[0]["missed_by_stretch"]}
        tf = {"what": "dat-bench-timer --n 11: idle 1 kHz timerfd tasks, no work, no messages",
              "policy": sorted({x["policy"] for x in runs}), "repeats": len(runs),
              "median_missed_rate": med([x["missed_rate"] for x in runs]),
              "median_missed_by_stretch": bins, "runs": runs}
        print(f"real-time floor ({', '.join(tf['policy'])}): 11 idle 1 kHz tasks miss "
              f"{100 * tf['median_missed_rate']:.3f} % (median of {len(runs)}; missed periods by stretch length "
              f"{', '.join(f'{g}: {v:g}' for g, v in bins.items())})", flush=True)
        return tf

    rt_floor = {"normal": timer_floor("normal"), "default": timer_floor("default")}

    l10 = lockstep[0]
    l100 = lockstep[2]
    nv10 = naive[0]
    checks = {
        "n10_rtf_ge_4": l10["median_rtf"] >= 4,
        "n10_le_2x_floor": l10["ratio_to_floor"] <= 2,
        "n10_ge_3x_faster_than_naive_same_pattern": nv10["phases3_median_us_per_step"] / l10["median_us_per_step"] >= 3,
        "n10_ge_3x_faster_than_naive_two_phase": nv10["phases2_median_us_per_step"] / l10["median_us_per_step"] >= 3,
        "n100_rtf_ge_0.5": l100["median_rtf"] >= 0.5,
        "n100_le_2x_floor": l100["ratio_to_floor"] <= 2,
        "n100_per_agent_le_1.5x_n10": l100["us_per_agent_step"] <= 1.5 * l10["us_per_agent_step"],
        "realtime_missed_le_0.5pct": rt["median_missed_rate"] <= 0.005,
        "realtime_rt_priority_missed_le_0.5pct": rt_prio["median_missed_rate"] <= 0.005,
    }
    result = {
        "command": "make bench-sil" + (" (quick)" if quick else ""),
        "machine": {"nproc": os.cpu_count(), "platform": platform.platform(),
                    "loadavg_at_start": os.getloadavg()},
        "transport": "dtp: per-process inbox ports on 239.255.76.67 (ttl 0), LCM udpm wire format, "
                     "send/recv in the calling thread (docs/transport.md)",
        "lockstep": lockstep,
        "naive_single_group_lcm": naive,
        "liblcm_inboxes": inbox,
        "realtime": rt,
        "realtime_rt_priority": rt_prio,
        "realtime_floor": rt_floor,
        "speedup_vs_naive_n10": {"same_pattern": nv10["phases3_median_us_per_step"] / l10["median_us_per_step"],
                                 "two_phase": nv10["phases2_median_us_per_step"] / l10["median_us_per_step"]},
        "speedup_vs_naive_n30": {"same_pattern": naive[1]["phases3_median_us_per_step"] / lockstep[1]["median_us_per_step"],
                                 "two_phase": naive[1]["phases2_median_us_per_step"] / lockstep[1]["median_us_per_step"]},
        "per_agent_cost_ratio_n100_n10": l100["us_per_agent_step"] / l10["us_per_agent_step"],
        "acceptance": checks,
        "failed_runs_repeated": FAILURES,
        "bench_wall_s": time.time() - t_start,
    }
    (out / "sil.json").write_text(json.dumps(result, indent=1) + "\n")
    print(f"speedup vs naive (n=10): {result['speedup_vs_naive_n10']['same_pattern']:.2f}x same pattern, "
          f"{result['speedup_vs_naive_n10']['two_phase']:.2f}x two-phase; per-agent cost n=100/n=10: "
          f"{result['per_agent_cost_ratio_n100_n10']:.2f}")
    for k, v in checks.items():
        print(f"  {'met    ' if v else 'NOT met'}  {k}")
    print(f"wrote {out / 'sil.json'} ({result['bench_wall_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
