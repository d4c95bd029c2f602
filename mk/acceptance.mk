# mk/acceptance.mk - `make sil` exactly as the README runs it, checked end to end
# (tests/acceptance): the figures it writes and what dat-inspect reads from its log; and
# make sil / make batch in a copy of the tree whose path has a space and a quote.
#   make test-make-sil     one paper case-1 run (about 20-40 s), a build in the copy (about 40 s), the checks
.PHONY: test-make-sil
TEST_TARGETS += test-make-sil

test-make-sil: build $(VENV_STAMP) $(LCM_STAMP_PY)
	@rc=0; PYTHONPATH=$(call sq,$(TOP)/$(GEN_PY)) $(PY) -m pytest -q -p no:cacheprovider tests/acceptance || rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "test-make-sil: FAILED: no tests ran" >&2; exit 1; fi; exit $$rc
