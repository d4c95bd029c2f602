# Integration tests: real processes over real LCM (tests/integration).
.PHONY: test-integration
TEST_TARGETS += test-integration

test-integration: build $(VENV_STAMP) $(LCM_STAMP_PY)
	DAT_BIN=$(call sq,$(TOP)/$(B)) PYTHONPATH=$(call sq,$(TOP)/$(GEN_PY)) $(PY) -m pytest -q -rs -p no:cacheprovider tests/integration --ignore=tests/integration/test_paper.py \
	    --ignore=tests/integration/test_batch.py --ignore=tests/integration/test_valgrind.py; \
	rc=$$?; if [ $$rc -eq 5 ]; then echo "test-integration: no tests ran"; exit 1; fi; exit $$rc

# The paper's cases through the full SIL (slow: ~1-2 min).
.PHONY: test-paper
TEST_TARGETS += test-paper
test-paper: build $(VENV_STAMP) $(LCM_STAMP_PY)
	DAT_BIN=$(call sq,$(TOP)/$(B)) PYTHONPATH=$(call sq,$(TOP)/$(GEN_PY)) $(PY) -m pytest -q -rs -p no:cacheprovider tests/integration/test_paper.py; \
	rc=$$?; if [ $$rc -eq 5 ]; then echo "test-paper: no tests ran"; exit 1; fi; exit $$rc

# The SIL transport (sil/transport.c: per-recipient inboxes in LCM's udpm wire
# format) is linked into the agent, the plant and the launcher.
$(B)/dat-agent $(B)/dat-plant $(B)/dat-sil: $(call OBJ,sil/transport.c)

# dat-logger: lcm-logger's job with a large subscription queue (the run log's default logger)
$(B)/dat-logger: $(call OBJ,sil/transport_logger.c sil/sil_util.c)
	$(CC) $(LDFLAGS_HOST) $^ $(LDLIBS_HOST) -o $@
build: $(B)/dat-logger
