# Every target bootstraps its own virtual environment, so a fresh machine needs only python3.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test test-full test-python test-schema lint bench clean browser screenshot
.PHONY: test-c test-c-release test-c-sanitize fuzz vectors-check vectors c-tools
.PHONY: test-c-drift test-c-install test-c-header test-c-arm arm-tools

# the C library and its cffi binding are built by pip (scikit-build-core): rebuild on a change
C_SOURCES := $(wildcard c/include/*.h c/src/*.c src/inputshaping/_kernels/*.[ch]) CMakeLists.txt src/inputshaping/_cffi_build.py
BUILD := build
# libFuzzer's time on the main target (its corpus in build/c-fuzz/corpus is kept: each run goes
# on from the last; 4000 inputs/s, 46 000 in 11 s) and the runs of the large-buffer target (each
# input fills 2^26 floats: ~1.5 s of CPU); more under make test-full
FUZZ_SECONDS ?= $(if $(filter 1,$(ISH_TEST_FULL)),120,20)
FUZZ_LARGE_RUNS ?= $(if $(filter 1,$(ISH_TEST_FULL)),32,8)
# Bytecode is kept, under build/pycache, even where PYTHONDONTWRITEBYTECODE is set (some containers
# set it): without it every interpreter of `make test` recompiles the package, and every pytest
# process rewrites and compiles each test module again (collection 16 s of CPU -> 8 s per process).
# pip installs without it: the packages' bytecode belongs beside them, for runs outside make
export PYTHONPYCACHEPREFIX := $(abspath $(BUILD))/pycache
unexport PYTHONDONTWRITEBYTECODE
# parallel jobs of the C builds and of CTest
C_JOBS ?= 2
# a build started by a parallel make takes its jobs from make's jobserver (the "+" on its line)
C_BUILD_JOBS = $(if $(findstring jobserver,$(MAKEFLAGS)),,-j $(C_JOBS))

$(STAMP): pyproject.toml $(C_SOURCES)
	env -u PYTHONPYCACHEPREFIX $(PYTHON) -m venv $(VENV)
	env -u PYTHONPYCACHEPREFIX $(PY) -m pip install --quiet --upgrade pip
	env -u PYTHONPYCACHEPREFIX $(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/inputshaping reproduce all --out out
	$(PY) -m inputshaping.web.screenshot out/designer.png --if-available

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests benchmarks examples

# pytest on both cores (pytest-xdist; tests sharing the Dask cluster or the browser run in one
# group, see tests/conftest.py; one BLAS thread per worker), then the 15 slowest tests
# (schemathesis's pytest plugin is not loaded: no test uses it, and it costs 2 s per process)
PYTEST_WORKERS ?= 2
test-python: $(STAMP)
	$(PY) -m pytest -q -p no:schemathesis -n $(PYTEST_WORKERS) --dist loadgroup --durations=15

# after pytest (which fills both cores), the schema run (one core: a server and its client) and
# the C checks at the same time, each one's output printed in one piece when it ends
test: lint browser test-python
	@$(MAKE) --no-print-directory -j 2 --output-sync=target test-schema test-c

# everything at full size: the tests that run a seeded part under `make test` (tests/sizes.py)
# run all of it, and schemathesis its FULL_EXAMPLES per operation
test-full:
	ISH_TEST_FULL=1 $(MAKE) --no-print-directory test

# schemathesis, every check, over the schema a live designer serves (bounded by its number of
# cases per operation, tests/run_schemathesis.py)
test-schema: $(STAMP)
	$(PY) tests/run_schemathesis.py

# The C library on its own: gcc release build + CTest, clang ASan+UBSan build + CTest, a bounded
# libFuzzer run, the shared test vectors regenerated and compared with the checked-in ones, the
# float32/float64 copies diffed up to types, an install consumed by find_package and pkg-config,
# exported headers compiled as C99 and C++11, and a Cortex-M4F cross-build.
#
# Their tools (cmake, g++, pkg-config, clang with libFuzzer; arm-none-eabi-gcc with newlib) are
# installed with apt-get when missing and INSTALL_TOOLS is yes (the default as root, as in CI).
# Otherwise the steps that need a missing tool are skipped, loudly ("*** SKIPPED ..."), and the
# others run; with CI set (CI=true) a missing tool is an error: CI runs every step.
INSTALL_TOOLS ?= $(if $(filter 0,$(shell id -u)),yes,no)
C_STEPS := test-c-release test-c-sanitize fuzz test-c-install test-c-header
FUZZER_PROBE := int LLVMFuzzerTestOneInput(const unsigned char *d, unsigned long n) { (void)d; return (int)n * 0; }
C_TOOLS_FOUND = command -v cmake >/dev/null && command -v g++ >/dev/null && \
	command -v pkg-config >/dev/null && echo '$(FUZZER_PROBE)' | \
	clang -fsanitize=fuzzer -x c - -o $(BUILD)/.fuzzer-check 2>/dev/null
ARM_TOOLS_FOUND = command -v arm-none-eabi-gcc >/dev/null && echo '\#include <math.h>' | \
	arm-none-eabi-gcc -x c -fsyntax-only - 2>/dev/null
# add the steps $(1) to $$steps if their tools $(2) are there (or are installed now by the target
# $(4), or CI asks: then a missing tool fails the run), else skip them loudly
ADD_OR_SKIP = if [ -n "$$CI" ] || [ "$(INSTALL_TOOLS)" = yes ] || { $(3); }; then \
	$(MAKE) --no-print-directory $(4) || exit 1; steps="$$steps $(1)"; \
	else echo "*** SKIPPED $(1): $(2) missing (make INSTALL_TOOLS=yes, as root, installs it)" >&2; fi
# the tools are installed first, one apt-get at a time; then the steps run C_JOBS at a time (each
# in its own build folder; the fuzzer's fixed FUZZ_SECONDS overlap the builds), every step's
# output printed in one piece when it ends
test-c:
	@mkdir -p $(BUILD)
	@steps="test-c-drift vectors-check"; \
	$(call ADD_OR_SKIP,$(C_STEPS),cmake / g++ / pkg-config / clang with libFuzzer,$(C_TOOLS_FOUND),c-tools); \
	$(call ADD_OR_SKIP,test-c-arm,arm-none-eabi-gcc with newlib,$(ARM_TOOLS_FOUND),arm-tools); \
	$(MAKE) --no-print-directory -j $(C_JOBS) --output-sync=target $$steps

test-c-drift:
	sh c/tools/check_drift.sh

# install the release build (the library CTest checked) to a fresh prefix, then build
# c/tests/consumer with find_package(ishape) and with pkg-config, and run both
C_INSTALL := $(abspath $(BUILD))/c-install
test-c-install: test-c-release
	rm -rf $(C_INSTALL)
	cmake --install $(BUILD)/c-release --prefix $(C_INSTALL)/prefix >/dev/null
	cmake -G "Unix Makefiles" -S c/tests/consumer -B $(C_INSTALL)/consumer \
		-DCMAKE_PREFIX_PATH=$(C_INSTALL)/prefix >/dev/null
	+cmake --build $(C_INSTALL)/consumer $(C_BUILD_JOBS) -- -s --no-print-directory
	$(C_INSTALL)/consumer/consumer
	cc -std=c99 -Wall -Wextra -pedantic -Werror c/tests/consumer/main.c \
		$$(PKG_CONFIG_PATH=$(C_INSTALL)/prefix/lib/pkgconfig pkg-config --cflags --libs ishape) \
		-o $(C_INSTALL)/consumer-pkgconfig
	$(C_INSTALL)/consumer-pkgconfig

# headers written by `inputshaping export` (a 31-tap CV digital shaper, a Chebyshev II SOS,
# schedule tables of ZVD and of Chebyshev II cells over a rope length), used by one program compiled as C99 and as C++11 (no hex floats: C++ before 17 rejects them)
C_HEADER := $(BUILD)/c-header
test-c-header: $(STAMP) c-tools
	rm -rf $(C_HEADER) && mkdir -p $(C_HEADER)
	$(PY) tests/c_headers.py $(C_HEADER) >/dev/null
	gcc -std=c99 -pedantic -Wall -Wextra -Werror -ffp-contract=off -Ic/include -I$(C_HEADER) \
		c/tests/header_consumer.c c/src/*.c -o $(C_HEADER)/consumer-c99
	$(C_HEADER)/consumer-c99
	for f in c/src/*.c; do gcc -std=c99 -O2 -ffp-contract=off -Ic/include -c $$f \
		-o $(C_HEADER)/$$(basename $$f .c).o || exit 1; done
	g++ -std=c++11 -pedantic -Wall -Wextra -Werror -Ic/include -I$(C_HEADER) -x c++ \
		c/tests/header_consumer.c -x none $(C_HEADER)/*.o -o $(C_HEADER)/consumer-cxx11
	$(C_HEADER)/consumer-cxx11

# Cortex-M4F cross-build with Debian's gcc-arm-none-eabi: any warning fails, so does a
# double-precision helper (__aeabi_d*) in a float32 object; prints the code size of each file
ARM_FLAGS := -std=c99 -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -O2 -Wall \
	-Wextra -pedantic -Wconversion -Wdouble-promotion -Werror
test-c-arm: arm-tools
	@mkdir -p $(BUILD)/c-arm
	@for f in c/src/*.c; do o=$(BUILD)/c-arm/$$(basename $$f .c).o; \
		arm-none-eabi-gcc $(ARM_FLAGS) -Ic/include -c $$f -o $$o || exit 1; done
	@for o in $(BUILD)/c-arm/*_f32.o; do \
		if arm-none-eabi-nm -u $$o | grep '__aeabi_d'; then \
			echo "$$o needs double-precision helpers (above)" >&2; exit 1; fi; done
	@echo "Cortex-M4F (-O2 -mfpu=fpv4-sp-d16), code size per file; no __aeabi_d* in the _f32 objects:"
	@arm-none-eabi-size $(BUILD)/c-arm/*.o

arm-tools:
	@if $(ARM_TOOLS_FOUND); then :; \
	elif [ "$(INSTALL_TOOLS)" = yes ]; then apt-get update -q && \
		DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
			gcc-arm-none-eabi libnewlib-arm-none-eabi; \
	else echo "arm-none-eabi-gcc (with newlib) is missing (make INSTALL_TOOLS=yes, as root, installs it)" >&2; exit 1; fi

test-c-release: c-tools
	CC=gcc cmake -G "Unix Makefiles" -S c -B $(BUILD)/c-release -DCMAKE_BUILD_TYPE=Release -DISHAPE_TESTS=ON \
		-DCMAKE_INSTALL_LIBDIR=lib >/dev/null
	+cmake --build $(BUILD)/c-release $(C_BUILD_JOBS) -- -s --no-print-directory
	ctest --test-dir $(BUILD)/c-release -V -j $(C_JOBS)

test-c-sanitize: c-tools
	CC=clang cmake -G "Unix Makefiles" -S c -B $(BUILD)/c-sanitize -DCMAKE_BUILD_TYPE=Debug -DISHAPE_TESTS=ON \
		-DISHAPE_SANITIZE=ON >/dev/null
	+cmake --build $(BUILD)/c-sanitize $(C_BUILD_JOBS) -- -s --no-print-directory
	ctest --test-dir $(BUILD)/c-sanitize -V -j $(C_JOBS)

# -timeout is wall time per input: a 3-byte input that takes 0.6 s of CPU took 14 s at load 15
# and failed the run at 10 s; 60 s still catches a hang
FUZZ_TIMEOUT ?= 60
fuzz: c-tools
	CC=clang cmake -G "Unix Makefiles" -S c -B $(BUILD)/c-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DISHAPE_TESTS=OFF \
		-DISHAPE_FUZZ=ON >/dev/null
	+cmake --build $(BUILD)/c-fuzz $(C_BUILD_JOBS) -- -s --no-print-directory
	mkdir -p $(BUILD)/c-fuzz/corpus
	@echo "fuzzing init/reset/step/process for $(FUZZ_SECONDS) s"
	@$(BUILD)/c-fuzz/fuzz_ishape -max_total_time=$(FUZZ_SECONDS) -timeout=$(FUZZ_TIMEOUT) \
		-artifact_prefix=$(BUILD)/c-fuzz/ \
		-rss_limit_mb=2048 $(BUILD)/c-fuzz/corpus >$(BUILD)/c-fuzz/fuzz.log 2>&1 \
		|| { tail -40 $(BUILD)/c-fuzz/fuzz.log; echo "fuzzing found a crash"; exit 1; }
	@tail -1 $(BUILD)/c-fuzz/fuzz.log
	@echo "fuzzing float32 time-varying delays on 2^24 and 2^26 samples: $(FUZZ_LARGE_RUNS) inputs"
	@rm -rf $(BUILD)/c-fuzz/corpus-large && mkdir $(BUILD)/c-fuzz/corpus-large
	@$(BUILD)/c-fuzz/fuzz_ishape_large -runs=$(FUZZ_LARGE_RUNS) -timeout=$(FUZZ_TIMEOUT) \
		-artifact_prefix=$(BUILD)/c-fuzz/ -rss_limit_mb=2048 $(BUILD)/c-fuzz/corpus-large \
		>$(BUILD)/c-fuzz/fuzz-large.log 2>&1 \
		|| { tail -40 $(BUILD)/c-fuzz/fuzz-large.log; echo "fuzzing found a crash"; exit 1; }
	@tail -1 $(BUILD)/c-fuzz/fuzz-large.log

vectors-check: $(STAMP)
	$(PY) tests/vectors/generate.py --check

vectors: $(STAMP)
	$(PY) tests/vectors/generate.py

# cmake, clang with libFuzzer, g++ and pkg-config: installed here when missing and INSTALL_TOOLS=yes
c-tools:
	@mkdir -p $(BUILD)
	@if $(C_TOOLS_FOUND); then :; \
	elif [ "$(INSTALL_TOOLS)" = yes ]; then apt-get update -q && \
		DEBIAN_FRONTEND=noninteractive apt-get install -y -q cmake clang g++ pkg-config && \
		DEBIAN_FRONTEND=noninteractive apt-get install -y -q \
			libclang-rt-$$(clang -dumpversion | cut -d. -f1)-dev; \
	else echo "cmake, or clang with libFuzzer, is missing (make INSTALL_TOOLS=yes, as root, installs it)" >&2; exit 1; fi

# the browser tests drive Debian's Chromium: installed here when missing and INSTALL_TOOLS=yes
browser:
	@if [ -x /usr/bin/chromium ]; then :; \
	elif [ "$(INSTALL_TOOLS)" = yes ]; then apt-get update -q && \
		DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium; \
	elif [ -n "$$CI" ]; then echo "no Chromium in CI: the browser tests cannot run" >&2; exit 1; \
	else echo "*** SKIPPED browser tests: no Chromium (make INSTALL_TOOLS=yes, as root, installs it)" >&2; fi

# the designer page as drawn by headless Chromium
screenshot: $(STAMP)
	$(PY) -m inputshaping.web.screenshot out/designer.png

bench: $(STAMP)
	@for b in benchmarks/bench_*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) out build
