# Two set-up commands for people (README): `make demo` and `make test`; for the edit loop,
# `make test-fast` (the pure tests that are not marked slow) and `make lint` (ruff).
# Environments are created on first use and reinstalled only when their requirements change,
# so running a target twice installs nothing the second time. The wheels the extension zip carries
# (blender_manifest.toml lists them) are downloaded from PyPI into wheels/ by `make wheels`, which
# fetches only the ones not there yet, so each is downloaded once.
PYTHON ?= python3.11
VENV := .venv
VENV42 := .venv-blender42
PY := $(VENV)/bin/python
PY42 := $(VENV42)/bin/python

.PHONY: install wheels test test-fast lint demo package clean

install: $(VENV)/.installed wheels

wheels: $(VENV)/.installed
	$(PY) -m tools.wheels

$(VENV)/.installed: requirements.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet -r requirements.txt
	touch $@

$(VENV42)/.installed: requirements-blender42.txt
	test -x $(PY42) || $(PYTHON) -m venv $(VENV42)
	$(PY42) -m pip install --quiet -r requirements-blender42.txt
	touch $@

package: $(VENV)/.installed wheels
	$(PY) -m tools.extension build --out dist

test: $(VENV)/.installed $(VENV42)/.installed wheels
	$(PY) -m pytest tests
	$(PY42) -m pytest tests/blender

test-fast: $(VENV)/.installed
	$(PY) -m pytest tests --ignore=tests/blender -m "not slow"

lint: $(VENV)/.installed
	$(PY) -m ruff check .

demo: $(VENV)/.installed wheels
	$(PY) -m demo

clean:
	rm -rf dist demo/out
