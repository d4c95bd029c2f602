# mk/batch.mk - the in-process batch mode (docs/batch.md).
#
#   make batch [SCENARIO=name] [ARITH=...]   run a scenario with dat-batch into
#                                            build/batch/<name>[-arith], export, plot
#   make test-batch                          batch == lockstep SIL, byte for byte
#   make bench-batch [BATCH_REPEAT=15]       build/bench/batch.json and a table

BATCH_SRC := sil/batch_main.c sil/agent_config.c sil/batch_log.c sil/eventlog_write.c sil/truth_encode.c firmware/port/posix/dat_port_posix.c \
             $(SIL_COMMON_SRC) $(CORE_SRC)

$(B)/dat-batch: $(call OBJ,$(BATCH_SRC)) $(LCM_OBJ)
	$(CC) $(LDFLAGS_HOST) $^ $(LDLIBS_HOST) -o $@

build: $(B)/dat-batch

# ---------------------------------------------------------------- make batch
BATCH_OUT := $(BUILD)/batch/$(SCENARIO_NAME)$(if $(filter-out double,$(ARITH)),-$(ARITH))
BATCH_ARGS ?=

.PHONY: batch batch-run
batch: deps  # then a second make, as make sil (Makefile)
	@$(MAKE) --no-print-directory batch-run
batch-run: $(B)/dat-batch $(B)/dat-scenario $(LCM_STAMP_PY) $(VENV_STAMP)
	$(CHECK_SCENARIO)
	$(RUN_GAINS)
	$(call RUN_AND_REPORT,$(B)/dat-batch $(call sq,$(SCENARIO_FILE)) --out $(call sq,$(BATCH_OUT)) $(BATCH_ARGS),$(BATCH_OUT))

# ---------------------------------------------------------------- test
# The lockstep runs (dat-sil) come from $(B) too; ARITH=float and fixed are
# built and compared as well (build/host-float, build/host-fixed).
.PHONY: test-batch
TEST_TARGETS += test-batch
test-batch: build $(VENV_STAMP) $(LCM_STAMP_PY)
	@$(MAKE) --no-print-directory ARITH=float SAN=$(SAN) build
	@$(MAKE) --no-print-directory ARITH=fixed SAN=$(SAN) build
	DAT_TEST_BATCH=1 DAT_BIN=$(call sq,$(TOP)/$(B)) DAT_BIN_FIXED=$(call sq,$(TOP)/$(BUILD)/host-fixed$(if $(filter 1,$(SAN)),-san)) \
	    DAT_BIN_FLOAT=$(call sq,$(TOP)/$(BUILD)/host-float$(if $(filter 1,$(SAN)),-san)) \
	    PYTHONPATH=$(call sq,$(TOP)/$(GEN_PY)) $(PY) -m pytest -q -p no:cacheprovider tests/integration/test_batch.py; \
	rc=$$?; if [ $$rc -eq 5 ]; then echo "test-batch: no tests ran"; exit 1; fi; exit $$rc

# ---------------------------------------------------------------- bench
# bench-batch: real-time factor of dat-batch (median over BATCH_REPEAT runs)
# at n = 10 (paper case 1, 20 s), n = 100 (ring, 20 s) and n = 1000 (ring,
# 5 s), each with the full log (TRUTH every 10 steps, as the SIL) and with
# --no-log; the ring scenarios are paper case 1 with n, name and duration
# changed, generated into build/bench/.  Then the host core step cost
# (dat-batch --core-bench: dat_filter_output + dat_step per agent-step,
# median of 31 samples) in double, float and fixed.  Writes
# build/bench/batch.json and prints a table.
.PHONY: bench-batch
BENCH_TARGETS += bench-batch
BATCH_REPEAT ?= 15
bench-batch: build $(VENV_STAMP)
	@$(MAKE) --no-print-directory ARITH=float $(BUILD)/host-float/dat-batch
	@$(MAKE) --no-print-directory ARITH=fixed $(BUILD)/host-fixed/dat-batch
	@mkdir -p $(BUILD)/bench
	@$(PY) -c "$$BATCH_BENCH_PY" $(B) $(BUILD) $(BATCH_REPEAT)

define BATCH_BENCH_PY
import json, os, platform, re, statistics, subprocess, sys, time
from pathlib import Path
bindir, build, repeat = Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3])
bench = build / "bench"
case1 = Path("sil/scenarios/paper-case1.scn")

def ring(n, duration):
    text = case1.read_text()
    for k, v in (("name", f"batch-ring{n}"), ("n", str(n)), ("graph", "ring"), ("duration", str(duration))):
        text = re.sub(rf"^{k}\s*=.*$$", f"{k} = {v}", text, flags=re.M)
    path = bench / f"batch-ring{n}.scn"
    path.write_text(text)
    return path

def load():
    return os.getloadavg()[0]

