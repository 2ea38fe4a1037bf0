# Two commands from a fresh clone:  `make run` (the main job) and `make test` (the test suite).
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: run test bench clean system-deps

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test]"
	touch $(STAMP)

# the report's browser test loads report.html in headless Chromium (Debian's package)
system-deps:
	@command -v chromium >/dev/null 2>&1 || { apt-get update -qq && apt-get install -y -qq chromium >/dev/null; }

run: $(STAMP)
	$(VENV)/bin/turbotrack paper

test: $(STAMP) system-deps
	$(PY) -m pytest -q

bench: $(STAMP)
	$(VENV)/bin/turbotrack bench

clean:
	rm -rf $(VENV) turbotrack-out .pytest_cache
