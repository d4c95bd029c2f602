# mk/unit.mk - CMocka unit tests of the firmware core and of the LCM types.
# Included by the top Makefile (after its variables are set).
#
#   make test-unit                  every arithmetic in UNIT_ARITHS, plain and
#                                   with sanitizers, plus the LCM message tests
#   make test-unit UNIT_ARITHS=float
#   make test-unit-one ARITH=float [SAN=1]
#
# One test source, several builds: tests/unit/test_dat_core.c is compiled
# with -DDAT_ARITH_<ARITH> together with firmware/core/src/dat.c into
# build/unit/<arith>[-san]/test_dat_core.  tests/unit/test_messages.c does
# not depend on the arithmetic: it is built once plain and once with
# sanitizers, into build/unit/msg[-san]/test_messages, from the C code that
# `make lcm-gen` generates into $(GEN_C).
#
# Every binary is run (its CMocka summary lines are printed); the target
# fails if any test of any binary fails.

UNIT_DIR       := $(BUILD)/unit
UNIT_SRC_DIR   := tests/unit
UNIT_FIXED_HDR := firmware/core/include/dat/dat_fixed.h
# fixed joins automatically once its header exists.
UNIT_ARITHS    ?= double float $(if $(wildcard $(UNIT_FIXED_HDR)),fixed)

