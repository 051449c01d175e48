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
# What `make run` (and demo, bench, sweep) needs: the project and its
# dependencies. `make test` adds the test and dask extras.
STAMP := $(VENV)/.installed
TEST_STAMP := $(VENV)/.installed-test
# Modules a flight imports: sim.video.render loads imageio when it writes the MP4,
# and numba loads about 200 more of its own when the first kernel runs.
FLIGHT_IMPORTS := import sim.run, imageio.v2, imageio_ffmpeg, numba; numba.njit(lambda: 0)()

.PHONY: run test test-slow test-all bench sweep demo clean

$(PY):
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null || \
		{ echo "error: need Python 3.11 or later, found '$(PYTHON)'; run make PYTHON=/path/to/python3.11" >&2; exit 2; }
	$(PYTHON) -m venv $(VENV)

# pip byte-compiles every installed module (about 10 s, scipy's and
# matplotlib's thousands); --no-compile and then compiling what a flight
# imports costs about 1 s. The bundled pip of Python 3.11 (22.3 or later)
# installs editable pyproject projects, so it is upgraded only when older.
$(STAMP): pyproject.toml | $(PY)
	$(PY) -c 'import pip, sys; sys.exit(int(pip.__version__.split(".")[0]) < 22)' || $(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet --no-compile -e .
	PYTHONDONTWRITEBYTECODE= $(PY) -c '$(FLIGHT_IMPORTS)'
	touch $(STAMP)

# The extras, then the byte code of everything (the tests import most of it).
$(TEST_STAMP): $(STAMP)
	$(PY) -m pip install --quiet -e '.[test,dask]'
	$(PY) -m compileall -q -j 0 $$($(PY) -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])') >/dev/null
	touch $(TEST_STAMP)

run: $(STAMP)
	$(PY) -m sim.run --world battlefield

demo: $(STAMP)
	$(PY) -m benchmarks.demo

test: $(TEST_STAMP)
	$(PY) -m pytest -q -m "not slow"

test-slow: $(TEST_STAMP)
	$(PY) -m pytest -q -m slow

test-all: $(TEST_STAMP)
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
