#!/usr/bin/env python3
"""Runs the libFuzzer targets of tests/fuzz one after another (mk/fuzz.mk).

    run_fuzz.py --bin-dir B --seeds S --corpus C --seconds N --out O [targets...]
        each target: replay its seeds, then fuzz for N seconds; logs in O/log/,
        artifacts (crash-*, leak-*, timeout-*, oom-*) in O/artifacts/<target>/,
        the figures in O/fuzz.json.  Exit 1 if any target crashed or reported.
    run_fuzz.py --table O/fuzz.json
        prints the figures of a run as a markdown table (docs/fuzzing.md).
    run_fuzz.py --bin-dir B --repro R --out O
        runs every file of R/<target>/ through B/fuzz_<target>-raw (the receivers
        without dat_lcm_guard.h) and B/fuzz_<target>; prints what each triggers.
"""
import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time

STATUS_RE = re.compile(r"^#(\d+)\s+(INITED|NEW|REDUCE|pulse|DONE|RELOAD)\s+.*?cov: (\d+) ft: (\d+)"
                       r"(?: corp: (\d+)/(\S+))?.*?(?:exec/s: (\d+))?")
DONE_RE = re.compile(r"^Done (\d+) runs in (\d+) second")
STAT_RE = re.compile(r"^stat::(\w+):\s+(\d+)")
MODULES_RE = re.compile(r"^INFO: Loaded 1 modules\s+\((\d+) inline 8-bit counters\)")
REPORT_RE = re.compile(r"(ERROR: (AddressSanitizer|LeakSanitizer|UndefinedBehaviorSanitizer|libFuzzer)"
                       r"|runtime error:|fuzz invariant violated|SUMMARY: )")


def parse_log(text):
    r = {"executions": None, "cov": None, "ft": None, "corpus_units": None, "corpus_size": None,
         "exec_per_s": None, "seconds": None, "reports": []}
    for line in text.splitlines():
        m = STATUS_RE.match(line)
        if m:
            r["executions"] = int(m.group(1))
            r["cov"] = int(m.group(3))
            r["ft"] = int(m.group(4))
            if m.group(5):
                r["corpus_units"] = int(m.group(5))
                r["corpus_size"] = m.group(6)
            if m.group(7):
                r["exec_per_s"] = int(m.group(7))
        m = DONE_RE.match(line)
        if m:
            r["executions"] = int(m.group(1))
            r["seconds"] = int(m.group(2))
        m = MODULES_RE.match(line)
        if m:
            r["edges_instrumented"] = int(m.group(1))
        m = STAT_RE.match(line)
        if m:
            r["stat_" + m.group(1)] = int(m.group(2))
        if REPORT_RE.search(line) and len(r["reports"]) < 20:
            r["reports"].append(line.strip())
    if r.get("stat_number_of_executed_units") is not None:
        r["executions"] = r["stat_number_of_executed_units"]
    return r


def san_env():
    env = dict(os.environ)
    env.setdefault("ASAN_OPTIONS", "detect_leaks=1:abort_on_error=0:symbolize=1")
    env.setdefault("UBSAN_OPTIONS", "print_stacktrace=1:halt_on_error=1")
    return env


def run_target(args, t):
    binary = os.path.join(args.bin_dir, "fuzz_" + t)
    work = os.path.join(args.out, "work", t)
    arts = os.path.join(args.out, "artifacts", t)
    logd = os.path.join(args.out, "log")
    shutil.rmtree(work, ignore_errors=True)
    shutil.rmtree(arts, ignore_errors=True)
    os.makedirs(work)
    os.makedirs(arts)
    os.makedirs(logd, exist_ok=True)
    dirs = [work]
    for d in [os.path.join(args.seeds, t), os.path.join(args.corpus, t)] + args.extra_of(t):
        if os.path.isdir(d) and os.listdir(d):
            dirs.append(d)
    cmd = [binary, "-max_total_time=%d" % args.seconds, "-print_final_stats=1", "-timeout=10",
           "-rss_limit_mb=2048", "-artifact_prefix=" + arts + "/"]
    if args.dict_of(t):
        cmd.append("-dict=" + args.dict_of(t))
    cmd += dirs
    log_path = os.path.join(logd, t + ".log")
    t0 = time.monotonic()
    with open(log_path, "w") as log:
        log.write("$ " + " ".join(cmd) + "\n")
        log.flush()
        # libFuzzer stops by itself after max_total_time; the margin covers the seed replay
        try:
            rc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, env=san_env(),
                                timeout=args.seconds + 300).returncode
        except subprocess.TimeoutExpired:
            rc = "timeout"
    wall = time.monotonic() - t0
    with open(log_path) as f:
        r = parse_log(f.read())
    r["target"] = t
    r["returncode"] = rc
    r["wall_s"] = round(wall, 1)
    r["log"] = log_path
    r["artifacts"] = sorted(os.listdir(arts))
    r["seed_dirs"] = dirs[1:]
    r["ok"] = rc == 0 and not r["artifacts"] and not r["reports"]
    return r


