# The two commands of the README: `make run` (the main job) and `make test` (the whole suite).
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: run test bench install clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

## The main job: until the study server lands, the chapter 5 simulation study in quick mode.
run: $(STAMP)
	$(VENV)/bin/socnav bench social-momentum --quick --out var/study-quick

## Installs everything the tests need on a fresh machine, then runs the whole suite.
## The browser tests drive Debian's Chromium: installed here (as root) when it is missing.
test: $(STAMP)
	@if [ ! -x /usr/bin/chromium ]; then \
	  if [ "$$(id -u)" != 0 ]; then \
	    echo "make test: /usr/bin/chromium is missing; run as root, or: sudo apt-get install -y chromium" >&2; \
	    exit 1; \
	  fi; \
	  apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y chromium; \
	fi
	$(PY) -m pytest

## Speed figures (medians, ratios against baselines measured in the same run).
bench: $(STAMP)
	$(VENV)/bin/socnav bench speed

clean:
	rm -rf $(VENV) var .pytest_cache
