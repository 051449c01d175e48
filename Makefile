# Two commands for a newcomer: `make run` and `make test`.
# The interpreter of .venv: PYTHON if given (make PYTHON=/path/to/python3.11),
# else the first of these on PATH. pybullet 3.2.7 publishes Linux wheels for
# CPython 3.11 (and older, below our floor); on 3.12+ pip builds it from source.
PYTHON_CANDIDATES := python3.11 python3.12 python3.13 python3
ifndef PYTHON
PYTHON := $(firstword $(foreach p,$(PYTHON_CANDIDATES),$(shell command -v $(p) 2>/dev/null)))
endif
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: run test test-slow test-all bench sweep demo clean

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null || \
		{ echo "error: need Python 3.11 or later, found '$(PYTHON)'; run make PYTHON=/path/to/python3.11" >&2; exit 2; }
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
