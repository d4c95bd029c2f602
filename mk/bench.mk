# dat-bench-pattern: the lockstep message pattern alone (raw-UDP floor, naive
# single-group LCM, LCM inboxes), see sil/bench/pattern.c.
$(B)/dat-bench-pattern: $(call OBJ,sil/bench/pattern.c sil/transport.c)
	$(CC) $(LDFLAGS_HOST) $^ $(LDLIBS_HOST) -o $@
build: $(B)/dat-bench-pattern
# dat-bench-timer: real-time mode's floor (idle 1 kHz timerfd tasks), see sil/bench/timer_floor.c.
$(B)/dat-bench-timer: $(call OBJ,sil/bench/timer_floor.c sil/transport.c)
	$(CC) $(LDFLAGS_HOST) $^ $(LDLIBS_HOST) -o $@
build: $(B)/dat-bench-timer

# make bench: benchmarks (not tests).  bench-sil runs paper case 1 through the
# lockstep SIL REPEAT times and reports the median us/step and real-time factor.
.PHONY: bench-sil bench-sil-quick
BENCH_TARGETS += bench-sil
REPEAT ?= 3

# Lockstep at n = 10/30/100 with the raw-UDP floor, the naive single-group LCM
# baseline, liblcm inboxes and real-time mode; medians over REPEAT runs.
bench-sil: build $(VENV_STAMP)
	@mkdir -p $(BUILD)/bench
	$(PY) sil/bench/bench_sil.py --bin $(B) --out $(BUILD)/bench --repeat $(REPEAT)

# the same, with short runs (checks that the benchmark itself works)
bench-sil-quick: build $(VENV_STAMP)
	@mkdir -p $(BUILD)/bench-quick
	$(PY) sil/bench/bench_sil.py --bin $(B) --out $(BUILD)/bench-quick --repeat 1 --quick
