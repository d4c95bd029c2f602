# DAT firmware + SIL.  The two commands that do everything on a fresh machine:
#   make sil     install what is missing, build, run the paper's case 1
#   make test    install what is missing, build, run every test
# See README.md for the rest (SCENARIO=, ARITH=, SAN=, make bench, ...).

SHELL := /bin/bash
.DEFAULT_GOAL := sil

ARITH    ?= double
SAN      ?= 0
SCENARIO ?= paper-case1
FORCE    ?= 0

TOP     := $(CURDIR)
# $(call sq,WORDS): WORDS as one single-quoted shell word, for paths a recipe's shell
# gets that may hold spaces or quotes: the checkout's ($(TOP): make itself only ever sees
# the relative paths below), SCENARIO=, SIL_OUT=, BATCH_OUT=
sq = '$(subst ','\'',$(1))'
BUILD   := build
GEN     := $(BUILD)/gen
GEN_C   := $(GEN)/c
GEN_PY  := $(GEN)/python
# dat-agent is linked statically unless AGENT_LINK=dynamic or SAN=1 (see the
# dat-agent rule below); a dynamic plain build has a directory of its own.
AGENT_LINK ?= static
ifeq ($(filter $(AGENT_LINK),static dynamic),)
$(error AGENT_LINK must be static or dynamic (got '$(AGENT_LINK)'))
endif
AGENT_STATIC := $(if $(filter 1,$(SAN)),,$(filter static,$(AGENT_LINK)))
HOST_TAG := host-$(ARITH)$(if $(filter 1,$(SAN)),-san,$(if $(AGENT_STATIC),,-dyn))
B       := $(BUILD)/$(HOST_TAG)
VENV    := .venv
# make names files in it (its stamp is a target): a path with spaces cannot be one
ifneq ($(words $(VENV)),1)
$(error VENV must be one path without spaces (got '$(VENV)'))
endif
PY      := $(VENV)/bin/python
LCM_GEN := /usr/bin/lcm-gen

ARITH_UC := $(shell echo $(ARITH) | tr a-z A-Z)
ifeq ($(filter $(ARITH),double float fixed),)
$(error ARITH must be double, float or fixed (got '$(ARITH)'))
endif

