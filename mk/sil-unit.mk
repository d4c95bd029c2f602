# mk/sil-unit.mk - CMocka unit tests of SIL code that the plant runs every step.
#   make test-sil-unit     tests/unit/test_expr.c with sil/expr.c, plain and ASan+UBSan
.PHONY: test-sil-unit
TEST_TARGETS += test-sil-unit

SIL_UNIT_DIR := $(BUILD)/unit/sil
SIL_UNIT_CFLAGS := $(CSTD) $(WARN) -O2 -g -ffp-contract=off -Isil $(shell pkg-config --cflags cmocka 2>/dev/null)
SIL_UNIT_LIBS := $(or $(shell pkg-config --libs cmocka 2>/dev/null),-lcmocka) -lm
SIL_UNIT_SAN := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer

$(SIL_UNIT_DIR)/test_expr: tests/unit/test_expr.c sil/expr.c sil/expr.h | $(DEPS_TEST_STAMP)
	@mkdir -p $(@D)
	$(CC) $(SIL_UNIT_CFLAGS) tests/unit/test_expr.c sil/expr.c $(SIL_UNIT_LIBS) -o $@

$(SIL_UNIT_DIR)/test_expr-san: tests/unit/test_expr.c sil/expr.c sil/expr.h | $(DEPS_TEST_STAMP)
	@mkdir -p $(@D)
	$(CC) $(SIL_UNIT_CFLAGS) $(SIL_UNIT_SAN) tests/unit/test_expr.c sil/expr.c $(SIL_UNIT_LIBS) -o $@

test-sil-unit: $(SIL_UNIT_DIR)/test_expr $(SIL_UNIT_DIR)/test_expr-san
	@for b in $^; do echo "--- $$b"; $$b || exit 1; done
