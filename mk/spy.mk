# make spy-jar: the project's LCM types for lcm-spy (lcm-gen -j, javac, jar).
#   CLASSPATH=build/lcm_types.jar lcm-spy --lcm-url='udpm://239.255.76.67:7667?ttl=0'
# test-spy: every generated class loads and its LCM_FINGERPRINT equals the C side's.
.PHONY: spy-jar test-spy
TEST_TARGETS += test-spy
LCM_JAR  := /usr/share/java/lcm.jar
SPY_DIR  := $(BUILD)/spy
SPY_JAR  := $(BUILD)/lcm_types.jar
SPY_TYPES := $(patsubst lcm_types/dat_%.lcm,dat.%,$(LCM_TYPES))

spy-jar: $(SPY_JAR)

$(SPY_JAR): $(LCM_TYPES) | $(DEPS_STAMP)
	@test -f $(LCM_JAR) || { echo "spy-jar: $(LCM_JAR) missing (Debian package liblcm-java)"; exit 1; }
	@rm -rf $(SPY_DIR) && mkdir -p $(SPY_DIR)/src $(SPY_DIR)/classes
	$(LCM_GEN) -j --jpath $(SPY_DIR)/src $(LCM_TYPES)
	javac -nowarn -cp $(LCM_JAR) -d $(SPY_DIR)/classes $$(find $(SPY_DIR)/src -name '*.java')
	jar cf $@ -C $(SPY_DIR)/classes .
	@echo "spy-jar: $@ ($(words $(SPY_TYPES)) types); run: CLASSPATH=$@ lcm-spy"

test-spy: $(SPY_JAR) $(LCM_STAMP_C)
	@mkdir -p $(SPY_DIR)/check
	javac -nowarn -cp $(LCM_JAR):$(SPY_JAR) -d $(SPY_DIR)/check tests/spy/FingerprintCheck.java
	java -cp $(LCM_JAR):$(SPY_JAR):$(SPY_DIR)/check FingerprintCheck $(SPY_TYPES) > $(SPY_DIR)/java.txt
	$(CC) $(CSTD) -Wall -Werror -I$(GEN_C) $(LCM_CFLAGS) tests/spy/c_fingerprints.c $(GEN_C)/*.c $(LCM_LIBS) -o $(SPY_DIR)/c_fingerprints
	$(SPY_DIR)/c_fingerprints > $(SPY_DIR)/c.txt
	@n=$$(wc -l < $(SPY_DIR)/java.txt); \
	if [ "$$n" -ne $(words $(SPY_TYPES)) ] || ! diff -u $(SPY_DIR)/c.txt $(SPY_DIR)/java.txt; then \
	    echo "test-spy: FAILED: Java classes and C types differ"; exit 1; fi; \
	echo "test-spy: $$n passed, 0 failed"
