# mk/sil-unit.mk - CMocka unit tests of SIL code that the plant runs every step.
#   make test-sil-unit     tests/unit/test_expr.c with sil/expr.c and
#                          tests/unit/test_truth_encode.c with sil/truth_encode.c
#                          (against lcm-gen's encoder) and
#                          tests/unit/test_eventlog_write.c with sil/eventlog_write.c
#                          (against liblcm's event log writer) and
#                          tests/unit/test_transport_faults.c with sil/transport.c
#                          (the seeded fault decisions) and
#                          tests/unit/test_transport_stats.c with sil/transport.c
#                          (real-time jitter and missed periods) and
#                          tests/unit/test_scenario_check.c with sil/scenario.c and
#                          sil/plant.c (the input check over the run, the parser's
#                          \xNN and CR line-ending messages) and
#                          tests/unit/test_sil_util.c with sil/sil_util.c (the
#                          options' numbers and lists, summary.json's strings and
#                          numbers, the missing-agent lists) and
#                          tests/unit/test_agent_config.c with sil/agent_config.c,
#                          the POSIX port's dat_port_posix.c and the core in float
#                          (the refusals' messages and lines) and
#                          tests/unit/test_summary.c with sil/summary.c (summary.json's
#                          common fields at their edge cases, the saturation
#                          warning), plain and ASan+UBSan
.PHONY: test-sil-unit
TEST_TARGETS += test-sil-unit

SIL_UNIT_DIR := $(BUILD)/unit/sil
SIL_UNIT_CFLAGS := $(CSTD) $(WARN) -O2 -g -ffp-contract=off -Isil $(shell pkg-config --cflags cmocka 2>/dev/null)
SIL_UNIT_LIBS := $(or $(shell pkg-config --libs cmocka 2>/dev/null),-lcmocka) -lm
SIL_UNIT_SAN := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer

# $(call SIL_UNIT_PAIR,NAME,CFLAGS,SOURCES,MORE_DEPS,MORE_LIBS): the rules of
# $(SIL_UNIT_DIR)/NAME and of NAME-san (the same with $(SIL_UNIT_SAN))
define SIL_UNIT_PAIR
$(SIL_UNIT_DIR)/$(1) $(SIL_UNIT_DIR)/$(1)-san: $(3) $(4) | $(DEPS_TEST_STAMP)
	@mkdir -p $$(@D)
	$$(CC) $(2) $$(if $$(filter %-san,$$@),$$(SIL_UNIT_SAN)) $(3) $$(SIL_UNIT_LIBS) $(5) -o $$@
endef

$(eval $(call SIL_UNIT_PAIR,test_expr,$(SIL_UNIT_CFLAGS),tests/unit/test_expr.c sil/expr.c,sil/expr.h))

TRUTH_ENC_SRC := tests/unit/test_truth_encode.c sil/truth_encode.c $(GEN_C)/dat_truth_t.c
TRUTH_ENC_CFLAGS := $(SIL_UNIT_CFLAGS) -Itests/unit -I$(GEN_C) $(LCM_CFLAGS)
$(eval $(call SIL_UNIT_PAIR,test_truth_encode,$(TRUTH_ENC_CFLAGS),$(TRUTH_ENC_SRC),\
    tests/unit/unit_rng.h sil/truth_encode.h sil/plant.h sil/scenario.h sil/expr.h $(LCM_STAMP_C),$(LCM_LIBS)))

EVLOG_SRC := tests/unit/test_eventlog_write.c sil/eventlog_write.c
EVLOG_CFLAGS := $(SIL_UNIT_CFLAGS) -Itests/unit $(LCM_CFLAGS)
$(eval $(call SIL_UNIT_PAIR,test_eventlog_write,$(EVLOG_CFLAGS) -D_GNU_SOURCE,$(EVLOG_SRC),\
    tests/unit/unit_rng.h sil/eventlog_write.h,$(LCM_LIBS)))

$(eval $(call SIL_UNIT_PAIR,test_scenario_check,$(SIL_UNIT_CFLAGS),\
    tests/unit/test_scenario_check.c sil/scenario.c sil/plant.c sil/expr.c,sil/scenario.h sil/plant.h sil/expr.h))

$(eval $(call SIL_UNIT_PAIR,test_sil_util,$(SIL_UNIT_CFLAGS) -D_GNU_SOURCE,tests/unit/test_sil_util.c sil/sil_util.c,\
    sil/sil_util.h sil/numtext.h tests/unit/unit_stderr.h))

AGENT_CFG_SRC := tests/unit/test_agent_config.c sil/agent_config.c sil/scenario.c sil/expr.c \
    firmware/port/posix/dat_port_posix.c $(CORE_SRC)
AGENT_CFG_CFLAGS := $(SIL_UNIT_CFLAGS) -DDAT_ARITH_FLOAT -Ifirmware/core/include -Ifirmware/port/posix -I$(GEN_C) $(LCM_CFLAGS)
$(eval $(call SIL_UNIT_PAIR,test_agent_config,$(AGENT_CFG_CFLAGS),$(AGENT_CFG_SRC),\
    sil/agent_config.h sil/scenario.h sil/expr.h firmware/port/posix/dat_port_posix.h \
    $(wildcard firmware/core/include/dat/*.h) $(LCM_STAMP_C)))

$(eval $(call SIL_UNIT_PAIR,test_summary,$(SIL_UNIT_CFLAGS) -D_GNU_SOURCE,\
    tests/unit/test_summary.c sil/summary.c sil/sil_util.c sil/scenario.c sil/plant.c sil/expr.c,\
    tests/unit/unit_stderr.h sil/summary.h sil/sil_util.h sil/numtext.h sil/scenario.h sil/plant.h sil/expr.h))

# tests/unit/test_transport_<x>.c with sil/transport.c (faults, stats), plain and -san
$(SIL_UNIT_DIR)/test_transport_%: tests/unit/test_transport_%.c sil/transport.c sil/transport.h | $(DEPS_TEST_STAMP)
	@mkdir -p $(@D)
	$(CC) $(SIL_UNIT_CFLAGS) -D_GNU_SOURCE $< sil/transport.c $(SIL_UNIT_LIBS) -o $@

$(SIL_UNIT_DIR)/test_transport_%-san: tests/unit/test_transport_%.c sil/transport.c sil/transport.h | $(DEPS_TEST_STAMP)
	@mkdir -p $(@D)
	$(CC) $(SIL_UNIT_CFLAGS) -D_GNU_SOURCE $(SIL_UNIT_SAN) $< sil/transport.c $(SIL_UNIT_LIBS) -o $@

SIL_UNIT_TESTS := test_transport_faults test_transport_stats test_expr test_scenario_check test_truth_encode \
    test_eventlog_write test_sil_util test_agent_config test_summary
test-sil-unit: $(foreach t,$(SIL_UNIT_TESTS),$(SIL_UNIT_DIR)/$(t) $(SIL_UNIT_DIR)/$(t)-san)
	@for b in $^; do echo "--- $$b"; $$b || exit 1; done