def campaign(args):
    results = []
    for t in args.targets:
        if not os.access(os.path.join(args.bin_dir, "fuzz_" + t), os.X_OK):
            print("run_fuzz: no binary for target %r in %s" % (t, args.bin_dir), file=sys.stderr)
            return 2
        r = run_target(args, t)
        results.append(r)
        print("fuzz %-11s %s  executions %-10s cov %-5s ft %-6s corpus %s/%s  %ss  log %s" % (
            t, "ok  " if r["ok"] else "FAIL", r["executions"], r["cov"], r["ft"], r["corpus_units"],
            r["corpus_size"], r["seconds"], r["log"]), flush=True)
        for line in r["reports"][:5]:
            print("    " + line)
        for a in r["artifacts"]:
            print("    artifact: " + os.path.join(args.out, "artifacts", t, a))
    summary = {"seconds_per_target": args.seconds, "clang": clang_version(), "targets": results,
               "crashes": sum(len(r["artifacts"]) for r in results),
               "failed": [r["target"] for r in results if not r["ok"]]}
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "fuzz.json"), "w") as f:
        json.dump(summary, f, indent=2)
    print("fuzz: %d target(s), %d failed -> %s" % (len(results), len(summary["failed"]),
                                                    os.path.join(args.out, "fuzz.json")))
    return 1 if summary["failed"] else 0


def clang_version():
    for cc in ("clang-14", "clang"):
        try:
            return subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
        except (OSError, IndexError):
            pass
    return None


def repro(args):
    """Each reproducer against the unguarded and the guarded receiver."""
    os.makedirs(args.out, exist_ok=True)
    rows = []
    for t in sorted(os.listdir(args.repro)):
        d = os.path.join(args.repro, t)
        if not os.path.isdir(d):
            continue
        for name in sorted(os.listdir(d)):
            if name.endswith(".md"):
                continue
            f = os.path.join(d, name)
            row = {"target": t, "file": f}
            for variant in ("-raw", ""):
                b = os.path.join(args.bin_dir, "fuzz_" + t + variant)
                if not os.access(b, os.X_OK):
                    continue
                p = subprocess.run([b, "-runs=1", f], capture_output=True, text=True, env=san_env(),
                                   timeout=120)
                kinds = sorted(set(m.group(0) for m in re.finditer(
                    r"(heap-buffer-overflow|detected memory leaks|requested allocation size \S+ exceeds"
                    r"|allocation-size-too-big|SEGV|runtime error|fuzz invariant violated)", p.stdout + p.stderr)))
                row["raw" if variant else "guarded"] = {"returncode": p.returncode, "reports": kinds}
            rows.append(row)
            print("%-40s unguarded: rc %-3s %-45s guarded: rc %s %s" % (
                os.path.relpath(f), row.get("raw", {}).get("returncode", "-"),
                ", ".join(row.get("raw", {}).get("reports", [])) or "-",
                row.get("guarded", {}).get("returncode", "-"),
                ", ".join(row.get("guarded", {}).get("reports", [])) or "-"))
    with open(os.path.join(args.out, "repro.json"), "w") as f:
        json.dump(rows, f, indent=2)
    return 0


def table(path):
    """fuzz.json -> a markdown table (docs/fuzzing.md)."""
    with open(path) as f:
        d = json.load(f)
    print("| target | executions | exec/s | cov (edges of instrumented) | ft (features) | corpus | new units | peak RSS MB | crashes / reports |")
    print("|---|---:|---:|---:|---:|---|---:|---:|---|")
    for r in d["targets"]:
        if "edges_instrumented" not in r and r.get("log") and os.path.exists(r["log"]):
            with open(r["log"]) as f:
                r["edges_instrumented"] = parse_log(f.read()).get("edges_instrumented")
        secs = r.get("seconds") or d["seconds_per_target"]
        eps = round(r["executions"] / secs) if r.get("executions") and secs else None
        print("| %s | %s | %s | %s / %s | %s | %s/%s | %s | %s | %s |" % (
            r["target"], format(r["executions"], ",") if r.get("executions") else "-", eps, r["cov"],
            r.get("edges_instrumented", "?"), r["ft"],
            r["corpus_units"], r["corpus_size"], r.get("stat_new_units_added", "-"), r.get("stat_peak_rss_mb", "-"),
            "none" if r["ok"] else "%d artifacts, %s" % (len(r["artifacts"]), "; ".join(r["reports"][:2]))))
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin-dir")
    ap.add_argument("--seeds", default="")
    ap.add_argument("--corpus", default="")
    ap.add_argument("--extra", action="append", default=[], help="target=DIR: more seed files")
    ap.add_argument("--dict", action="append", default=[], help="target=FILE: libFuzzer dictionary")
    ap.add_argument("--seconds", type=int, default=10)
    ap.add_argument("--out")
    ap.add_argument("--repro")
    ap.add_argument("--table", help="print fuzz.json FILE as a markdown table")
    ap.add_argument("targets", nargs="*")
    args = ap.parse_args()
    extra = [e.split("=", 1) for e in args.extra]
    dicts = dict(e.split("=", 1) for e in args.dict)
    args.extra_of = lambda t: [d for (k, d) in extra if k == t]
    args.dict_of = lambda t: dicts.get(t)
    if args.table:
        return table(args.table)
    if not args.bin_dir or not args.out:
        ap.error("--bin-dir and --out are required")
    if args.repro:
        return repro(args)
    if not args.targets:
        ap.error("no targets")
    if args.seconds < 1:
        ap.error("--seconds must be >= 1")
    return campaign(args)


if __name__ == "__main__":
    sys.exit(main())
