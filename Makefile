# Every target bootstraps its own virtual environment, so a fresh machine needs only python3.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test test-python test-schema lint bench clean browser screenshot
.PHONY: test-c test-c-release test-c-sanitize fuzz vectors-check vectors c-tools

# the C library and its cffi binding are built by pip (scikit-build-core): rebuild on a change
C_SOURCES := $(wildcard c/include/*.h c/src/*.c src/inputshaping/_kernels/*.[ch]) CMakeLists.txt src/inputshaping/_cffi_build.py
BUILD := build
FUZZ_SECONDS ?= 45

$(STAMP): pyproject.toml $(C_SOURCES)
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/inputshaping reproduce all --out out
	$(PY) -m inputshaping.web.screenshot out/designer.png --if-available

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests benchmarks examples

test-python: $(STAMP)
	$(PY) -m pytest -q

test: lint browser test-python test-schema test-c

# schemathesis, every check, over the schema a live designer serves (bounded: about 2 minutes)
test-schema: $(STAMP)
	$(PY) tests/run_schemathesis.py

# The C library on its own: gcc release build + CTest, clang ASan+UBSan build + CTest, a bounded
# libFuzzer run, and the shared test vectors regenerated and compared with the checked-in ones.
test-c: test-c-release test-c-sanitize fuzz vectors-check

test-c-release: c-tools
	CC=gcc cmake -G "Unix Makefiles" -S c -B $(BUILD)/c-release -DCMAKE_BUILD_TYPE=Release -DISHAPE_TESTS=ON >/dev/null
	cmake --build $(BUILD)/c-release -- -s --no-print-directory
	ctest --test-dir $(BUILD)/c-release -V

test-c-sanitize: c-tools
	CC=clang cmake -G "Unix Makefiles" -S c -B $(BUILD)/c-sanitize -DCMAKE_BUILD_TYPE=Debug -DISHAPE_TESTS=ON \
		-DISHAPE_SANITIZE=ON >/dev/null
	cmake --build $(BUILD)/c-sanitize -- -s --no-print-directory
	ctest --test-dir $(BUILD)/c-sanitize -V

fuzz: c-tools
	CC=clang cmake -G "Unix Makefiles" -S c -B $(BUILD)/c-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DISHAPE_TESTS=OFF \
		-DISHAPE_FUZZ=ON >/dev/null
	cmake --build $(BUILD)/c-fuzz -- -s --no-print-directory
	mkdir -p $(BUILD)/c-fuzz/corpus
	@echo "fuzzing init/reset/step/process for $(FUZZ_SECONDS) s"
	@$(BUILD)/c-fuzz/fuzz_ishape -max_total_time=$(FUZZ_SECONDS) -timeout=10 \
		-rss_limit_mb=2048 $(BUILD)/c-fuzz/corpus >$(BUILD)/c-fuzz/fuzz.log 2>&1 \
		|| { tail -40 $(BUILD)/c-fuzz/fuzz.log; echo "fuzzing found a crash"; exit 1; }
	@tail -1 $(BUILD)/c-fuzz/fuzz.log

vectors-check: $(STAMP)
	$(PY) tests/vectors/generate.py --check

vectors: $(STAMP)
	$(PY) tests/vectors/generate.py

# cmake, and clang with libFuzzer: installed here when missing (as root, as in CI)
c-tools:
	@mkdir -p $(BUILD)
	@fuzzer='int LLVMFuzzerTestOneInput(const unsigned char *d, unsigned long n) { (void)d; return (int)n * 0; }'; \
	if command -v cmake >/dev/null && echo "$$fuzzer" | clang -fsanitize=fuzzer -x c - \
		-o $(BUILD)/.fuzzer-check 2>/dev/null; then :; \
	elif [ "$$(id -u)" = 0 ]; then apt-get update -q && \
		DEBIAN_FRONTEND=noninteractive apt-get install -y -q cmake clang && \
		DEBIAN_FRONTEND=noninteractive apt-get install -y -q \
			libclang-rt-$$(clang -dumpversion | cut -d. -f1)-dev; \
	else echo "cmake, or clang with libFuzzer, is missing and we are not root" >&2; exit 1; fi

# the browser tests drive Debian's Chromium: installed here when missing (as root, as in CI)
browser:
	@if [ -x /usr/bin/chromium ]; then :; \
	elif [ "$$(id -u)" = 0 ]; then apt-get update -q && \
		DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium; \
	else echo "no Chromium and not root: the browser tests will be skipped"; fi

# the designer page as drawn by headless Chromium
screenshot: $(STAMP)
	$(PY) -m inputshaping.web.screenshot out/designer.png

bench: $(STAMP)
	@for b in benchmarks/bench_*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) out build
