# The two commands of the README: `make run` (the main job) and `make test` (the whole suite).
# Both install from the lock files in requirements/ (every package pinned, with hashes):
# run.txt is what the server needs, test.txt adds the test and optional extras.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
LOCKS  := requirements/run.txt requirements/test.txt
STAMP_RUN  := $(VENV)/.installed-run
STAMP_TEST := $(VENV)/.installed-test
# pip-install flags: the lock's hashes are checked; nothing is resolved at install time.
PIP_LOCKED := -m pip install -q --require-hashes --no-deps
LOCK_VENV  := .venv-lock

.PHONY: run study test check bench install install-test lock clean

# A change of either lock (or of pyproject.toml) builds the environment afresh, so nothing of an
# older lock stays behind.
$(STAMP_RUN): $(LOCKS) pyproject.toml
	rm -rf $(VENV)
	$(PYTHON) -m venv $(VENV)
	$(PY) $(PIP_LOCKED) -r requirements/run.txt
	$(PY) -m pip install -q --no-deps --no-build-isolation -e .
	touch $@

$(STAMP_TEST): $(STAMP_RUN)
	$(PY) $(PIP_LOCKED) -r requirements/test.txt
	touch $@

## What the server needs (the runtime lock).
install: $(STAMP_RUN)

## Everything: the runtime, the tests and the optional extras (torch CPU, Ray, PostgreSQL driver).
install-test: $(STAMP_TEST)

## The main job: the study server on 127.0.0.1:8000 with SQLite in var/data and the demo study
## (its videos are designed and rendered on the first run, with progress).
run: $(STAMP_RUN)
	$(VENV)/bin/socnav serve --host 127.0.0.1 --port 8000 --data-dir var/data

## The thesis' chapter 5 simulation study (200 scenarios x n = 3..6 x SM, SF, ORCA).
study: $(STAMP_RUN)
	$(VENV)/bin/socnav bench social-momentum --out var/study-social-momentum

## Installs everything the tests need on a fresh machine, then runs the whole suite.
## The browser tests drive Debian's Chromium: installed here (as root) when it is missing.
## The PostgreSQL tests need PostgreSQL's server binaries (initdb, pg_ctl, postgres): Debian's
## postgresql package, installed here (as root) when missing, without starting its system
## service (a policy-rc.d denies it while apt runs); the tests start a throwaway server of their own.
test: $(STAMP_TEST)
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

## The fast tier for the edit loop: everything but the slow, browser and PostgreSQL tests.
check: $(STAMP_TEST)
	$(PY) -m pytest -m "not slow and not browser and not postgres"

## Speed figures (medians, ratios against baselines measured in the same run).
bench: $(STAMP_RUN)
	$(VENV)/bin/socnav bench speed

## Refreshes the locks from pyproject.toml's ranges with pip-tools (pinned in requirements/lock-tools.txt).
## Existing pins are kept where they still fit; UPGRADE=1 moves every package to its newest release,
## UPGRADE_PACKAGE=name (repeatable: "numpy scipy") only those. The runtime lock is resolved from the
## test lock's pins, so a package in both has one version.
lock:
	test -x $(LOCK_VENV)/bin/pip-compile || { $(PYTHON) -m venv $(LOCK_VENV) && \
	  $(LOCK_VENV)/bin/python $(PIP_LOCKED) -r requirements/lock-tools.txt; }
	$(LOCK_VENV)/bin/pip-compile -q $(LOCK_FLAGS) --extra test -o requirements/test.txt pyproject.toml
	cp requirements/test.txt requirements/run.txt
	$(LOCK_VENV)/bin/pip-compile -q $(LOCK_FLAGS) -o requirements/run.txt pyproject.toml

LOCK_FLAGS = --allow-unsafe --generate-hashes --strip-extras --no-emit-find-links --no-emit-index-url \
	--all-build-deps $(if $(UPGRADE),--upgrade) $(foreach p,$(UPGRADE_PACKAGE),--upgrade-package $(p))

clean:
	rm -rf $(VENV) $(LOCK_VENV) var .pytest_cache
