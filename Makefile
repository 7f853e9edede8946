# sinternet — the two commands of the README:
#   make run    set everything up, then run the main job (the paper's layer, both integrators;
#               N=32000: a random layer of N discs at the paper's area fraction, in runs/nN,
#               with the inertia-free integrator and its contact events solved inside the
#               step (OD_EVENTS=step for the fix's step rule; OD_TOL=1e-8 resolves the rim's
#               near-mechanisms up to ~8 000 discs, OD_PRECOND=factor makes that cheap),
#               or INTEGRATOR=explicit)
#   make test   set everything up, then run the test suite
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
PY     := $(BIN)/python
STAMP  := $(VENV)/.sinternet-installed
SOURCES := pyproject.toml CMakeLists.txt $(wildcard lammps_plugin/*) $(wildcard inputs/*) $(shell find python -name "*.py") \
           workflows/pyproject.toml $(wildcard workflows/sinternet_studies/*.py)
# the build requirements (the lammps wheel whose headers the plugin is built against, and the
# build backend), read from pyproject.toml: the one place where versions are pinned
PINS   := $(shell sed -n 's/^requires = \[\(.*\)\]$$/\1/p' pyproject.toml | tr ',' ' ')
N      ?=
INTEGRATOR ?= overdamped
# make run N=...: contact events inside the step (far fewer steps on large layers)
OD_EVENTS ?= implicit
# make run N=... OD_TOL=1e-8: the CG tolerance of the overdamped run (default: the driver's)
OD_TOL ?=
# make run N=... OD_PRECOND=factor: the exact-factorisation preconditioner (any NP)
OD_PRECOND ?=
RUN    ?= $(if $(N),runs/n$(N),runs/paper500)
NP     ?= 2

.PHONY: all setup run test lint bench clean

all: test

$(PY):
	$(PYTHON) -m venv $(VENV)

# The plugin is compiled against the headers of the lammps wheel, so that wheel (and the build
# backend) go in first; then the package builds without an isolated build environment, and the
# studies (sinternet_studies, in workflows/: not part of the core package) beside it.
$(STAMP): $(PY) $(SOURCES)
	$(PY) -m pip install --quiet --disable-pip-version-check $(PINS)
	$(PY) -m pip install --quiet --disable-pip-version-check --no-build-isolation ".[test]"
	$(PY) -m pip install --quiet --disable-pip-version-check --no-build-isolation --no-deps ./workflows
	@touch $(STAMP)

setup: $(STAMP)

# The main job: the paper's layer to 5e6 s with explicit DEM (the paper's method) and with the
# inertia-free integrator, both analysed, refined and drawn, then the 50-particle benchmarks and
# the claims table (printed; also $(RUN)/claims.md and claims.json). Finished parts are reused.
run: $(STAMP)
ifeq ($(N),)
	@echo "== [1/3] explicit DEM (dt = 1 s, mass by the stability guard) -> $(RUN)/explicit"
	$(BIN)/sinternet pipeline --output $(RUN)/explicit --np $(NP) --integrator explicit
	@echo "== [2/3] inertia-free integrator (fix sinter/overdamped) -> $(RUN)/overdamped"
	$(BIN)/sinternet pipeline --output $(RUN)/overdamped --np $(NP) --integrator overdamped
	@echo "== [3/3] Fig. 1/2 benchmarks, figures and the claims table -> $(RUN)/claims.md"
	$(BIN)/sinternet report paper --run $(RUN) --output $(RUN)
else
	$(BIN)/sinternet pipeline --output $(RUN) --np $(NP) --integrator $(INTEGRATOR) --n $(N) \
	    $(if $(filter overdamped,$(INTEGRATOR)),--od-events $(OD_EVENTS)) \
	    $(if $(and $(OD_TOL),$(filter overdamped,$(INTEGRATOR))),--od-tol $(OD_TOL)) \
	    $(if $(and $(OD_PRECOND),$(filter overdamped,$(INTEGRATOR))),--od-precond $(OD_PRECOND))
endif

test: $(STAMP)
	$(BIN)/python -m pytest -q tests

# style: ruff (lint and format, [tool.ruff] of pyproject.toml) for Python, clang-format
# (.clang-format) for the plugin
lint: $(STAMP)
	$(BIN)/ruff check python tests workflows
	$(BIN)/ruff format --check python tests workflows
	$(BIN)/clang-format --dry-run --Werror lammps_plugin/*.h lammps_plugin/*.cpp

# the benchmarks (minutes; results in workflows/results/*.json, tabulated by the report)
BENCHMARKS := bench_pair bench_run bench_packing bench_analysis bench_overdamped
bench: $(STAMP)
	@for b in $(BENCHMARKS); do echo "== $$b"; $(PY) workflows/$$b.py || exit 1; done
	$(BIN)/sinternet report performance

clean:
	rm -rf build $(VENV)
