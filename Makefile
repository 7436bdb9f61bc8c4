# Every target bootstraps its own virtual environment, so a fresh machine needs only python3.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test test-python lint bench clean browser screenshot

$(STAMP): pyproject.toml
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

test: lint browser test-python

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