CC      ?= gcc
WARN    := -Wall -Wextra -Werror -Wshadow -Wdouble-promotion -Wstrict-prototypes -Wmissing-prototypes
CSTD    := -std=c11
# -O3: about 8 % fewer instructions per batch step than -O2 (callgrind, paper
# case 1); results are the same bits (no -ffast-math, no FMA: see below).
OPT     := -O3 -g
comma := ,
SANFLAGS := $(if $(filter 1,$(SAN)),-fsanitize=address$(comma)undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
# -ffp-contract=off: no fused multiply-add, so host and target float builds round alike.
CFLAGS_CORE := $(CSTD) $(WARN) $(OPT) -ffp-contract=off -DDAT_ARITH_$(ARITH_UC) -Ifirmware/core/include
LCM_CFLAGS := $(shell pkg-config --cflags lcm 2>/dev/null)
LCM_LIBS   := $(shell pkg-config --libs lcm 2>/dev/null)
# Host programs (port, SIL): the core flags plus POSIX and LCM.
CFLAGS_HOST := $(CFLAGS_CORE) -D_GNU_SOURCE $(SANFLAGS) -I$(GEN_C) -Isil -Ifirmware/port/posix $(LCM_CFLAGS)
LDFLAGS_HOST := $(SANFLAGS)
LDLIBS_HOST := $(LCM_LIBS) -lm

CORE_SRC := firmware/core/src/dat.c
LCM_TYPES := $(wildcard lcm_types/*.lcm)
LCM_C_SRC := $(patsubst lcm_types/%.lcm,$(GEN_C)/%.c,$(LCM_TYPES))
LCM_STAMP_C := $(GEN_C)/.stamp
LCM_STAMP_PY := $(GEN_PY)/.stamp

SIL_COMMON_SRC := sil/scenario.c sil/expr.c sil/sil_util.c sil/summary.c sil/plant.c
AGENT_SRC := firmware/port/posix/agent_main.c firmware/port/posix/dat_port_posix.c sil/sil_util.c

BINS := $(B)/dat-agent $(B)/dat-plant $(B)/dat-sil $(B)/dat-scenario

.PHONY: all build deps deps-test venv sil test bench clean lcm-gen help
all: build

help:
	@sed -n '1,3p' Makefile
	@echo "#"
	@echo "# Other targets (README.md, \"Make targets\", says more):"
	@printf '#   %-18s %s\n' \
	    'build' 'the host programs (ARITH=double|float|fixed, SAN=1)' \
	    'test-san' 'the unit, integration and paper tests under ASan+UBSan' \
	    'bench' 'the benchmarks, recorded in build/bench/bench.json (BENCHMARKS.md)' \
	    'batch' 'the single-process batch mode (SCENARIO=, BATCH_ARGS=)' \
	    'firmware' 'the Cortex-M images (TARGET=cortex-m4f|cortex-m3|cortex-m0)' \
	    'qemu-test' 'the Cortex-M replay images under QEMU' \
	    'size' 'the Cortex-M images'"'"' flash and RAM, and the link time per step' \
	    'pil' 'the production image under QEMU as agent 0 of a SIL run (TARGET=)' \
	    'pil-test' 'processor-in-the-loop runs bit-identical to the all-host run' \
	    'fuzz' 'every libFuzzer harness (FUZZ_SECONDS=)' \
	    'spy' 'lcm-spy with the project types (needs a display)' \
	    'test-<group>' 'one test group: unit, sil-unit, integration, paper, tools, ...' \
	    'clean' 'remove build/'

# ---------------------------------------------------------------- dependencies
DEPS_STAMP := $(BUILD)/.deps-sil
DEPS_TEST_STAMP := $(BUILD)/.deps-test
VENV_STAMP := $(VENV)/.requirements.sha

# a symlinked .venv is another tree's: refused every time (its stamp may look up to date)
VENV_LINK_CHECK = @[ ! -L $(VENV) ] || { echo "make: $(VENV) is a symlink (to $$(readlink $(VENV))); the project" \
    "makes its own venv there: remove the link and run make again" >&2; exit 1; }
deps: $(DEPS_STAMP) $(VENV_STAMP)
	$(VENV_LINK_CHECK)
deps-test: $(DEPS_TEST_STAMP) $(VENV_STAMP)
	$(VENV_LINK_CHECK)
venv: $(VENV_STAMP)
	$(VENV_LINK_CHECK)

$(DEPS_STAMP): scripts/install-deps.sh
	@scripts/install-deps.sh sil
	@mkdir -p $(BUILD) && touch $@

$(DEPS_TEST_STAMP): scripts/install-deps.sh
	@scripts/install-deps.sh test
	@mkdir -p $(BUILD) && touch $@ $(DEPS_STAMP)

# after the packages: python3-venv is one of them.  install-deps.sh runs every time (venv-verify):
# the stamp holds a hash of the requirements and of the venv's own path, and a copied or moved
# tree's venv (its scripts' #! lines and the editable install name the old tree) has file times
# that look up to date; when the hash matches it returns at once.  It checks (or makes) $(VENV),
# so VENV=/another/tree/.venv is that venv, checked against this tree's requirements
.PHONY: venv-verify
$(VENV_STAMP): tools/requirements.txt tools/pyproject.toml scripts/install-deps.sh venv-verify | $(DEPS_STAMP)
	@scripts/install-deps.sh venv $(call sq,$(VENV))

# ---------------------------------------------------------------- generated code
lcm-gen: $(LCM_STAMP_C) $(LCM_STAMP_PY)

$(LCM_STAMP_C): $(LCM_TYPES) | $(DEPS_STAMP)
	@mkdir -p $(GEN_C)
	$(LCM_GEN) -c --c-cpath $(GEN_C) --c-hpath $(GEN_C) $(LCM_TYPES)
	@touch $@

$(LCM_STAMP_PY): $(LCM_TYPES) | $(DEPS_STAMP)
	@mkdir -p $(GEN_PY)
	$(LCM_GEN) -p --ppath $(GEN_PY) $(LCM_TYPES)
	@touch $@

$(LCM_C_SRC): $(LCM_STAMP_C)

# The same types without _publish/_subscribe, so that they reference nothing of
# liblcm: what the static dat-agent links.
GEN_C_NOPS := $(GEN)/c-nopubsub
LCM_STAMP_C_NOPS := $(GEN_C_NOPS)/.stamp
LCM_C_SRC_NOPS := $(patsubst lcm_types/%.lcm,$(GEN_C_NOPS)/%.c,$(LCM_TYPES))

$(LCM_STAMP_C_NOPS): $(LCM_TYPES) | $(DEPS_STAMP)
	@mkdir -p $(GEN_C_NOPS)
	$(LCM_GEN) -c --c-no-pubsub --c-cpath $(GEN_C_NOPS) --c-hpath $(GEN_C_NOPS) $(LCM_TYPES)
	@touch $@

$(LCM_C_SRC_NOPS): $(LCM_STAMP_C_NOPS)

# ---------------------------------------------------------------- host build
build: $(BINS) $(LCM_STAMP_PY)

# The compiler and flags of this build dir: a change rebuilds its objects.
HOST_FLAGS_STAMP := $(B)/.flags
HOST_FLAGS := $(CC) $(CFLAGS_HOST) $(LDFLAGS_HOST)
$(HOST_FLAGS_STAMP): HOST_FLAGS_CHECK
	@mkdir -p $(@D)
	@echo '$(HOST_FLAGS)' | cmp -s - $@ || echo '$(HOST_FLAGS)' > $@
.PHONY: HOST_FLAGS_CHECK
HOST_FLAGS_CHECK:

$(B)/obj/%.o: %.c $(LCM_STAMP_C) $(HOST_FLAGS_STAMP) $(wildcard firmware/core/include/dat/*.h sil/*.h firmware/port/posix/*.h)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_HOST) -c $< -o $@

# Generated LCM code is not ours to hold to -Wshadow etc.; still -Wall -Werror.
$(B)/obj/gen/%.o: $(GEN_C)/%.c $(LCM_STAMP_C) $(HOST_FLAGS_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(CSTD) -Wall -Werror $(OPT) $(SANFLAGS) -I$(GEN_C) $(LCM_CFLAGS) -c $< -o $@

$(B)/obj/gen-nopubsub/%.o: $(GEN_C_NOPS)/%.c $(LCM_STAMP_C_NOPS) $(HOST_FLAGS_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(CSTD) -Wall -Werror $(OPT) $(SANFLAGS) -I$(GEN_C_NOPS) $(LCM_CFLAGS) -c $< -o $@

OBJ = $(patsubst %.c,$(B)/obj/%.o,$(1))
LCM_OBJ := $(patsubst $(GEN_C)/%.c,$(B)/obj/gen/%.o,$(LCM_C_SRC))
LCM_OBJ_NOPS := $(patsubst $(GEN_C_NOPS)/%.c,$(B)/obj/gen-nopubsub/%.o,$(LCM_C_SRC_NOPS))

# dat-agent calls nothing of liblcm (its transport is sil/transport.c, the
# types' encoders and decoders are lcm-gen's), so it is linked statically with
# the no-pubsub types: the n = 100 lockstep ran about 9 % faster with it (every
# wakeup of 100 processes on 2 cores starts cold; no PLT, no dynamic
# relocations; docs/transport.md).  Paper case 1's trajectory is the same
# bytes.  AGENT_LINK=dynamic (build/host-<arith>-dyn) links it like the other
# programs, for valgrind, which cannot follow a static binary's malloc; the
# SAN=1 build is always dynamic (ASan does not support -static).
ifneq ($(AGENT_STATIC),)
$(B)/dat-agent: $(call OBJ,$(AGENT_SRC) $(CORE_SRC)) $(LCM_OBJ_NOPS)
	$(CC) -static $(LDFLAGS_HOST) $^ -lm -o $@
else
$(B)/dat-agent: $(call OBJ,$(AGENT_SRC) $(CORE_SRC)) $(LCM_OBJ)
	$(CC) $(LDFLAGS_HOST) $^ $(LDLIBS_HOST) -o $@
endif

$(B)/dat-plant: $(call OBJ,sil/plant_main.c $(SIL_COMMON_SRC) $(CORE_SRC)) $(LCM_OBJ)
	$(CC) $(LDFLAGS_HOST) $^ $(LDLIBS_HOST) -o $@

# dat-sil checks every agent's configuration as dat-agent will (sil/agent_config.c)
$(B)/dat-sil: $(call OBJ,sil/launcher.c sil/agent_config.c firmware/port/posix/dat_port_posix.c \
                      $(SIL_COMMON_SRC) $(CORE_SRC)) $(LCM_OBJ)
	$(CC) $(LDFLAGS_HOST) $^ $(LDLIBS_HOST) -o $@

$(B)/dat-scenario: $(call OBJ,sil/scenario_main.c sil/agent_config.c firmware/port/posix/dat_port_posix.c \
                           $(SIL_COMMON_SRC) $(CORE_SRC))
	$(CC) $(LDFLAGS_HOST) $^ -lm -o $@

# ---------------------------------------------------------------- the SIL run
# (a file test, not $(wildcard): that would split a path with spaces)
SCENARIO_FILE := $(if $(shell [ -f $(call sq,$(SCENARIO)) ] && echo y),$(SCENARIO),sil/scenarios/$(SCENARIO).scn)
# the file's name without .scn (in the shell: make's notdir and basename split a path with spaces;
# a file named .scn: scenario, as dat-scenario names it)
SCENARIO_NAME := $(shell f=$(call sq,$(SCENARIO_FILE)); f=$${f##*/}; f=$${f%.scn}; echo "$${f:-scenario}")
SIL_OUT := $(BUILD)/sil/$(SCENARIO_NAME)$(if $(filter-out double,$(ARITH)),-$(ARITH))
SIL_ARGS ?=
TOOLS_ENV := PYTHONPATH=$(call sq,$(TOP)/$(GEN_PY))

