# make bench: benchmarks (not tests).  bench-sil runs paper case 1 through the
# lockstep SIL REPEAT times and reports the median us/step and real-time factor.
.PHONY: bench-sil
BENCH_TARGETS += bench-sil
REPEAT ?= 3

bench-sil: build $(VENV_STAMP)
	@mkdir -p $(BUILD)/bench
	@for r in $$(seq 1 $(REPEAT)); do \
	    $(B)/dat-sil sil/scenarios/paper-case1.scn --out $(BUILD)/bench/sil-case1-$$r --progress 0 2>/dev/null || exit 1; \
	done
	@$(PY) -c 'import json,statistics,sys; \
	s=[json.load(open(f"$(BUILD)/bench/sil-case1-{r}/summary.json")) for r in range(1,$(REPEAT)+1)]; \
	us=statistics.median(x["us_per_step"] for x in s); rtf=statistics.median(x["rtf"] for x in s); \
	out={"scenario":"paper-case1","n":10,"mode":"lockstep","repeats":$(REPEAT),"median_us_per_step":us,"median_rtf":rtf, \
	"runs_us_per_step":[x["us_per_step"] for x in s]}; \
	json.dump(out,open("$(BUILD)/bench/sil.json","w"),indent=1); \
	print(f"lockstep SIL, paper-case1 (n=10, 1 ms): median {us:.0f} us/step, rtf {rtf:.2f} over {len(s)} runs")'
