# Two commands from a fresh clone:  `make run` (the main job) and `make test` (the test suite).
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: run test lint docs bench clean system-deps

LINTED := src tests benchmarks docs examples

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

# ruff: lint (pyflakes, pycodestyle, bugbear) and the format check, then the test suite
lint: $(STAMP)
	$(VENV)/bin/ruff check $(LINTED)
	$(VENV)/bin/ruff format --check $(LINTED)

test: $(STAMP) system-deps lint
	$(PY) -m pytest -q

# the documentation site (mkdocs + mkdocstrings) into build/site; warnings are errors
docs: $(STAMP)
	$(VENV)/bin/mkdocs build --strict

bench: $(STAMP)
	$(VENV)/bin/turbotrack bench

clean:
	rm -rf $(VENV) turbotrack-out .pytest_cache build .hypothesis
