# mk/fuzz.mk - libFuzzer harnesses of every message decoder the firmware port
# and the plant use, and of the scenario parser (tests/fuzz, docs/fuzzing.md).
#
#   make fuzz [FUZZ_SECONDS=10] [FUZZ_TARGETS="sensor hello"] [FUZZ_OUT=build/fuzz]
#                      build, then run each target for FUZZ_SECONDS; fails on any
#                      crash, sanitizer report, leak, timeout or out-of-memory;
#                      per-target figures -> build/fuzz/fuzz.json, logs build/fuzz/log/
#   make test-fuzz     (in `make test`) the same, FUZZ_SMOKE_SECONDS (3) per target,
#                      after replaying every seed -> build/fuzz/smoke/
#   make fuzz-repro    the reproducers in tests/fuzz/repro/<target>/ against the
#                      receivers without dat_lcm_guard.h (FUZZ_GUARD=0 builds):
#                      prints what each one still triggers; not part of `make test`
#   make fuzz-build    only the binaries (build/fuzz/bin)
#   make fuzz-corpus   merges a run's corpus (FUZZ_OUT/work/<target>) into the committed
#                      seed corpus tests/fuzz/corpus/<target>/ (libFuzzer -merge=1: only
#                      inputs that add coverage)
#
# Toolchain: Debian's clang 14 with libclang-rt-14-dev (libFuzzer, ASan, UBSan);
# every target is built with -fsanitize=fuzzer,address,undefined and
# -fno-sanitize-recover=all, so any UB report is fatal.