UNIT_SANFLAGS  := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
UNIT_CSTD      := $(if $(CSTD),$(CSTD),-std=c11)
# The top Makefile's WARN is -Wall -Wextra -Werror plus more; keep at least those.
UNIT_WARN      := -Wall -Wextra -Werror $(filter-out -Wall -Wextra -Werror,$(WARN))
UNIT_OPT       := -O2 -g
# e.g. UNIT_EXTRA_CFLAGS=-DUNIT_KNOWN_BUGS: also the tests of known, unfixed core bugs.
UNIT_EXTRA_CFLAGS ?=
UNIT_CMOCKA_CFLAGS := $(shell pkg-config --cflags cmocka 2>/dev/null)
UNIT_CMOCKA_LIBS   := $(or $(shell pkg-config --libs cmocka 2>/dev/null),-lcmocka)
UNIT_LCM_CFLAGS    := $(shell pkg-config --cflags lcm 2>/dev/null)
UNIT_LCM_LIBS      := $(or $(shell pkg-config --libs lcm 2>/dev/null),-llcm)
UNIT_CORE_SRC      := $(if $(CORE_SRC),$(CORE_SRC),firmware/core/src/dat.c)
UNIT_GEN_C         := $(if $(GEN_C),$(GEN_C),$(BUILD)/gen/c)
UNIT_LCM_STAMP     := $(if $(LCM_STAMP_C),$(LCM_STAMP_C),$(UNIT_GEN_C)/.stamp)
UNIT_LCM_C_SRC     := $(patsubst lcm_types/%.lcm,$(UNIT_GEN_C)/%.c,$(wildcard lcm_types/*.lcm))
# Environment of the test runs: sanitizer reports with stack traces.
UNIT_RUN_ENV   ?= ASAN_OPTIONS=detect_leaks=1:abort_on_error=0 UBSAN_OPTIONS=print_stacktrace=1

unit_arith_uc = $(subst double,DOUBLE,$(subst float,FLOAT,$(subst fixed,FIXED,$(1))))
unit_san      = $(if $(filter %-san,$(1)),$(UNIT_SANFLAGS))

# ------------------------------------------------------------- core tests
# $(1) = variant: <arith> or <arith>-san
define unit_core_rules
UNIT_CFLAGS_$(1) := $(UNIT_CSTD) $(UNIT_WARN) $(UNIT_OPT) -ffp-contract=off \
    -DDAT_ARITH_$(call unit_arith_uc,$(firstword $(subst -, ,$(1)))) \
    -Ifirmware/core/include -I$(UNIT_SRC_DIR) $(UNIT_CMOCKA_CFLAGS) $(call unit_san,$(1)) \
    $(UNIT_EXTRA_CFLAGS) -MMD -MP

$(UNIT_DIR)/$(1)/obj/test_dat_core.o: $(UNIT_SRC_DIR)/test_dat_core.c
	@mkdir -p $$(@D)
	$$(CC) $$(UNIT_CFLAGS_$(1)) -c $$< -o $$@

$(UNIT_DIR)/$(1)/obj/dat.o: $(UNIT_CORE_SRC)
	@mkdir -p $$(@D)
	$$(CC) $$(UNIT_CFLAGS_$(1)) -c $$< -o $$@

$(UNIT_DIR)/$(1)/test_dat_core: $(UNIT_DIR)/$(1)/obj/test_dat_core.o $(UNIT_DIR)/$(1)/obj/dat.o
	$$(CC) $(call unit_san,$(1)) $$^ $(UNIT_CMOCKA_LIBS) -lm -o $$@

-include $(UNIT_DIR)/$(1)/obj/test_dat_core.d $(UNIT_DIR)/$(1)/obj/dat.d
endef

# ---------------------------------------------------------- message tests
# $(1) = msg or msg-san
define unit_msg_rules
UNIT_CFLAGS_$(1) := $(UNIT_CSTD) $(UNIT_WARN) $(UNIT_OPT) -I$(UNIT_GEN_C) $(UNIT_LCM_CFLAGS) \
    $(UNIT_CMOCKA_CFLAGS) $(call unit_san,$(1)) -MMD -MP
UNIT_GEN_OBJ_$(1) := $(patsubst $(UNIT_GEN_C)/%.c,$(UNIT_DIR)/$(1)/gen/%.o,$(UNIT_LCM_C_SRC))

$(UNIT_DIR)/$(1)/obj/test_messages.o: $(UNIT_SRC_DIR)/test_messages.c $(UNIT_LCM_STAMP)
	@mkdir -p $$(@D)
	$$(CC) $$(UNIT_CFLAGS_$(1)) -c $$< -o $$@

# Generated code: held to -Wall -Werror only (as in the top Makefile).
$(UNIT_DIR)/$(1)/gen/%.o: $(UNIT_GEN_C)/%.c $(UNIT_LCM_STAMP)
	@mkdir -p $$(@D)
	$$(CC) $(UNIT_CSTD) -Wall -Werror $(UNIT_OPT) $(call unit_san,$(1)) -I$(UNIT_GEN_C) $(UNIT_LCM_CFLAGS) -c $$< -o $$@

$(UNIT_DIR)/$(1)/test_messages: $(UNIT_DIR)/$(1)/obj/test_messages.o $$(UNIT_GEN_OBJ_$(1))
	$$(CC) $(call unit_san,$(1)) $$^ $(UNIT_LCM_LIBS) $(UNIT_CMOCKA_LIBS) -o $$@

-include $(UNIT_DIR)/$(1)/obj/test_messages.d
endef

UNIT_CORE_VARIANTS := $(foreach a,$(UNIT_ARITHS),$(a) $(a)-san)
UNIT_MSG_VARIANTS  := msg msg-san
$(foreach v,$(UNIT_CORE_VARIANTS),$(eval $(call unit_core_rules,$(v))))
$(foreach v,$(UNIT_MSG_VARIANTS),$(eval $(call unit_msg_rules,$(v))))

UNIT_BINS := $(foreach v,$(UNIT_CORE_VARIANTS),$(UNIT_DIR)/$(v)/test_dat_core) \
             $(foreach v,$(UNIT_MSG_VARIANTS),$(UNIT_DIR)/$(v)/test_messages)
# the ports' message handling (Cortex-M task, POSIX conversions): adds to UNIT_BINS
include tests/unit/ports.mk

# Runs every binary given as argument (all of them, even after a failure),
# prints one line per binary, fails if any failed.
define unit_run
@set -u; fail=0; summary=""; \
	for b in $(1); do \
	    echo "=== $$b"; \
	    if $(UNIT_RUN_ENV) $$b; then r=PASS; else r=FAIL; fail=1; fi; \
	    summary="$$summary$$r  $$b\n"; \
	done; \
	printf "=== unit test summary\n$$summary"; \
	if [ $$fail -ne 0 ]; then echo "test-unit: FAILED"; exit 1; fi; \
	echo "test-unit: all unit tests passed"
endef

.PHONY: test-unit test-unit-one test-unit-build
test-unit-build: $(UNIT_BINS)

test-unit: $(UNIT_BINS)
	$(call unit_run,$^)

# One arithmetic: make test-unit-one ARITH=float [SAN=1]
UNIT_ONE_V := $(ARITH)$(if $(filter 1,$(SAN)),-san)
ifeq ($(filter $(UNIT_ONE_V),$(UNIT_CORE_VARIANTS)),)
$(eval $(call unit_core_rules,$(UNIT_ONE_V)))
endif
test-unit-one: $(UNIT_DIR)/$(UNIT_ONE_V)/test_dat_core \
               $(UNIT_DIR)/msg$(if $(filter 1,$(SAN)),-san)/test_messages
	$(call unit_run,$^)

TEST_TARGETS += test-unit

# The core's compile- and link-time guards (IEEE semantics, FMA contraction,
# ABI flavour, C++, binary64): tests/unit/core_build_guards.sh compiles small
# programs with the offending flags and expects the guard's message.
.PHONY: test-core-guards
test-core-guards:
	CC=$(CC) ARM_CC=$(CROSS_COMPILE)gcc bash tests/unit/core_build_guards.sh $(BUILD)/core-guards

TEST_TARGETS += test-core-guards