# $(call RUN_AND_REPORT,COMMAND,OUT): make sil's and make batch's run. dat-sil and dat-batch
# take OUT with a lock and remove the previous run's outputs there (log, summary, and what make derives from the log: run_outputs in sil/sil_util.c;
# a failed run must not sit beside the last run's), so make removes nothing itself: a run refused
# because another one is writing into OUT must not delete that run's files. The recipe holds the
# same lock (flock on OUT, passed to the program as DAT_OUT_LOCK_FD) from before the run until the
# export and the plots are done, in one shell. A run that fails still
# prints its result line (dat-summary of what summary.json it has; not after exit 2, which means
# nothing started and the summary there, if any, is an earlier run's) and the program's exit code,
# and the recipe fails with it; a run without a log (--no-log) gets no trajectory.csv and plots.
define RUN_AND_REPORT
@out=$(call sq,$(2)); made=; [ -e "$$out" ] || { mkdir -p "$$out" 2>/dev/null && made=1; }; lock=; \
	if [ -d "$$out" ] && { exec 9<"$$out"; } 2>/dev/null; then \
	    flock -n 9 || { echo "make $(@:-run=): $$out is in use by another run (a dat-sil or dat-batch writes into it); nothing started" >&2; exit 2; }; \
	    lock=DAT_OUT_LOCK_FD=9; fi; \
	echo $(call sq,$(1)); rc=0; env $$lock $(1) || rc=$$?; [ $$rc -ne 2 ] || [ -z "$$made" ] || rmdir "$$out" 2>/dev/null; \
	if [ $$rc -ne 0 ]; then \
	    [ $$rc -eq 2 ] || [ ! -f "$$out/summary.json" ] || $(TOOLS_ENV) $(VENV)/bin/dat-summary "$$out/summary.json"; \
	    if [ $$rc -eq 2 ]; then echo "make $(@:-run=): the run was refused (exit 2); nothing was started" >&2; \
	    else echo "make $(@:-run=): the run failed (exit $$rc); what it left is in $$out/" >&2; fi; exit $$rc; fi; \
	if [ -f "$$out/log.lcm" ]; then \
	    echo $(call sq,$(TOOLS_ENV) $(VENV)/bin/dat-export $(call sq,$(2)/log.lcm) -o $(call sq,$(2)/trajectory.csv)); \
	    $(TOOLS_ENV) $(VENV)/bin/dat-export "$$out/log.lcm" -o "$$out/trajectory.csv" || exit $$?; \
	    echo $(call sq,$(TOOLS_ENV) $(VENV)/bin/dat-plot $(call sq,$(2))); $(TOOLS_ENV) $(VENV)/bin/dat-plot "$$out" || exit $$?; \
	else echo "make $(@:-run=): no log.lcm (--no-log): no trajectory.csv and no plots"; fi; \
	$(TOOLS_ENV) $(VENV)/bin/dat-summary "$$out/summary.json"
