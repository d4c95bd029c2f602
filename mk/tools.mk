# mk/tools.mk - the Python tools (tools/dat_tools: dat-export, dat-plot,
# dat-inspect, dat-gains, dat-summary) and their tests under tools/tests.
#   make test-tools     run the tools' pytest suite in the project venv
# Included by the top Makefile; uses its VENV_STAMP, LCM_STAMP_PY, PY, TOP, GEN_PY.

.PHONY: test-tools
TEST_TARGETS += test-tools

# pytest exits 5 when it collects no tests: that is a failure here too.
# tools/tests also run the real build/host-double/dat-scenario (dat-gains'
# default): built here whatever ARITH/SAN this make has, so that those tests run
# rather than skip.
test-tools: $(VENV_STAMP) $(LCM_STAMP_PY)
	@$(MAKE) --no-print-directory ARITH=double SAN=0 AGENT_LINK=static $(BUILD)/host-double/dat-scenario
	@rc=0; PYTHONPATH=$(call sq,$(TOP)/$(GEN_PY)) $(PY) -m pytest -q -p no:cacheprovider tools/tests || rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "test-tools: FAILED: pytest collected no tests (exit 5)" >&2; exit 1; fi; \
	exit $$rc
