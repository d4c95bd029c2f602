# mk/batch.mk - the in-process batch mode (docs/batch.md).
#
#   make batch [SCENARIO=name] [ARITH=...]   run a scenario with dat-batch into
#                                            build/batch/<name>[-arith], export, plot
#   make test-batch                          batch == lockstep SIL, byte for byte
#   make bench-batch [BATCH_REPEAT=5]        build/bench/batch.json and a table

BATCH_SRC := sil/batch_main.c sil/batch_log.c sil/plant.c firmware/port/posix/dat_port_posix.c \
             $(SIL_COMMON_SRC) $(CORE_SRC)

$(B)/dat-batch: $(call OBJ,$(BATCH_SRC)) $(LCM_OBJ)
	$(CC) $(LDFLAGS_HOST) $^ $(LDLIBS_HOST) -o $@

build: $(B)/dat-batch

# ---------------------------------------------------------------- make batch
BATCH_OUT := $(BUILD)/batch/$(SCENARIO_NAME)$(if $(filter-out double,$(ARITH)),-$(ARITH))
BATCH_ARGS ?=

.PHONY: batch
batch: deps $(B)/dat-batch $(B)/dat-scenario $(LCM_STAMP_PY) $(VENV_STAMP)
	@$(B)/dat-scenario --check $(SCENARIO_FILE)
	$(B)/dat-batch $(SCENARIO_FILE) --out $(BATCH_OUT) $(BATCH_ARGS)
	$(TOOLS_ENV) $(VENV)/bin/dat-export $(BATCH_OUT)/log.lcm -o $(BATCH_OUT)/trajectory.csv
	$(TOOLS_ENV) $(VENV)/bin/dat-plot $(BATCH_OUT)
	@$(TOOLS_ENV) $(VENV)/bin/dat-summary $(BATCH_OUT)/summary.json

# ---------------------------------------------------------------- test
# The lockstep runs (dat-sil) come from $(B) too; ARITH=fixed is built and
# compared as well (build/host-fixed).
.PHONY: test-batch
TEST_TARGETS += test-batch
test-batch: build $(VENV_STAMP) $(LCM_STAMP_PY)
	@$(MAKE) --no-print-directory ARITH=fixed SAN=$(SAN) build
	DAT_TEST_BATCH=1 DAT_BIN=$(TOP)/$(B) DAT_BIN_FIXED=$(TOP)/$(BUILD)/host-fixed$(if $(filter 1,$(SAN)),-san) \
	    PYTHONPATH=$(TOP)/$(GEN_PY) $(PY) -m pytest -q -p no:cacheprovider tests/integration/test_batch.py; \
	rc=$$?; if [ $$rc -eq 5 ]; then echo "test-batch: no tests ran"; exit 1; fi; exit $$rc

# ---------------------------------------------------------------- bench
.PHONY: bench-batch
BENCH_TARGETS += bench-batch
BATCH_REPEAT ?= 5
bench-batch: build $(VENV_STAMP)
	@$(MAKE) --no-print-directory ARITH=float build/host-float/dat-batch
	@$(MAKE) --no-print-directory ARITH=fixed build/host-fixed/dat-batch
	@$(PY) tools/experiments/bench_batch.py --bin-dir $(B) --repeat $(BATCH_REPEAT) --out $(BUILD)/bench
