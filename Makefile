# Two commands for a newcomer: `make run` and `make test`.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: run test test-slow test-all bench sweep demo clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,dask]'
	touch $(STAMP)

run: $(STAMP)
	$(PY) -m sim.run --world battlefield

demo: $(STAMP)
	$(PY) -m benchmarks.demo

test: $(STAMP)
	$(PY) -m pytest -q -m "not slow"

test-slow: $(STAMP)
	$(PY) -m pytest -q -m slow

test-all: $(STAMP)
	$(PY) -m pytest -q

bench: $(STAMP)
	$(PY) -m benchmarks.iteration_time
	$(PY) -m benchmarks.diffusion_sweep
	$(PY) -m benchmarks.paper
	$(PY) -m benchmarks.vehicle
	$(PY) -m benchmarks.sensor
	$(PY) -m benchmarks.flight
	$(PY) -m benchmarks.sweep --file benchmarks/sweeps/grid200.toml

sweep: $(STAMP)
	$(PY) -m benchmarks.sweep --file benchmarks/sweeps/grid200.toml

clean:
	rm -rf $(VENV) results build *.egg-info
