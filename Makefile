# The two commands of the README: `make run` and `make test`. Each sets up what is missing first.
SHELL := /bin/bash
.DEFAULT_GOAL := help
PYTEST_ARGS ?=
# Per-test limit (s): a hung ROS process fails its test instead of the run.
TEST_TIMEOUT ?= 600
# pytest-xdist workers, each on a ROS domain of its own (tests/conftest.py); 0: one process. Each file
# runs on one worker, and the whole-mission files (conftest.MISSION_FILES) run one after the other on
# one worker, first (conftest.pytest_xdist_make_scheduler): two graph missions side by side cost more
# than in turn. Two on this 2-core machine:
# the graph missions leave a core partly idle in their lockstep waits (README, Tests).
TEST_WORKERS ?= 2
# No worker restarts: a worker the test watchdog ends (a hung test) would otherwise be replaced and
# handed the same file again, up to 4 x workers times.
XDIST = $(if $(filter-out 0,$(TEST_WORKERS)),-n $(TEST_WORKERS) --dist loadfile --no-loadscope-reorder --max-worker-restart 0)

.PHONY: help setup run test test-fast bench sweep lint clean distclean

help:
	@echo "make run    set up if needed, then run the mission (bringup) into runs/<timestamp>"
	@echo "make test   set up if needed, then run every test (fails on a skip not in tests/conftest.py EXPECTED_SKIPS)"
	@echo "make test-fast  set up if needed, then run the unit tests only (no ROS process, no mission)"
	@echo "make setup  create .venv, install pinned ROS 2 Jazzy wheels and tools, colcon build, write env.sh"
	@echo "make bench  set up, then run the benchmarks"
	@echo "make sweep  set up, then run a parameter study: make sweep ARGS=\"STUDY.yaml --out DIR\""
	@echo "make lint   ruff check"
	@echo "make clean  remove build products and env.sh (keeps .venv); distclean also removes .venv"

setup:
	@scripts/setup.sh

run: setup
	@scripts/run_mission.sh $(ARGS)

test: setup
	@. ./env.sh && python -m pytest tests -q $(XDIST) --timeout=$(TEST_TIMEOUT) $(PYTEST_ARGS)

# The kinds are the markers of tests/conftest.py: unit, mission, ros, e2e (a test's heaviest marker is
# its kind); test-fast runs the unit tests: no child process, no mission, no ROS.
test-fast: setup
	@. ./env.sh && python -m pytest tests -q -m "not mission and not ros and not e2e" $(XDIST) --timeout=$(TEST_TIMEOUT) $(PYTEST_ARGS)

bench: setup
	@. ./env.sh && ros2 run bore_tools bench $(ARGS)

sweep: setup
	@. ./env.sh && ros2 run bore_tools sweep $(ARGS)

lint: setup
	@. ./env.sh && ruff check .

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log env.sh .venv/.stamps/colcon-*

distclean: clean
	rm -rf .venv