endef

# $(CHECK_SCENARIO): make sil's and make batch's first step: SCENARIO= names a file or one of
# sil/scenarios, and dat-scenario accepts it (file:line messages), before anything starts.
# SCENARIO= a directory (or a device, a pipe) is said to be one, not "neither a file nor
# sil/scenarios//tmp/somedir.scn", unless sil/scenarios has a scenario of that name
define CHECK_SCENARIO
@[ -f $(call sq,$(SCENARIO_FILE)) ] || { s=$(call sq,$(SCENARIO)); what=; \
	    if [ -d "$$s" ]; then what="is a directory, not a scenario file"; \
	    elif [ -e "$$s" ]; then what="is not a regular file, not a scenario file"; fi; \
	    if [ -n "$$what" ]; then printf "make %s: SCENARIO=%s %s (give a .scn file, or one of sil/scenarios: %s)\n" \
	        $(@:-run=) "$$s" "$$what" '$(notdir $(basename $(wildcard sil/scenarios/*.scn)))' >&2; exit 2; fi; \
	    printf "make %s: no scenario '%s': neither a file nor %s (there: %s; or SCENARIO=path/to/file.scn)\n" \
	    $(@:-run=) "$$s" $(call sq,sil/scenarios/$(SCENARIO).scn) \
	    '$(notdir $(basename $(wildcard sil/scenarios/*.scn)))' >&2; exit 2; }; \
	$(B)/dat-scenario --check $(call sq,$(SCENARIO_FILE))
