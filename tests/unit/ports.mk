# tests/unit/ports.mk - CMocka unit tests of the two ports' message handling
# (tests/unit/test_ports.c): the Cortex-M task (firmware/port/cortex-m/
# dat_cm_task.c, dat_frame.c) and the POSIX port's conversions
# (firmware/port/posix/dat_port_posix.c), with the core, on the host, in every
# arithmetic of UNIT_ARITHS, plain and with sanitizers, into
# build/unit/<arith>[-san]/test_ports.  lcm-gen's code is the no-pubsub one
# ($(GEN_C_NOPS)), its malloc/free sent to the port's own arena
# (firmware/port/cortex-m/lcm_arena.c; -include tests/fuzz/cm_arena_host.h),
# as the firmware's --wrap does.
#
#   make test-unit-ports            build and run them
#
# Included by mk/unit.mk after its `UNIT_BINS :=` line and before its
# `test-unit:` rule: the UNIT_BINS += below puts them into `make test-unit`.

UNIT_PORTS_GEN_TYPES := dat_sensor_t dat_filter_t dat_command_t dat_hello_t dat_event_t
UNIT_PORTS_SRC := tests/unit/test_ports.c firmware/port/cortex-m/dat_cm_task.c \
    firmware/port/cortex-m/dat_frame.c firmware/port/cortex-m/lcm_arena.c firmware/port/posix/dat_port_posix.c $(UNIT_CORE_SRC)
UNIT_PORTS_HDRS := $(wildcard firmware/core/include/dat/*.h firmware/port/cortex-m/*.h firmware/port/posix/*.h) \
    tests/fuzz/cm_arena_host.h

# $(1) = variant: <arith> or <arith>-san
define unit_ports_rules
UNIT_PORTS_CFLAGS_$(1) := $(UNIT_CSTD) $(UNIT_WARN) $(UNIT_OPT) -ffp-contract=off \
    -DDAT_ARITH_$(call unit_arith_uc,$(firstword $(subst -, ,$(1)))) \
    -Ifirmware/core/include -Ifirmware/port/cortex-m -Ifirmware/port/posix -I$(GEN_C_NOPS) \
    $(UNIT_LCM_CFLAGS) $(UNIT_CMOCKA_CFLAGS) $(call unit_san,$(1))
UNIT_PORTS_GEN_OBJ_$(1) := $(patsubst %,$(UNIT_DIR)/$(1)/ports-gen/%.o,$(UNIT_PORTS_GEN_TYPES))

# Generated code: held to -Wall -Werror only (as in the top Makefile).
$(UNIT_DIR)/$(1)/ports-gen/%.o: $(GEN_C_NOPS)/%.c $(LCM_STAMP_C_NOPS) tests/fuzz/cm_arena_host.h
	@mkdir -p $$(@D)
	$$(CC) $(UNIT_CSTD) -Wall -Werror $(UNIT_OPT) $(call unit_san,$(1)) -I$(GEN_C_NOPS) $(UNIT_LCM_CFLAGS) \
	    -include tests/fuzz/cm_arena_host.h -c $$< -o $$@

$(UNIT_DIR)/$(1)/test_ports: $(UNIT_PORTS_SRC) $(UNIT_PORTS_HDRS) $$(UNIT_PORTS_GEN_OBJ_$(1)) $(LCM_STAMP_C_NOPS)
	@mkdir -p $$(@D)
	$$(CC) $$(UNIT_PORTS_CFLAGS_$(1)) $(UNIT_PORTS_SRC) $$(UNIT_PORTS_GEN_OBJ_$(1)) \
	    $(UNIT_CMOCKA_LIBS) -lm -o $$@
endef

$(foreach v,$(UNIT_CORE_VARIANTS),$(eval $(call unit_ports_rules,$(v))))

UNIT_PORTS_BINS := $(foreach v,$(UNIT_CORE_VARIANTS),$(UNIT_DIR)/$(v)/test_ports)
UNIT_BINS += $(UNIT_PORTS_BINS)

.PHONY: test-unit-ports
test-unit-ports: $(UNIT_PORTS_BINS)
	$(call unit_run,$^)