FUZZ_CC      ?= $(or $(shell command -v clang-14 2>/dev/null),clang)
FUZZ_DIR     := $(BUILD)/fuzz
FUZZ_SRC     := tests/fuzz
FUZZ_SECONDS ?= 10
FUZZ_SMOKE_SECONDS ?= 3
FUZZ_OUT     ?= $(FUZZ_DIR)
FUZZ_ALL     := sensor filter event hello command cm_link cm_payload scenario dtp
FUZZ_TARGETS ?= $(FUZZ_ALL)
FUZZ_RAW     := sensor event hello
# Every object depends on every project header it could include (a struct whose
# layout changes must not leave a harness compiled against the old one).
FUZZ_HDRS     = $(wildcard firmware/core/include/dat/*.h firmware/port/*/*.h sil/*.h $(FUZZ_SRC)/*.h)
FUZZ_SAN     := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
FUZZ_WARN    := -Wall -Wextra -Werror -Wshadow -Wdouble-promotion -Wstrict-prototypes -Wmissing-prototypes
# Project sources under clang: the same minus -Wdouble-promotion, which clang (not gcc)
# raises on glibc's NAN macro (a float constant) in sil/expr.c.
FUZZ_WARN_PROJ := $(filter-out -Wdouble-promotion,$(FUZZ_WARN))
FUZZ_BASE    := -std=c11 -g -O1 -ffp-contract=off -D_GNU_SOURCE $(FUZZ_SAN) -fsanitize=fuzzer-no-link
FUZZ_INC     := -Ifirmware/core/include -Ifirmware/port/posix -Isil -I$(FUZZ_SRC) -I$(GEN_C) $(LCM_CFLAGS)
FUZZ_CM_INC  := -Ifirmware/core/include -Ifirmware/port/cortex-m -I$(FUZZ_SRC) -I$(GEN_C) $(LCM_CFLAGS)
# The Cortex-M3 image uses fixed point once dat_fixed.h exists; the cm harness follows it.
FUZZ_CM_ARITH := $(if $(wildcard firmware/core/include/dat/dat_fixed.h),FIXED,FLOAT)

# Sources of each target (generated code: the type's own .c under $(GEN_C)).
FUZZ_SRCS_sensor     := firmware/port/posix/dat_port_posix.c $(CORE_SRC)
FUZZ_GEN_sensor      := dat_sensor_t
FUZZ_SRCS_filter     := firmware/port/posix/dat_port_posix.c $(CORE_SRC)
FUZZ_GEN_filter      := dat_filter_t
FUZZ_SRCS_event      :=
FUZZ_GEN_event       := dat_event_t
FUZZ_SRCS_hello      :=
FUZZ_GEN_hello       := dat_hello_t
FUZZ_SRCS_command    :=
FUZZ_GEN_command     := dat_command_t
FUZZ_SRCS_cm_link    := firmware/port/cortex-m/dat_cm_task.c firmware/port/cortex-m/dat_frame.c \
                        firmware/port/cortex-m/lcm_arena.c $(CORE_SRC)
FUZZ_GEN_cm_link     := dat_sensor_t dat_filter_t dat_command_t dat_hello_t dat_event_t
FUZZ_SRCS_cm_payload := $(FUZZ_SRCS_cm_link)
FUZZ_GEN_cm_payload  := $(FUZZ_GEN_cm_link)
# dtp: the inbox packet parser (sil/transport.c) in front of the five decoder harnesses.
FUZZ_SRCS_dtp        := sil/transport.c firmware/port/posix/dat_port_posix.c $(CORE_SRC)
FUZZ_GEN_dtp         := dat_sensor_t dat_filter_t dat_event_t dat_hello_t dat_command_t dat_rtstats_t
FUZZ_PARTS_dtp       := sensor filter event hello command
FUZZ_SRCS_scenario   := sil/scenario.c sil/expr.c sil/plant.c sil/sil_util.c
FUZZ_GEN_scenario    :=

fuzz_is_cm = $(filter cm_%,$(1))
fuzz_cflags = $(FUZZ_BASE) $(if $(call fuzz_is_cm,$(1)),$(FUZZ_CM_INC) -DDAT_ARITH_$(FUZZ_CM_ARITH),$(FUZZ_INC) -DDAT_ARITH_DOUBLE)
# lcm-gen's code in the cm targets allocates from the port's own arena (lcm_arena.c, linked in).
fuzz_gen_cflags = -std=c11 -g -O1 $(FUZZ_SAN) -fsanitize=fuzzer-no-link -Wall -Werror -I$(GEN_C) $(LCM_CFLAGS) \
    $(if $(call fuzz_is_cm,$(1)),-include $(FUZZ_SRC)/cm_arena_host.h)

# $(1) = target, $(2) = variant suffix ("" or -raw), $(3) = extra flags
define fuzz_rules
FUZZ_OBJ_$(1)$(2) := $(FUZZ_DIR)/obj/$(1)$(2)/fuzz_$(1).o \
    $(patsubst %.c,$(FUZZ_DIR)/obj/$(1)$(2)/%.o,$(FUZZ_SRCS_$(1))) \
    $(patsubst %,$(FUZZ_DIR)/obj/$(1)$(2)/gen/%.o,$(FUZZ_GEN_$(1))) \
    $(patsubst %,$(FUZZ_DIR)/obj/$(1)$(2)/part_%.o,$(FUZZ_PARTS_$(1)))

$(FUZZ_DIR)/obj/$(1)$(2)/part_%.o: $(FUZZ_SRC)/fuzz_%.c $(FUZZ_HDRS) $(LCM_STAMP_C)
	@mkdir -p $$(@D)
	@echo '  FUZZCC  $$@'; $(FUZZ_CC) $(call fuzz_cflags,$(1)) $(FUZZ_WARN) $(3) -DFUZZ_ENTRY=fuzz_one_$$* -c $$< -o $$@

$(FUZZ_DIR)/obj/$(1)$(2)/fuzz_$(1).o: $(FUZZ_SRC)/fuzz_$(if $(call fuzz_is_cm,$(1)),cm_link,$(1)).c $(FUZZ_HDRS) $(LCM_STAMP_C)
	@mkdir -p $$(@D)
	@echo '  FUZZCC  $$@'; $(FUZZ_CC) $(call fuzz_cflags,$(1)) $(FUZZ_WARN) $(3) $(if $(filter cm_payload,$(1)),-DFUZZ_CM_PAYLOAD) -c $$< -o $$@

$(FUZZ_DIR)/obj/$(1)$(2)/%.o: %.c $(LCM_STAMP_C) $(FUZZ_HDRS)
	@mkdir -p $$(@D)
	@echo '  FUZZCC  $$@'; $(FUZZ_CC) $(call fuzz_cflags,$(1)) $(FUZZ_WARN_PROJ) -c $$< -o $$@

$(FUZZ_DIR)/obj/$(1)$(2)/gen/%.o: $(GEN_C)/%.c $(LCM_STAMP_C) $(FUZZ_SRC)/cm_arena_host.h
	@mkdir -p $$(@D)
	@echo '  FUZZCC  $$@'; $(FUZZ_CC) $(call fuzz_gen_cflags,$(1)) -c $$< -o $$@

$(FUZZ_DIR)/bin/fuzz_$(1)$(2): $$(FUZZ_OBJ_$(1)$(2))
	@mkdir -p $$(@D)
	@echo '  FUZZCC  $$@'; $(FUZZ_CC) $(FUZZ_SAN) -fsanitize=fuzzer $$^ $(LCM_LIBS) -lm -o $$@
endef

$(foreach t,$(FUZZ_ALL),$(eval $(call fuzz_rules,$(t),,)))
$(foreach t,$(FUZZ_RAW),$(eval $(call fuzz_rules,$(t),-raw,-DFUZZ_GUARD=0)))

FUZZ_BINS     := $(patsubst %,$(FUZZ_DIR)/bin/fuzz_%,$(FUZZ_ALL))
FUZZ_RAW_BINS := $(patsubst %,$(FUZZ_DIR)/bin/fuzz_%-raw,$(FUZZ_RAW))

# Generated seeds: valid encodings from the lcm-gen encoders (plain gcc build).
FUZZ_SEEDS := $(FUZZ_DIR)/seeds/.stamp
$(FUZZ_DIR)/gen_seeds: $(FUZZ_SRC)/gen_seeds.c firmware/port/cortex-m/dat_frame.c $(FUZZ_HDRS) $(LCM_C_SRC) $(LCM_STAMP_C)
	@mkdir -p $(@D)
	$(CC) -std=c11 -O1 $(FUZZ_WARN) -D_DEFAULT_SOURCE -Ifirmware/core/include -Ifirmware/port/cortex-m -Ifirmware/port/posix \
	    -I$(GEN_C) $(LCM_CFLAGS) -c $(FUZZ_SRC)/gen_seeds.c -o $@.o
	$(CC) -std=c11 -O1 -Wall -Werror -Ifirmware/core/include -Ifirmware/port/cortex-m -I$(GEN_C) $(LCM_CFLAGS) \
	    $@.o firmware/port/cortex-m/dat_frame.c $(patsubst %,$(GEN_C)/%.c,dat_sensor_t dat_filter_t \
	    dat_command_t dat_event_t dat_hello_t) $(LCM_LIBS) -o $@
$(FUZZ_SEEDS): $(FUZZ_DIR)/gen_seeds
	rm -rf $(FUZZ_DIR)/seeds && mkdir -p $(FUZZ_DIR)/seeds
	$(FUZZ_DIR)/gen_seeds $(FUZZ_DIR)/seeds
	@touch $@

# Each run works on a copy of the binaries ($(out)/run-bin), so that a rebuild
# during a long campaign does not change what the rest of the campaign runs.
fuzz_snapshot = rm -rf $(1)/run-bin && mkdir -p $(1) && cp -r $(FUZZ_DIR)/bin $(1)/run-bin
FUZZ_RUN = python3 $(FUZZ_SRC)/run_fuzz.py --seeds $(FUZZ_DIR)/seeds \
    --corpus $(FUZZ_SRC)/corpus --extra scenario=sil/scenarios --extra scenario=tests/scenarios/bad \
    --extra scenario=tests/scenarios/good $(foreach t,$(FUZZ_ALL),--extra $(t)=$(FUZZ_SRC)/repro/$(t)) --dict scenario=$(FUZZ_SRC)/scenario.dict

.PHONY: fuzz fuzz-build test-fuzz fuzz-repro fuzz-corpus
fuzz-build: $(FUZZ_BINS) $(FUZZ_RAW_BINS) $(FUZZ_SEEDS)

fuzz: fuzz-build
	@$(call fuzz_snapshot,$(FUZZ_OUT))
	$(FUZZ_RUN) --bin-dir $(FUZZ_OUT)/run-bin --seconds $(FUZZ_SECONDS) --out $(FUZZ_OUT) $(FUZZ_TARGETS)

test-fuzz: fuzz-build
	@$(call fuzz_snapshot,$(FUZZ_DIR)/smoke)
	$(FUZZ_RUN) --bin-dir $(FUZZ_DIR)/smoke/run-bin --seconds $(FUZZ_SMOKE_SECONDS) --out $(FUZZ_DIR)/smoke $(FUZZ_TARGETS)

fuzz-repro: $(FUZZ_RAW_BINS) $(FUZZ_BINS)
	python3 $(FUZZ_SRC)/run_fuzz.py --bin-dir $(FUZZ_DIR)/bin --repro $(FUZZ_SRC)/repro --out $(FUZZ_DIR)/repro

fuzz-corpus: $(FUZZ_BINS)
	@for t in $(FUZZ_TARGETS); do \
	    if [ -d $(FUZZ_OUT)/work/$$t ]; then mkdir -p $(FUZZ_SRC)/corpus/$$t; \
	        $(FUZZ_DIR)/bin/fuzz_$$t -merge=1 $(FUZZ_SRC)/corpus/$$t $(FUZZ_OUT)/work/$$t > $(FUZZ_OUT)/log/merge-$$t.log 2>&1 \
	            || { echo "fuzz-corpus: $$t: merge failed, see $(FUZZ_OUT)/log/merge-$$t.log"; exit 1; }; \
	        echo "fuzz-corpus: $$t: $$(ls $(FUZZ_SRC)/corpus/$$t | wc -l) files"; fi; \
	done

TEST_TARGETS += test-fuzz
