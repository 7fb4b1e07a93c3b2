# Quick start: `make demo` and `make test` on a fresh Debian with Python 3.11.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
# e.g. make demo DEMO_ARGS=--realtime: the run is served live and the view's URL printed
DEMO_ARGS ?=

.PHONY: demo test bench clean colcon

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/ei-forage demo $(DEMO_ARGS)

test: $(STAMP)
	$(PY) -m pytest -q

bench: $(STAMP)
	$(PY) scripts/bench_headless.py

colcon: $(STAMP)
	cd ros2_ws && ../$(VENV)/bin/colcon build --symlink-install

clean:
	rm -rf $(VENV) ros2_ws/build ros2_ws/install ros2_ws/log
