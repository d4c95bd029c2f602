# mk/fixed.mk - the scalar-seam tests (tests/unit/test_fixed_arith.c), one
# source in three arithmetics, each plain and under ASan+UBSan; plus a check
# that the fixed-point core compiles warning-free for the Cortex-M3 target.
#
#   make test-fixed-arith   build and run the 9 binaries (the 7th: fixed, portable
#                           overflow checks instead of the compiler builtins, ASan+UBSan;
#                           8th and 9th: other formats of the relative positions)
#   make fixed-m3-check     arm-none-eabi-gcc -mcpu=cortex-m3 build of the core (fails if the compiler is absent)
#
# See docs/fixed-point.md for the format these tests hold the arithmetic to.

FIXED_ARITH_DIR := $(BUILD)/fixed-arith
# fixed_rpN: the relative positions in Q(31-N).N instead of the default (N = 15:
# the same format as dat_real_t, dat_relpos_to_real the identity; N = 23)
FIXED_ARITH_VARIANTS := fixed float double fixed-san float-san double-san fixed_portable-san fixed_rp15-san fixed_rp23-san
FIXED_ARITH_BINS := $(foreach v,$(FIXED_ARITH_VARIANTS),$(FIXED_ARITH_DIR)/$(v)/test_fixed_arith)
FIXED_ARITH_SAN := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
FIXED_ARITH_DEPS := tests/unit/test_fixed_arith.c $(CORE_SRC) $(wildcard firmware/core/include/dat/*.h)

# $(1) = variant (e.g. float-san): arithmetic = the part before '-' and '_';
# fixed_portable = fixed without the compiler's overflow builtins.
fixed_arith_uc = $(shell echo $(firstword $(subst _, ,$(subst -, ,$(1)))) | tr a-z A-Z)
fixed_arith_san = $(if $(findstring -san,$(1)),$(FIXED_ARITH_SAN))
fixed_arith_def = $(if $(findstring _portable,$(1)),-DDAT_FIXED_PORTABLE) \
    $(if $(findstring _rp,$(1)),-DDAT_FIXED_RELPOS_FRAC=$(patsubst fixed_rp%-san,%,$(1)))

define FIXED_ARITH_RULE
$(FIXED_ARITH_DIR)/$(1)/test_fixed_arith: $(FIXED_ARITH_DEPS)
	@mkdir -p $$(dir $$@)
	$(CC) $(CSTD) $(WARN) -O2 -g -ffp-contract=off -DDAT_ARITH_$(call fixed_arith_uc,$(1)) $(call fixed_arith_def,$(1)) \
	    -Ifirmware/core/include $(call fixed_arith_san,$(1)) \
	    tests/unit/test_fixed_arith.c $(CORE_SRC) -lcmocka -lm -o $$@
endef
$(foreach v,$(FIXED_ARITH_VARIANTS),$(eval $(call FIXED_ARITH_RULE,$(v))))

.PHONY: test-fixed-arith fixed-m3-check
test-fixed-arith: $(FIXED_ARITH_BINS)
	@set -e; for b in $(FIXED_ARITH_BINS); do echo "--- $$b"; $$b; done

ARM_CC ?= arm-none-eabi-gcc
fixed-m3-check:
	@if command -v $(ARM_CC) >/dev/null 2>&1; then \
	    mkdir -p $(FIXED_ARITH_DIR)/m3 && \
	    $(ARM_CC) -mcpu=cortex-m3 -mthumb -O2 $(CSTD) $(WARN) -DDAT_ARITH_FIXED \
	        -Ifirmware/core/include -c $(CORE_SRC) -o $(FIXED_ARITH_DIR)/m3/dat.o && \
	    echo "fixed core builds for cortex-m3:" && arm-none-eabi-size $(FIXED_ARITH_DIR)/m3/dat.o; \
	else echo "fixed-m3-check: FAILED: $(ARM_CC) not installed (make deps-test installs it)" >&2; exit 1; fi

TEST_TARGETS += test-fixed-arith fixed-m3-check
