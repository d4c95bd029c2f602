# mk/san.mk - memory checking beyond the plain test run (docs/fuzzing.md).
#
#   make test-valgrind   (in `make test`) tests/integration/test_valgrind.py: a short SIL
#                        run (3 agents, 200 steps, Algorithms 1 and 2) with the plant and
#                        every agent under valgrind memcheck, and dat-scenario on every
#                        malformed and valid scenario; 0 errors, 0 bytes definitely lost.
#                        Always on the plain build (valgrind cannot run ASan binaries),
#                        with dat-agent linked dynamically (AGENT_LINK=dynamic,
#                        build/host-double-dyn): valgrind cannot follow malloc in the
#                        default static dat-agent.
#   make test-san        the unit, integration and paper groups with ASan+UBSan builds:
#                        the same as `make test-unit test-integration test-paper SAN=1`
#                        (build/host-double-san; tests find it through DAT_BIN).
.PHONY: test-valgrind test-san
TEST_TARGETS += test-valgrind

SAN_PLAIN_BIN := $(BUILD)/host-double-dyn

test-valgrind: $(VENV_STAMP) $(LCM_STAMP_PY)
	@command -v valgrind >/dev/null || { echo "test-valgrind: valgrind not found (apt-get install -y valgrind)"; exit 1; }
	@$(MAKE) --no-print-directory build SAN=0 ARITH=double AGENT_LINK=dynamic
	@rc=0; DAT_TEST_VALGRIND=1 DAT_VALGRIND_BIN=$(call sq,$(TOP)/$(SAN_PLAIN_BIN)) PYTHONPATH=$(call sq,$(TOP)/$(GEN_PY)) \
	    $(PY) -m pytest -q -p no:cacheprovider -rs tests/integration/test_valgrind.py || rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "test-valgrind: no tests ran" >&2; exit 1; fi; exit $$rc

test-san:
	@$(MAKE) --no-print-directory test-unit test-integration test-paper SAN=1