cases = [("paper-case1", 10, 20, case1), ("ring", 100, 20, ring(100, 20)), ("ring", 1000, 5, ring(1000, 5))]
modes = [("log", []), ("nolog", ["--no-log"])]
results, load0 = [], load()
# Rounds: each runs every case in both log modes once, so that a case's
# repeats are spread over the whole benchmark (this guest has slow episodes
# seconds long: repeats run back to back, 10 ms apart at n = 10, would all
# fall into one) and the two modes alternate (both meet the episodes alike).
# Every run starts after a sync().
by_case = {(n, mode): [] for _, n, _, _ in cases for mode, _ in modes}
for r in range(repeat):
    for name, n, duration, scn in cases:
        for mode, extra in modes:
            out = bench / f"batch-run-n{n}-{mode}"
            # no run pays for the writeback of an earlier run's log (72 MB at
            # n = 1000), nor for freeing it (dat-batch would truncate it: 2-3 %
            # at n = 10 in paired runs, the root file system being mounted with
            # discard here); its own log is in the file (page cache) when it stops
            (out / "log.lcm").unlink(missing_ok=True)
            os.sync()
            res = subprocess.run([str(bindir / "dat-batch"), str(scn), "--out", str(out), *extra],
                                 capture_output=True, text=True, timeout=600)
            if res.returncode != 0:
                sys.exit(f"bench-batch: dat-batch {scn} failed:\n{res.stderr}")
            s = json.load(open(out / "summary.json"))
            if s["status"] != "ok":
                sys.exit(f"bench-batch: {scn}: status {s['status']}")
            by_case[(n, mode)].append(s)
for name, n, duration, scn in cases:
    for mode, extra in modes:
        out = bench / f"batch-run-n{n}-{mode}"
        runs = by_case[(n, mode)]
        if mode == "log":
            log_mb = (out / "log.lcm").stat().st_size / 1e6
        else:
            log_mb = 0.0
        rtf = [x["rtf"] for x in runs]
        us = [x["us_per_step"] for x in runs]
        results.append({"scenario": name if n == 10 else f"batch-ring{n}", "n": n, "graph": "ring", "dt": 0.001,
                        "duration_s": duration, "mode": mode, "truth_every": 10 if mode == "log" else 0,
                        "log_mb": round(log_mb, 1), "repeats": repeat,
                        "median_rtf": statistics.median(rtf), "median_us_per_step": statistics.median(us),
                        "median_rtf_cpu": statistics.median(x["rtf_cpu"] for x in runs),
                        "min_rtf": min(rtf), "max_rtf": max(rtf),
                        "ns_per_agent_step": 1000 * statistics.median(us) / n, "runs_rtf": rtf})

core = []
for arith in ("double", "float", "fixed"):
    b = bindir if arith == "double" else build / f"host-{arith}"
    res = subprocess.run([str(b / "dat-batch"), str(case1), "--core-bench", "--repeat", "31"],
                         capture_output=True, text=True, timeout=600)
    if res.returncode != 0:
        sys.exit(f"bench-batch: --core-bench ({arith}) failed:\n{res.stderr}")
    core.append(json.loads(res.stdout))

def cpu():
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()

def find(n, mode):
    return next(r for r in results if r["n"] == n and r["mode"] == mode)

targets = [{"what": "n=10 paper case 1 rtf >= 2000", "mode": m, "measured": find(10, m)["median_rtf"],
            "met": find(10, m)["median_rtf"] >= 2000} for m in ("log", "nolog")]
targets += [{"what": "n=1000 rtf >= 20", "mode": m, "measured": find(1000, m)["median_rtf"],
             "met": find(1000, m)["median_rtf"] >= 20} for m in ("log", "nolog")]
doc = {"command": "make bench-batch BATCH_REPEAT=%d" % repeat, "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
       "machine": {"cpu": cpu(), "nproc": os.cpu_count(), "kernel": platform.release(),
                   "loadavg_1min_before": load0, "loadavg_1min_after": load()},
       "batch": results, "core_step": core, "targets": targets}
json.dump(doc, open(bench / "batch.json", "w"), indent=1)
print(f"in-process batch (dat-batch), medians over {repeat} runs; load {load0:.1f} -> {load():.1f} on {os.cpu_count()} cores")
print(f"{'scenario':<18}{'n':>6}{'sim s':>7}  {'log':<22}{'us/step':>10}{'ns/agent-step':>15}{'rtf':>10}"
      f"{'rtf (cpu)':>11}{'rtf min..max':>18}")
for r in results:
    logdesc = f"TRUTH/10 ({r['log_mb']:.0f} MB)" if r["mode"] == "log" else "none (--no-log)"
    print(f"{r['scenario']:<18}{r['n']:>6}{r['duration_s']:>7}  {logdesc:<22}{r['median_us_per_step']:>10.1f}"
          f"{r['ns_per_agent_step']:>15.1f}{r['median_rtf']:>10.1f}{r['median_rtf_cpu']:>11.1f}"
          f"{r['min_rtf']:>10.1f}..{r['max_rtf']:<.1f}")
print("host core step (dat_filter_output + dat_step, paper case 1 replay), median of 31:")
for c in core:
    print(f"  {c['arith']:<7} {c['ns_per_agent_step']:7.1f} ns/agent-step (min {c['ns_min']:.1f}, max {c['ns_max']:.1f}); "
          f"with dat_filter_output_keep {c['ns_per_agent_step_keep']:.1f}")
for t in targets:
    print(f"target {t['what']} [{t['mode']}]: {t['measured']:.1f} -> {'met' if t['met'] else 'NOT met'}")
print(f"wrote {bench / 'batch.json'}")
endef
export BATCH_BENCH_PY
