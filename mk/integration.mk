# Integration tests: real processes over real LCM (tests/integration).
.PHONY: test-integration
TEST_TARGETS += test-integration

test-integration: build $(VENV_STAMP) $(LCM_STAMP_PY)
	DAT_BIN=$(TOP)/$(B) PYTHONPATH=$(TOP)/$(GEN_PY) $(PY) -m pytest -q -p no:cacheprovider tests/integration; \
	rc=$$?; if [ $$rc -eq 5 ]; then echo "test-integration: no tests ran"; exit 1; fi; exit $$rc
