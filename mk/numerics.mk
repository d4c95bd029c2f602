# mk/numerics.mk - numerics of the firmware core over whole scenarios (issue 3).
#
#   make numerics-build             build/numerics[-san]/<arith>/dat-numerics, arith = double float fixed
#   make test-numerics              both paper scenarios, full duration, every arithmetic: the
#                                   maxima of every stored quantity against the documented ranges
#                                   (docs/fixed-point.md, JSON block and ranges table), the fixed
#                                   build's formats against the document's, 0 saturations in fixed
#                                   point; then test_check_ranges.py (altered documents are refused)
#   make numerics-bl-sweep          the boundary-layer eps sweep of docs/boundary-layer.md
#                                   (case 1, every arithmetic) -> build/numerics/bl-sweep.txt
#   make test-numerics-bl           the boundary-layer acceptance (issue 3, 4): paper-case1-bl.scn
#                                   against paper-case1.scn in every arithmetic, max_vel_err >= 10x
#                                   lower and max_pos_err <= 1e-3 (not met, so not in `make test`)
#   make numerics-bl-dt             that ratio against the control period dt (case 1 in N periods,
#                                   every arithmetic) -> build/numerics/bl-dt.txt
#
# tests/numerics/dat_numerics.c runs a scenario in-process (the plant of sil/plant.c, the real
# core, the lockstep SIL's step order) and prints JSON; tests/numerics/check_ranges.py and
# tests/numerics/bl.py compare.  See docs/fixed-point.md and docs/boundary-layer.md.

