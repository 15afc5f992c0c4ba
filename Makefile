PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: setup paper test bench clean

$(STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "make: $(PYTHON) not found (set PYTHON=...)"; exit 1; }
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test,cluster]"
	touch $(STAMP)

setup: $(STAMP)

paper: $(STAMP)
	$(PY) -m fpid.run +experiment=paper

test: $(STAMP)
	$(PY) -m pytest

bench: $(STAMP)
	$(PY) -m fpid.bench

clean:
	rm -rf $(VENV) .pytest_cache