endef

# $(RUN_GAINS): dat-gains on the scenario before the run (an unstable loop stops it unless FORCE=1);
# without a working venv (make sil-run or batch-run called alone, a VENV= that is not one) nothing
# starts: the export and the plots after the run need it too
define RUN_GAINS
@if [ -x $(VENV)/bin/dat-gains ] && $(PY) -c 'import dat_tools.gains' 2>/dev/null; then \
	    $(TOOLS_ENV) $(VENV)/bin/dat-gains $(call sq,$(SCENARIO_FILE)) --scenario-bin $(B)/dat-scenario \
	        $(if $(filter 1,$(FORCE)),--force) || exit $$?; \
	else echo "make $(@:-run=): $(VENV) has no working dat_tools, which dat-gains, dat-export and dat-plot need" \
	    "(make venv makes it); nothing started" >&2; exit 2; fi
endef

# On a fresh machine pkg-config, liblcm-dev, ... arrive during `make sil` or
# `make test`, after this Makefile was read (LCM_CFLAGS, LCM_LIBS came out
# empty and the link would fail): these goals install first, then build and run
# in a second make that reads the Makefile again (ARITH=, SCENARIO=, ... go with it).
sil: deps
	@$(MAKE) --no-print-directory sil-run
.PHONY: sil-run
sil-run: build
	$(CHECK_SCENARIO)
	$(RUN_GAINS)
	$(call RUN_AND_REPORT,$(B)/dat-sil $(call sq,$(SCENARIO_FILE)) --out $(call sq,$(SIL_OUT)) --bin-dir $(B) $(SIL_ARGS),$(SIL_OUT))

# ---------------------------------------------------------------- tests
# Each mk/*.mk adds its targets to TEST_TARGETS (and may define more goals,
# e.g. firmware, qemu-test, size, bench, fuzz).  `make test` runs them all.
TEST_TARGETS :=
BENCH_TARGETS :=
-include mk/*.mk
# A single test group, the Cortex-M images or the fuzzers made on their own (make test and make
# bench run deps-test first) install the test packages when this tree never has (`make test-unit`
# on a fresh machine said only "cmocka.h: No such file or directory"): the stamp is included, so
# make remakes it (scripts/install-deps.sh test) and then reads the makefiles again, whose
# pkg-config calls (LCM_CFLAGS above, cmocka's) see the new packages.  An install that fails (not
# root, no sudo) is said by the script and make goes on: a group that needs nothing missing runs.
# Not under make -n/-q/-t: a dry run installs nothing.
DEPS_TEST_GOALS := test-% qemu-test% pil% fuzz% firmware% size fixed-m3-check bench-% spy%
ifneq ($(filter $(DEPS_TEST_GOALS),$(MAKECMDGOALS)),)
ifeq ($(findstring n,$(firstword -$(MAKEFLAGS)))$(findstring q,$(firstword -$(MAKEFLAGS)))$(findstring t,$(firstword -$(MAKEFLAGS))),)
-include $(DEPS_TEST_STAMP)
endif
endif
# image sizes are a bench figure too (issue 4): make size writes build/target/size.txt
BENCH_TARGETS += size

test: deps-test
	@$(MAKE) --no-print-directory test-run
.PHONY: test-run
test-run: build
	@set -u; fail=0; for t in $(TEST_TARGETS); do \
	    echo "=== make $$t"; $(MAKE) --no-print-directory $$t || { echo "FAILED: make $$t"; fail=1; }; \
	done; \
	if [ $$fail -ne 0 ]; then echo "make test: FAILED"; exit 1; fi; echo "make test: all test groups passed"

# Each bench target writes its JSON under build/bench/; bench_report.py merges
# them into build/bench/bench.json and prints every figure against its target.
bench: deps-test
	@$(MAKE) --no-print-directory bench-run
.PHONY: bench-run
bench-run: build
	@mkdir -p $(BUILD)/bench && rm -f $(BUILD)/bench/cpus.json
	$(PY) sil/bench/cpu_probe.py --bin $(B) --out $(BUILD)/bench/cpus.json --label start
	@for t in $(BENCH_TARGETS); do $(MAKE) --no-print-directory $$t || exit 1; \
	    $(PY) sil/bench/cpu_probe.py --bin $(B) --out $(BUILD)/bench/cpus.json --label after-$$t || exit 1; done
	@$(PY) scripts/bench_report.py

clean:
	rm -rf $(BUILD)
