# Quick start: `make demo` and `make test` on a fresh Debian with Python 3.11.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
# e.g. make demo DEMO_ARGS=--realtime: the run is served live and the view's URL printed
DEMO_ARGS ?=

.PHONY: demo test test-fast bench clean colcon

# One line a step; pip's and the build's output go to $(LOG), shown only when a step fails.
LOG    := $(VENV)/install.log
QUIET  = >>$(LOG) 2>&1 || { tail -n 40 $(LOG); echo "make: failed; the whole log: $(LOG)"; exit 1; }

# Step 4 also writes the project's own modules' bytecode (__pycache__, ignored by git): an
# editable install has none, and where PYTHONDONTWRITEBYTECODE is set (as on our CI host)
# every process would compile them from source again, about 0.07 s of each start
# (docs/benchmarks.md, "Where the suite's time goes on this host").
$(STAMP): pyproject.toml
	@echo "[1/4] creating the virtual environment $(VENV)"
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	@: > $(LOG)
	@echo "[2/4] upgrading pip"
	@$(PY) -m pip install --quiet --upgrade pip $(QUIET)
	@echo "[3/4] installing ei-foraging and its pinned dependencies (a few minutes the first time; log: $(LOG))"
	@$(PY) -m pip install --quiet -e '.[test]' $(QUIET)
	@echo "[4/4] compiling the numba kernels of every world and path, once, on two cores where there are (about a minute; docs/benchmarks.md)"
	@$(PY) -m compileall -q src $(QUIET)
	@$(PY) -m ei_sim.warmup $(QUIET)
	@touch $(STAMP)

demo: $(STAMP)
	@echo "running the demo: ei-forage demo $(DEMO_ARGS)"
	@$(VENV)/bin/ei-forage demo $(DEMO_ARGS)

# numba's on-disk cache is keyed by each source file's path and time, so a fresh checkout
# compiles the kernels again: one short headless trial and one short ROS graph compile the
# default world's first, in one process each, before the suite's tests would compile them in
# several processes at once (docs/benchmarks.md, "The test suite")
#
# Three tiers: the tests that start no ROS 2 participant, namespace or browser run on
# TEST_JOBS pytest-xdist workers (each test in its own temporary folder, nothing shared);
# then the ROS 2, network-namespace and browser tests on TEST_JOBS_GRAPH workers (each
# worker picks its ROS domains in a slice of its own, each test's namespaces are its own;
# about a third of their time is waiting for a timeout or a peer: three workers took
# 298-301 s against 396-419 s on two, but a fresh idle clone on three then failed a robot
# host test, not yet understood, so two stay the default; docs/benchmarks.md, "The
# kernels' warm-up on two cores, tier 2 on three workers"); last, serially, the few
# marked `alone` (they watch /dev/shm or time the graph, so they get the machine to
# themselves).  Every tier always runs; `make test` fails if any did.  Each tier ends with
# its ten slowest tests (--durations), where a suite that got slower shows why.
TEST_JOBS ?= 2
TEST_JOBS_GRAPH ?= 2
test: $(STAMP)
	@$(VENV)/bin/ei-forage sim --robots 3 --duration 5 >/dev/null
	@$(VENV)/bin/ei-forage launch --robots 3 --duration 5 >/dev/null
	@rc=0; \
	echo "pytest, tier 1 of 3: no ROS 2 (-n $(TEST_JOBS))"; \
	$(PY) -m pytest -q --durations=10 -n $(TEST_JOBS) -m "not (ros or netns or browser)" || rc=$$?; \
	echo "pytest, tier 2 of 3: ROS 2, network namespaces, browser (-n $(TEST_JOBS_GRAPH))"; \
	$(PY) -m pytest -q --durations=10 -n $(TEST_JOBS_GRAPH) -m "(ros or netns or browser) and not alone" || rc=$$?; \
	echo "pytest, tier 3 of 3: the tests that need the machine alone (serial)"; \
	$(PY) -m pytest -q --durations=10 -m "alone" || rc=$$?; \
	exit $$rc

# the pure tier, the inner loop (no ROS, namespaces, browser, fuzz or whole-trial tests), on
# TEST_JOBS workers like tier 1; `make test` still runs everything
test-fast: $(STAMP)
	$(PY) -m pytest -q -n $(TEST_JOBS) -m "not (ros or netns or browser or fuzz or slow)"

bench: $(STAMP)
	$(PY) scripts/bench_headless.py

colcon: $(STAMP)
	cd ros2_ws && ../$(VENV)/bin/colcon build --symlink-install

clean:
	rm -rf $(VENV) ros2_ws/build ros2_ws/install ros2_ws/log