# SAN=1 (like the rest of `make test SAN=1`): the harness and the core under ASan+UBSan.
NUM_DIR    := $(BUILD)/numerics$(if $(filter 1,$(SAN)),-san)
NUM_ARITHS := double float fixed
NUM_SRC    := tests/numerics/dat_numerics.c sil/plant.c sil/scenario.c sil/expr.c $(CORE_SRC)
NUM_DEPS   := $(NUM_SRC) $(wildcard firmware/core/include/dat/*.h) sil/plant.h sil/scenario.h sil/expr.h
NUM_PY     := $(if $(wildcard $(PY)),$(PY),python3)
NUM_SCNS   := paper-case1 paper-case2

define NUM_RULE
$(NUM_DIR)/$(1)/dat-numerics: $(NUM_DEPS)
	@mkdir -p $$(@D)
	$(CC) $(CSTD) $(WARN) -O2 -g -ffp-contract=off $(SANFLAGS) -DDAT_ARITH_$(shell echo $(1) | tr a-z A-Z) \
	    -Ifirmware/core/include -Isil $(NUM_SRC) -lm -o $$@
endef
$(foreach a,$(NUM_ARITHS),$(eval $(call NUM_RULE,$(a))))

NUM_BINS := $(foreach a,$(NUM_ARITHS),$(NUM_DIR)/$(a)/dat-numerics)

.PHONY: numerics-build test-numerics numerics-bl-sweep test-numerics-bl numerics-bl-dt
numerics-build: $(NUM_BINS)

test-numerics: $(NUM_BINS)
	@set -e; for a in $(NUM_ARITHS); do for s in $(NUM_SCNS); do \
	    $(NUM_DIR)/$$a/dat-numerics sil/scenarios/$$s.scn --json $(NUM_DIR)/$$s-$$a.json; done; done
	$(NUM_PY) tests/numerics/check_ranges.py docs/fixed-point.md \
	    $(foreach a,$(NUM_ARITHS),$(foreach s,$(NUM_SCNS),$(NUM_DIR)/$(s)-$(a).json))
	$(NUM_PY) tests/numerics/test_check_ranges.py docs/fixed-point.md \
	    $(foreach a,$(NUM_ARITHS),$(foreach s,$(NUM_SCNS),$(NUM_DIR)/$(s)-$(a).json))

TEST_TARGETS += test-numerics

# dat-filter-variants: Algorithm 1 in double written out on its own, with the filter explicit (the
# core's forward Euler) or semi-implicit (a variant of our own); docs/boundary-layer.md.
NUM_VAR_BIN := $(NUM_DIR)/variants/dat-filter-variants
NUM_VAR_SRC := tests/numerics/dat_filter_variants.c sil/plant.c sil/scenario.c sil/expr.c
NUM_VAR_EPS ?= 0,0.001,0.005,0.01,0.02,0.05,0.052,0.07,0.1,0.2
$(NUM_VAR_BIN): $(NUM_VAR_SRC) sil/plant.h sil/scenario.h sil/expr.h
	@mkdir -p $(@D)
	$(CC) $(CSTD) $(WARN) -O2 -g -ffp-contract=off $(SANFLAGS) -Isil $(NUM_VAR_SRC) -lm -o $@

.PHONY: numerics-filter-variants test-numerics-variants
numerics-filter-variants: $(NUM_VAR_BIN) $(NUM_DIR)/double/dat-numerics
	$(NUM_PY) tests/numerics/bl.py variants $(NUM_DIR) $(NUM_VAR_BIN) sil/scenarios/paper-case1.scn $(NUM_VAR_EPS) \
	    | tee $(NUM_DIR)/filter-variants.txt

# The experiment's explicit filter must stay the core's Algorithm 1 (same figures, every bit).
test-numerics-variants: $(NUM_VAR_BIN) $(NUM_DIR)/double/dat-numerics
	$(NUM_PY) tests/numerics/bl.py variants $(NUM_DIR) $(NUM_VAR_BIN) sil/scenarios/paper-case1.scn 0.05,0.07 --check-only
TEST_TARGETS += test-numerics-variants

NUM_BL_EPS ?= 0,0.02,0.04,0.048,0.05,0.052,0.055,0.06,0.07,0.08,0.1,0.15,0.2,0.5,1,2

numerics-bl-sweep: $(NUM_BINS)
	$(NUM_PY) tests/numerics/bl.py sweep $(NUM_DIR) sil/scenarios/paper-case1.scn $(NUM_BL_EPS) | tee $(NUM_DIR)/bl-sweep.txt

# The acceptance check itself; not in TEST_TARGETS while it is not met (see docs/boundary-layer.md).
test-numerics-bl: $(NUM_BINS)
	$(NUM_PY) tests/numerics/bl.py check $(NUM_DIR) sil/scenarios/paper-case1.scn sil/scenarios/paper-case1-bl.scn

# The ratio of acceptance 4 against the control period (docs/boundary-layer.md, "The ratio against dt"):
# case 1's 20 s in N periods, dt = 20 s / N.
NUM_BL_PERIODS ?= 80000,40000,25000,22222,20000,19000,18000,17500,17000,16500,16000
numerics-bl-dt: $(NUM_BINS) $(B)/dat-scenario $(VENV_STAMP)
	$(PY) tests/numerics/bl.py dt $(NUM_DIR) $(B)/dat-scenario sil/scenarios/paper-case1.scn $(NUM_BL_PERIODS) \
	    | tee $(NUM_DIR)/bl-dt.txt

# --periods N with case 1's own N (20 s / 20000 = the dt that "0.001" parses to) must be the run
# itself, every figure to the last bit, in every arithmetic; N = 40000 must run 40000 steps of
# 0.5 ms (other figures); a count that is not whole is refused.
.PHONY: test-numerics-periods
test-numerics-periods: $(NUM_BINS)
	@set -e; for a in $(NUM_ARITHS); do \
	    $(NUM_DIR)/$$a/dat-numerics sil/scenarios/paper-case1.scn --json $(NUM_DIR)/periods-own-$$a.json; \
	    $(NUM_DIR)/$$a/dat-numerics sil/scenarios/paper-case1.scn --periods 20000 --json $(NUM_DIR)/periods-20000-$$a.json; \
	    cmp $(NUM_DIR)/periods-own-$$a.json $(NUM_DIR)/periods-20000-$$a.json \
	        || { echo "test-numerics-periods: $$a: --periods 20000 differs from the scenario's own dt"; exit 1; }; \
	    $(NUM_DIR)/$$a/dat-numerics sil/scenarios/paper-case1.scn --periods 40000 --json $(NUM_DIR)/periods-40000-$$a.json; \
	    $(NUM_PY) -c 'import json, sys; o, h = (json.load(open(f)) for f in sys.argv[1:3]); \
	        sys.exit(0 if (h["dt"], h["steps"]) == (0.0005, 40000) and h["max_vel_err"] != o["max_vel_err"] \
	                 else "test-numerics-periods: --periods 40000 gave dt %s, %s steps" % (h["dt"], h["steps"]))' \
	        $(NUM_DIR)/periods-own-$$a.json $(NUM_DIR)/periods-40000-$$a.json || exit 1; \
	    for bad in 0 1.5 -3 x; do \
	        if $(NUM_DIR)/$$a/dat-numerics sil/scenarios/paper-case1.scn --periods $$bad > /dev/null 2>&1; then \
	            echo "test-numerics-periods: $$a: --periods $$bad was accepted"; exit 1; fi; \
	    done; \
	done; echo "test-numerics-periods: --periods 20000 = case 1 bit for bit, 40000 = 0.5 ms ($(NUM_ARITHS)); bad counts refused"
TEST_TARGETS += test-numerics-periods
