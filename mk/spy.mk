# make spy-jar: the project's LCM types for lcm-spy (lcm-gen -j, javac, jar).
# make spy: lcm-spy with them on the run bus (SPY_URL, ttl=0). Debian's
#   /usr/bin/lcm-spy cannot: it passes -Xincgc, which Java 17 refuses, and its
#   -cp hides CLASSPATH; so java runs lcm.spy.Spy here, with this jar on -cp.
# test-spy: every generated class loads and its LCM_FINGERPRINT equals the C
#   side's, and lcm-spy's own classes link and its type database (which scans
#   the class path) finds every type by the C side's fingerprint (headless).
.PHONY: spy-jar spy test-spy
TEST_TARGETS += test-spy
LCM_JAR  := /usr/share/java/lcm.jar
JCHART_JAR := /usr/share/java/jchart2d.jar
SPY_URL  ?= udpm://239.255.76.67:7667?ttl=0
SPY_CP    = $(LCM_JAR):$(JCHART_JAR):$(SPY_JAR)
DEPS_SPY_STAMP := $(BUILD)/.deps-spy

$(DEPS_SPY_STAMP): scripts/install-deps.sh
	@scripts/install-deps.sh spy
	@mkdir -p $(BUILD) && touch $@ $(DEPS_TEST_STAMP) $(DEPS_STAMP)

spy:  # the display and the URL first: nothing is installed for a run that cannot show
	@[ -n "$${DISPLAY:-}$${WAYLAND_DISPLAY:-}" ] || { echo "make spy: no display (DISPLAY is not set): lcm-spy is a window;" \
	    "on a host without one, .venv/bin/dat-inspect --live lists the bus" >&2; exit 2; }
	@case '$(SPY_URL)' in udpm://*'?ttl=0'|udpm://*'&ttl=0') ;; *) echo "make spy: SPY_URL must be udpm with ttl=0" >&2; exit 2;; esac
	@$(MAKE) --no-print-directory $(DEPS_SPY_STAMP)
	@$(MAKE) --no-print-directory $(SPY_JAR)
	java -Djava.net.preferIPv4Stack=true -Xmx256m -cp $(SPY_CP) lcm.spy.Spy --lcm-url='$(SPY_URL)'
SPY_DIR  := $(BUILD)/spy
SPY_JAR  := $(BUILD)/lcm_types.jar
SPY_TYPES := $(patsubst lcm_types/dat_%.lcm,dat.%,$(LCM_TYPES))

spy-jar: $(SPY_JAR)

$(SPY_JAR): $(LCM_TYPES) | $(DEPS_TEST_STAMP)
	@test -f $(LCM_JAR) || { echo "spy-jar: $(LCM_JAR) missing (Debian package liblcm-java)"; exit 1; }
	@rm -rf $(SPY_DIR) && mkdir -p $(SPY_DIR)/src $(SPY_DIR)/classes
	$(LCM_GEN) -j --jpath $(SPY_DIR)/src $(LCM_TYPES)
	javac -nowarn -cp $(LCM_JAR) -d $(SPY_DIR)/classes $$(find $(SPY_DIR)/src -name '*.java')
	jar cf $@ -C $(SPY_DIR)/classes .
	@echo "spy-jar: $@ ($(words $(SPY_TYPES)) types); run: make spy"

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
	@test -f $(JCHART_JAR) || { echo "test-spy: FAILED: $(JCHART_JAR) missing (Debian package libjchart2d-java): lcm-spy cannot start"; exit 1; }
	javac -nowarn -cp $(SPY_CP) -d $(SPY_DIR)/check tests/spy/SpyCheck.java
	java -Djava.awt.headless=true -cp $(SPY_CP):$(SPY_DIR)/check SpyCheck < $(SPY_DIR)/c.txt
