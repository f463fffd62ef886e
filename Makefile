# The two commands of the README: `make run` (the main job) and `make test` (the whole suite).
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: run study test bench install clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

## The main job: the study server on 127.0.0.1:8000 with SQLite in var/data and the demo study
## (its videos are designed and rendered on the first run, with progress).
run: $(STAMP)
	$(VENV)/bin/socnav serve --host 127.0.0.1 --port 8000 --data-dir var/data

## The thesis' chapter 5 simulation study (200 scenarios x n = 3..6 x SM, SF, ORCA).
study: $(STAMP)
	$(VENV)/bin/socnav bench social-momentum --out var/study-social-momentum

## Installs everything the tests need on a fresh machine, then runs the whole suite.
## The browser tests drive Debian's Chromium: installed here (as root) when it is missing.
## The PostgreSQL tests need PostgreSQL's server binaries (initdb, pg_ctl, postgres): Debian's
## postgresql package, installed here (as root) when missing, without starting its system
## service (a policy-rc.d denies it while apt runs); the tests start a throwaway server of their own.
test: $(STAMP)
	@if [ ! -x /usr/bin/chromium ]; then \
	  if [ "$$(id -u)" != 0 ]; then \
	    echo "make test: /usr/bin/chromium is missing; run as root, or: sudo apt-get install -y chromium" >&2; \
	    exit 1; \
	  fi; \
	  apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y chromium; \
	fi
	@if ! ls /usr/lib/postgresql/*/bin/initdb >/dev/null 2>&1; then \
	  if [ "$$(id -u)" != 0 ]; then \
	    echo "make test: PostgreSQL's server binaries (/usr/lib/postgresql/*/bin/initdb) are missing; run as root, or: sudo apt-get install -y postgresql" >&2; \
	    exit 1; \
	  fi; \
	  policy=; \
	  if [ ! -e /usr/sbin/policy-rc.d ]; then \
	    printf '#!/bin/sh\nexit 101\n' >/usr/sbin/policy-rc.d && chmod 755 /usr/sbin/policy-rc.d && policy=1; \
	  fi; \
	  apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y postgresql; status=$$?; \
	  if [ -n "$$policy" ]; then rm -f /usr/sbin/policy-rc.d; fi; \
	  exit $$status; \
	fi
	$(PY) -m pytest

## Speed figures (medians, ratios against baselines measured in the same run).
bench: $(STAMP)
	$(VENV)/bin/socnav bench speed

clean:
	rm -rf $(VENV) var .pytest_cache
