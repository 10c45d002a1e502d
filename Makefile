# birotor: the two commands a newcomer needs are `make demo` and `make test`.
# Each target does its own set-up (the idempotent bootstrap). All DDS traffic stays on
# loopback, and every run gets a ROS_DOMAIN_ID of its own unless one is given.
SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
ROOT := $(abspath $(dir $(lastword $(MAKEFILE_LIST))))
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
# A domain of this run's own (0..232 are valid for Fast DDS); override with ROS_DOMAIN_ID=N.
export ROS_DOMAIN_ID ?= $(shell echo $$(( 100 + $$$$ % 100 )))
ENV := source $(ROOT)/ros_ws/env.sh
PYTEST := python -m pytest -q -p no:cacheprovider
TEST_DIRS := birotor_node_kit/test birotor_msgs/test birotor_sim/test birotor_control/test birotor_planner/test ros_ws/src/birotor_tools/test
SCENARIO ?= ros_ws/scenarios/demo_inflight_failure.yaml

.PHONY: help setup build test lint unit demo scenarios campaign bench report clean

help:
	@echo 'make demo   - fly the main demo (in-flight propeller failure), record a bag, write the report'
	@echo 'make test   - lint and every test (unit, node over DDS, end-to-end)'
	@echo 'make setup  - bootstrap only: .venv with ROS 2 Jazzy wheels, colcon build into ros_ws/'
	@echo 'make bench  - benchmarks (physics core, in-process engine, lock-step graph, its message floor), printed numbers'
	@echo 'make scenarios - run every shipped scenario through the launcher'
	@echo 'make campaign - a small campaign (200 runs in-process): recovery table and report'

setup build:
	@bash $(ROOT)/ros_ws/tools/bootstrap.sh

lint: setup
	@$(ENV) && echo 'ruff:' && ruff check $(ROOT)

# Each package's tests run in their own pytest process (test module names may repeat).
test: setup lint
	@$(ENV) && echo "tests on ROS_DOMAIN_ID=$$ROS_DOMAIN_ID (loopback only)" && \
	  status=0 && for dir in $(TEST_DIRS); do \
	    [ -d "$(ROOT)/$$dir" ] || continue; \
	    echo "== $$dir"; \
	    (cd $(ROOT) && $(PYTEST) $$dir) || status=1; \
	  done; exit $$status

demo: setup
	@$(ENV) && cd $(ROOT) && ros2 run birotor_tools scenario $(SCENARIO)

scenarios: setup
	@$(ENV) && cd $(ROOT) && for s in ros_ws/scenarios/*.yaml; do \
	  ros2 run birotor_tools scenario $$s || exit 1; done

CAMPAIGN ?= ros_ws/campaigns/demo_envelope.yaml
campaign: setup
	@$(ENV) && cd $(ROOT) && ros2 run birotor_tools campaign $(CAMPAIGN)

bench: setup
	@$(ENV) && cd $(ROOT) && python birotor_sim/benchmark/bench_core.py && \
	  python birotor_sim/benchmark/bench_node.py && \
	  python ros_ws/tools/cases_table.py && \
	  python ros_ws/tools/bench_engine.py && \
	  python ros_ws/tools/detector_campaign.py --hours 0.05 --faults 5 && \
	  python ros_ws/tools/bench_graph.py && \
	  python ros_ws/tools/bench_floor.py && \
	  python ros_ws/tools/bench_campaign.py

clean:
	rm -rf $(ROOT)/ros_ws/build $(ROOT)/ros_ws/install $(ROOT)/ros_ws/log $(ROOT)/ros_ws/.setup-stamp
