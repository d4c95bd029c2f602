# mk/pil.mk - processor in the loop: the Cortex-M production image under QEMU
# as agent 0 of a closed-loop lockstep dat-sil run (firmware/port/cortex-m/README.md,
# "Processor in the loop").
#
#   make pil [TARGET=cortex-m4f|cortex-m3|cortex-m0] [PIL_SCENARIO=file.scn]
#       paper case 1 (20 s) with agent 0 the image, agents 1..9 the host dat-agent of the
#       image's arithmetic (M4F: build/host-float, M3/M0: build/host-fixed); output in
#       build/pil/<target>/ (summary.json, log.lcm, trajectory.csv, plots)
#   make pil-test [PIL_TEST_TARGETS=...] [PIL_TEST_DURATION=1]
#       per target: a short case 1 closed loop, bit-identical (every TRUTH's x, v, u, w)
#       to the all-host lockstep run of the same scenario in the same arithmetic; and
#       dat-pil-agent's refusals and error paths (tests/pil/test_pil.py)

# dat-pil-agent: the bridge (sil/pil_agent.c), built with every host build
PIL_AGENT_SRC := sil/pil_agent.c sil/transport.c sil/sil_util.c sil/scenario.c sil/expr.c firmware/port/posix/dat_port_posix.c \
                 firmware/port/cortex-m/dat_frame.c $(CORE_SRC)
$(B)/obj/sil/pil_agent.o $(B)/obj/firmware/port/cortex-m/dat_frame.o: CFLAGS_HOST += -Ifirmware/port/cortex-m
$(B)/obj/sil/pil_agent.o $(B)/obj/firmware/port/cortex-m/dat_frame.o: $(wildcard firmware/port/cortex-m/*.h)
$(B)/dat-pil-agent: $(call OBJ,$(PIL_AGENT_SRC)) $(LCM_OBJ)
	$(CC) $(LDFLAGS_HOST) $^ $(LDLIBS_HOST) -o $@

build: $(B)/dat-pil-agent

# the image's arithmetic: the host build of the other agents
PIL_ARITH_cortex-m4f := float
PIL_ARITH_cortex-m3  := fixed
PIL_ARITH_cortex-m0  := fixed
PIL_TARGETS := cortex-m4f cortex-m3 cortex-m0
PIL_TARGET := $(or $(TARGET),cortex-m4f)
PIL_SCENARIO ?= sil/scenarios/paper-case1.scn
PIL_OUT := $(BUILD)/pil/$(PIL_TARGET)

# $(call PIL_BIN_DIR,TARGET,DIR): DIR as dat-sil's --bin-dir: dat-agent a wrapper that runs
# dat-pil-agent with TARGET's image for --id 0 and the host dat-agent of TARGET's
# arithmetic for the others; dat-plant, dat-logger, dat-scenario that build's
define PIL_BIN_DIR
@h=$(call sq,$(TOP)/$(BUILD)/host-$(PIL_ARITH_$(1))); img=$(call sq,$(TOP)/$(BUILD)/target/$(1)/dat-firmware.elf); \
	d=$(call sq,$(2)); rm -rf "$$d" && mkdir -p "$$d" || exit 1; \
	for p in dat-plant dat-logger dat-scenario; do ln -s "$$h/$$p" "$$d/$$p" || exit 1; done; \
	{ echo '#!/bin/sh'; \
	  echo '# dat-sil'"'"'s agents for make pil (mk/pil.mk): agent 0 is the $(1) image under QEMU'; \
	  echo 'prev='; \
	  echo 'for a in "$$@"; do'; \
	  echo '    if [ "$$prev" = --id ] && [ "$$a" = 0 ]; then'; \
	  printf '        exec %s --target $(1) --image %s "$$@"\n' "'$$h/dat-pil-agent'" "'$$img'"; \
	  echo '    fi'; \
	  echo '    prev=$$a'; \
	  echo 'done'; \
	  printf 'exec %s "$$@"\n' "'$$h/dat-agent'"; } > "$$d/dat-agent" && chmod 755 "$$d/dat-agent"
endef

.PHONY: pil pil-run pil-test
# what a target's run needs: the host build of its arithmetic (with dat-pil-agent) and its image
pil-prereqs-%: | cortexm-tools
	@$(MAKE) --no-print-directory ARITH=$(PIL_ARITH_$*) build
	@$(MAKE) --no-print-directory firmware TARGET=$*

pil-target-check:
	@$(if $(PIL_ARITH_$(PIL_TARGET)),,echo "make pil: TARGET=$(PIL_TARGET): expected one of $(PIL_TARGETS)" >&2; exit 2)
pil-test-target-check:
	@$(foreach t,$(PIL_TEST_TARGETS),$(if $(PIL_ARITH_$(t)),,echo "make pil-test: PIL_TEST_TARGETS has $(t): expected some of $(PIL_TARGETS)" >&2; exit 2;))
.PHONY: pil-target-check pil-test-target-check

pil: pil-target-check
	@$(MAKE) --no-print-directory deps
	@$(MAKE) --no-print-directory pil-prereqs-$(PIL_TARGET)
	@$(MAKE) --no-print-directory pil-run TARGET=$(PIL_TARGET)

pil-run: $(VENV_STAMP) $(LCM_STAMP_PY)
	@$(BUILD)/host-$(PIL_ARITH_$(PIL_TARGET))/dat-pil-agent --target $(PIL_TARGET) \
	    --image $(BUILD)/target/$(PIL_TARGET)/dat-firmware.elf --check-scenario $(call sq,$(PIL_SCENARIO)) >/dev/null \
	    || { echo "make pil: $(PIL_SCENARIO): refused for the $(PIL_TARGET) image as agent 0 (above); nothing started" >&2; exit 2; }
	$(call PIL_BIN_DIR,$(PIL_TARGET),$(TOP)/$(BUILD)/pil/bin-$(PIL_TARGET))
	$(call RUN_AND_REPORT,$(BUILD)/host-$(PIL_ARITH_$(PIL_TARGET))/dat-sil $(call sq,$(PIL_SCENARIO)) --out $(call sq,$(PIL_OUT)) \
	    --bin-dir $(call sq,$(TOP)/$(BUILD)/pil/bin-$(PIL_TARGET)),$(PIL_OUT))

# ---------------------------------------------------------------- test
TEST_TARGETS += pil-test
PIL_TEST_TARGETS ?= $(PIL_TARGETS)
PIL_TEST_DURATION ?= 1
PIL_WORK := $(BUILD)/pil-test
pil-bin-%:
	$(call PIL_BIN_DIR,$*,$(TOP)/$(PIL_WORK)/bin-$*)

pil-test: pil-test-target-check build $(VENV_STAMP) $(LCM_STAMP_PY)
	@for t in $(PIL_TEST_TARGETS); do $(MAKE) --no-print-directory pil-prereqs-$$t pil-bin-$$t || exit 1; done
	DAT_PIL_TARGETS='$(PIL_TEST_TARGETS)' DAT_PIL_DURATION=$(PIL_TEST_DURATION) DAT_PIL_WORK=$(call sq,$(TOP)/$(PIL_WORK)) \
	    DAT_BUILD=$(call sq,$(TOP)/$(BUILD)) DAT_BIN=$(call sq,$(TOP)/$(B)) PYTHONPATH=$(call sq,$(TOP)/$(GEN_PY)) \
	    $(PY) -m pytest -q -rs -p no:cacheprovider tests/pil; \
	rc=$$?; if [ $$rc -eq 5 ]; then echo "pil-test: no tests ran"; exit 1; fi; exit $$rc
