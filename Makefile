# sinternet — the two commands of the README:
#   make run    set everything up, then run the main job (the paper's 500-particle layer)
#   make test   set everything up, then run the test suite
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
PY     := $(BIN)/python
STAMP  := $(VENV)/.sinternet-installed
SOURCES := pyproject.toml CMakeLists.txt $(wildcard lammps_plugin/*) $(wildcard inputs/*) $(shell find python -name "*.py")
# the build requirements (the lammps wheel whose headers the plugin is built against, and the
# build backend), read from pyproject.toml: the one place where versions are pinned
PINS   := $(shell sed -n 's/^requires = \[\(.*\)\]$$/\1/p' pyproject.toml | tr ',' ' ')
RUN    ?= runs/paper500
NP     ?= 2
INTEGRATOR ?= explicit

.PHONY: all setup run test bench clean

all: test

$(PY):
	$(PYTHON) -m venv $(VENV)

# The plugin is compiled against the headers of the lammps wheel, so that wheel (and the build
# backend) go in first; then the package builds without an isolated build environment.
$(STAMP): $(PY) $(SOURCES)
	$(PY) -m pip install --quiet --disable-pip-version-check $(PINS)
	$(PY) -m pip install --quiet --disable-pip-version-check --no-build-isolation ".[test]"
	@touch $(STAMP)

setup: $(STAMP)

run: $(STAMP)
	$(BIN)/sinternet pipeline --output $(RUN) --np $(NP) --integrator $(INTEGRATOR)

test: $(STAMP)
	$(BIN)/python -m pytest -q tests

# the benchmarks (minutes; results in workflows/results/*.json, tabulated by the report)
BENCHMARKS := bench_pair bench_run bench_packing bench_analysis bench_overdamped
bench: $(STAMP)
	@for b in $(BENCHMARKS); do echo "== $$b"; $(PY) workflows/$$b.py || exit 1; done
	$(BIN)/sinternet report performance

clean:
	rm -rf build $(VENV)
