# sinternet — the two commands of the README:
#   make run    set everything up, then run the main job (the paper's 500-particle layer;
#               N=32000: a random layer of N discs at the paper's area fraction, in runs/nN)
#   make test   set everything up, then run the test suite
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
PY     := $(BIN)/python
STAMP  := $(VENV)/.sinternet-installed
SOURCES := pyproject.toml CMakeLists.txt $(wildcard lammps_plugin/*) $(wildcard inputs/*) $(shell find python -name "*.py")
PINS   := "lammps[mpi]==2025.7.22.4.0" "scikit-build-core==1.1.2"
N      ?=
RUN    ?= $(if $(N),runs/n$(N),runs/paper500)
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
	$(BIN)/sinternet pipeline --output $(RUN) --np $(NP) --integrator $(INTEGRATOR) $(if $(N),--n $(N))

test: $(STAMP)
	$(BIN)/python -m pytest -q tests

# the benchmarks (minutes; results in workflows/results/*.json, tabulated by the report)
BENCHMARKS := bench_pair bench_run bench_packing bench_analysis bench_overdamped
bench: $(STAMP)
	@for b in $(BENCHMARKS); do echo "== $$b"; $(PY) workflows/$$b.py || exit 1; done
	$(BIN)/sinternet report performance

clean:
	rm -rf build $(VENV)
