# Set-up and main commands. Needs only Python 3.11 (python3) on the machine.
PYTHON ?= python3
VENV   ?= .venv
# The pins: requirements.txt is ROS 2 Jazzy; REQ=requirements-kilted.txt (with
# another VENV) gives the Kilted alternative.
REQ    ?= requirements.txt
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip
PKGS   := $(patsubst %/setup.py,%,$(sort $(wildcard src/*/setup.py)))
ARGS   ?=

.PHONY: all setup run batch test test-fast lint test-kilted bench clean

all: run

$(PY):
	$(PYTHON) -m venv $(VENV)

# A venv is made from one set of pins: when they change it is made anew, so
# that the wheels of two ROS distributions never share one site-packages.
# pip compiles the installed modules to bytecode one file at a time; without
# it, and compileall on every core afterwards, the same venv takes 40 s
# instead of 65 s (2026-12-24, 2 cores, load about 1).
$(VENV)/.deps: $(REQ) | $(PY)
	@if [ -f $@ ]; then echo "$(REQ) changed: making $(VENV) anew"; rm -rf $(VENV); $(PYTHON) -m venv $(VENV); fi
	$(PIP) install --quiet --upgrade pip==25.3
	$(PIP) install --quiet --no-compile -r $(REQ)
	$(PY) -m compileall -q -j 0 $$($(PY) -c 'import sysconfig; print(sysconfig.get_path("purelib"))') > /dev/null
	touch $@

# Non-editable install: puts the ament index markers, package.xml and presets
# into $(VENV)/share, then the ros2-run launchers into $(VENV)/lib/<pkg>/.
# Done again only when a file under src/ changed (the stamp .installed).
SRC_FILES := $(shell find src \( -name build -o -name '*.egg-info' -o -name __pycache__ \) -prune -o -type f -print)
$(VENV)/.installed: $(VENV)/.deps $(SRC_FILES)
	rm -rf $(addsuffix /build,$(PKGS))
	$(PIP) install --quiet --no-deps --no-build-isolation --force-reinstall $(PKGS)
	$(PY) -m cnc_bringup.ament_layout > /dev/null
	touch $@

setup: $(VENV)/.installed

# The main job: the node graph on the paper's 44 mm circle at 2000 mm/min on
# the paper machine; output in runs/<date>-<time>-paper/ (bag, summary, report).
run: setup
	AMENT_PREFIX_PATH=$(abspath $(VENV)) $(VENV)/bin/cnc-sim $(ARGS)

# The same job as a batch simulation, without ROS.
batch: setup
	$(VENV)/bin/cnc-batch $(ARGS)

# pytest keeps the test modules it has rewritten (its assertion messages) as
# bytecode beside them, also where the environment says PYTHONDONTWRITEBYTECODE:
# collecting the suite again then takes 7.5 s instead of 16.5 s per worker.
PYTEST := PYTHONDONTWRITEBYTECODE= $(PY) -m pytest

# The whole suite on every core (pytest-xdist; each worker has its own ROS domain),
# with one worker more than there are cores: a graph test spends part of its time
# waiting (process start-up, DDS discovery and leases, a stall timeout), and the
# extra worker fills it. On 2 cores: 204 s with 3 workers, 230 s with 2
# (2026-12-24 22:34-22:44 UTC, load 0.35-0.52 at the start).
WORKERS := $(shell echo $$(( $$(nproc) + 1 )))
test: setup lint
	$(PYTEST) -q -n $(WORKERS) tests $(ARGS)

# The fast lane for development: no node graph, no LinuxCNC oracle, nothing slow.
test-fast: setup
	$(PYTEST) -q -n 2 -m "not graph and not oracle and not slow" tests $(ARGS)

# Habits: ruff (lint and format) and mypy, configured in pyproject.toml.
lint: setup
	$(VENV)/bin/ruff check src tests bench
	$(VENV)/bin/ruff format --check src
	$(VENV)/bin/mypy

# The ROS-facing tests (marker ros: nodes, graph, namespaces, bags, launch,
# lifetimes, two hosts) on ROS 2 Kilted, in a venv of its own; docs/ros.md has the last counts.
test-kilted:
	$(MAKE) setup REQ=requirements-kilted.txt VENV=.venv-kilted
	PYTHONDONTWRITEBYTECODE= .venv-kilted/bin/python -m pytest -q -n 2 -m ros tests $(ARGS)

bench: setup
	$(PY) bench/core_speed.py
	$(PY) bench/graph_speed.py
	$(PY) bench/sweep_speed.py
	$(PY) bench/planner.py

clean:
	rm -rf $(VENV) build src/*/build src/*/*.egg-info
