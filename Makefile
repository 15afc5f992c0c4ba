PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
VERSION := import sys; print(sys.version.split()[0])

# PYTHON given on the command line or in the environment: a .venv of another Python is rebuilt.
ifneq ($(origin PYTHON),file)
  WANTED := $(shell $(PYTHON) -c '$(VERSION)' 2>/dev/null)
  FOUND := $(shell test -x $(PY) && $(PY) -c '$(VERSION)' 2>/dev/null)
  ifneq ($(WANTED),)
    ifneq ($(FOUND),)
      ifneq ($(WANTED),$(FOUND))
        $(info make: .venv runs Python $(FOUND) but PYTHON=$(PYTHON) is $(WANTED): rebuilding .venv)
        $(shell rm -rf $(VENV))
      endif
    endif
  endif
endif

.PHONY: setup paper test quick bench clean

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
	$(PY) -m pytest -n 2 --dist loadfile

quick: $(STAMP)
	$(PY) -m pytest -n 2 --dist loadfile -m "not e2e"

bench: $(STAMP)
	$(PY) -m fpid.bench

clean:
	rm -rf $(VENV) .pytest_cache
