# Set-up and main commands. Needs only Python 3.11 (python3) on the machine.
PYTHON ?= python3
VENV   ?= .venv
# The pins: requirements.txt is ROS 2 Jazzy; REQ=requirements-kilted.txt (with
# another VENV) gives the Kilted alternative.
REQ    ?= requirements.txt
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip
PKGS   := src/cnc_interp src/cnc_axis_drive src/cnc_analysis src/cnc_bringup
ARGS   ?=

.PHONY: all setup run batch test test-kilted bench clean

all: run

$(PY):
	$(PYTHON) -m venv $(VENV)

# A venv is made from one set of pins: when they change it is made anew, so
# that the wheels of two ROS distributions never share one site-packages.
$(VENV)/.deps: $(REQ) | $(PY)
	@if [ -f $@ ]; then echo "$(REQ) changed: making $(VENV) anew"; rm -rf $(VENV); $(PYTHON) -m venv $(VENV); fi
	$(PIP) install --quiet --upgrade pip==25.3
	$(PIP) install --quiet -r $(REQ)
	touch $@

# Non-editable install: puts the ament index markers, package.xml and presets
# into $(VENV)/share, then the ros2-run launchers into $(VENV)/lib/<pkg>/.
setup: $(VENV)/.deps
	rm -rf $(addsuffix /build,$(PKGS))
	$(PIP) install --quiet --no-deps --no-build-isolation --force-reinstall $(PKGS)
	$(PY) -m cnc_bringup.ament_layout > /dev/null

# The main job: the node graph on the paper's 44 mm circle at 2000 mm/min on
# the paper machine; output in runs/<date>-<time>-paper/ (bag, summary, report).
run: setup
	AMENT_PREFIX_PATH=$(abspath $(VENV)) $(VENV)/bin/cnc-sim $(ARGS)

# The same job as a batch simulation, without ROS.
batch: setup
	$(VENV)/bin/cnc-batch $(ARGS)

test: setup
	$(PY) -m pytest -q tests $(ARGS)

# The ROS-facing tests (nodes, graph, namespaces, bags, launch, lifetimes, two
# hosts) on ROS 2 Kilted, in a venv of its own; docs/ros.md has the last counts.
ROS_TESTS := tests/test_graph_inprocess.py tests/test_node_params.py tests/test_namespaces.py \
	tests/test_bag_play.py tests/test_rely_lifetime.py tests/test_bag_metadata.py tests/test_rely_run_id.py \
	tests/test_launch.py tests/test_ros2run_layout.py tests/test_two_hosts.py \
	tests/test_live_graph.py tests/test_use_sim_time.py tests/test_stop_by_hand.py tests/test_bag_layout.py
test-kilted:
	$(MAKE) setup REQ=requirements-kilted.txt VENV=.venv-kilted
	.venv-kilted/bin/python -m pytest -q $(ROS_TESTS) $(ARGS)

bench: setup
	$(PY) bench/core_speed.py
	$(PY) bench/graph_speed.py
	$(PY) bench/sweep_speed.py
	$(PY) bench/planner.py

clean:
	rm -rf $(VENV) build src/*/build src/*/*.egg-info
