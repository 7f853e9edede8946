"""The one way to run ``in.sinter`` from Python: a LAMMPS instance on every MPI rank.

:class:`Simulation` opens ``in.sinter`` (the very script of ``lmp -in inputs/in.sinter``,
shipped inside the package) with its variables given as ``-var`` arguments and ``run=no``, then
issues the steps itself as ``run N upto`` chunks (``pre no post no`` after the first), which
LAMMPS integrates bitwise like one ``run``.  :func:`lammps_variables` turns a run configuration
into those variables.  ``sinternet run`` (:mod:`sinternet.driver`), the dense re-runs of
``sinternet refine`` and the studies all run through it.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from sinternet.config import Config
from sinternet.errors import UserError

#: The data file of a run directory (``sinternet run`` writes the packing there).
DATA_NAME = "packing.data"


def script_path() -> Path:
    """The ``in.sinter`` shipped in the package (a copy of ``inputs/in.sinter``)."""
    path = Path(str(resources.files("sinternet") / "in.sinter"))
    if not path.is_file():  # pragma: no cover - broken install
        raise UserError(f"in.sinter is missing from the installed package ({path}); reinstall")
    return path


# ---------------------------------------------------------------------------------------------
# MPI helpers
# ---------------------------------------------------------------------------------------------
def world(comm=None):
    if comm is not None:
        return comm
    from .lammps_env import mpi_comm

    return mpi_comm()


def root_call(comm, fn: Callable[[], Any]) -> Any:
    """Run ``fn`` on rank 0 and broadcast its result, or its UserError, to every rank."""
    result, error = None, None
    if comm.rank == 0:
        try:
            result = fn()
        except UserError as exc:
            error = str(exc)
        except Exception as exc:  # a bug: still do not leave the other ranks waiting
            error = f"{type(exc).__name__}: {exc}"
    result, error = comm.bcast((result, error), root=0)
    if error is not None:
        raise UserError(error)
    return result


# ---------------------------------------------------------------------------------------------
# The run
# ---------------------------------------------------------------------------------------------
class Simulation:
    """One LAMMPS instance running in.sinter on ``comm`` (every rank holds one)."""

    def __init__(self, comm, variables: dict[str, Any]):
        from .lammps_env import new_lammps

        self.comm = comm
        args = ["-log", "none", "-screen", "none", "-nocite"]
        for key, value in variables.items():
            args += ["-var", key, str(value)]
        self.variables = variables
        try:
            self.lmp = new_lammps(args, comm=comm)
        except Exception as exc:
            raise UserError(f"LAMMPS could not start: {exc}") from None
        try:
            self.lmp.file(str(script_path()))
        except Exception as exc:
            self.close()
            raise UserError(
                f"LAMMPS stopped while setting up in.sinter: {lammps_message(exc)}"
                f" (see {variables.get('out')}/log.lammps)"
            ) from None
        self.first = True

    def close(self) -> None:
        if getattr(self, "lmp", None) is not None:
            self.lmp.close()
            self.lmp = None

    @property
    def step(self) -> int:
        return int(self.lmp.extract_global("ntimestep"))

    @property
    def time(self) -> float:
        return float(self.lmp.extract_global("atime"))

    @property
    def dt(self) -> float:
        """The current time step (the overdamped fix changes it when adaptive)."""
        return float(self.lmp.extract_global("dt"))

    @property
    def move_limit(self) -> float:
        """The largest move of a particle in one step that in.sinter's guard allows, m."""
        return float(self.lmp.extract_variable("move_limit"))

    def run_to(self, step: int) -> None:
        pre = "yes" if self.first else "no"
        self.lmp.command(f"run {step} upto pre {pre} post no")
        self.first = False

    def state(self) -> dict[str, np.ndarray]:
        """Per-atom arrays ordered by id, on every rank (a collective gather)."""
        lmp = self.lmp

        def get(name, count, kind=1):
            return np.array(np.ctypeslib.as_array(lmp.gather_atoms(name, kind, count)))

        n = int(lmp.get_natoms())
        return {
            "ids": np.arange(1, n + 1),
            "x": get("x", 3).reshape(n, 3),
            "v": get("v", 3).reshape(n, 3),
            "f": get("f", 3).reshape(n, 3),
            "radius": get("radius", 1),
            "mass": get("rmass", 1),
        }


def lammps_message(exc: Exception) -> str:
    text = str(exc).strip()
    text = text.replace("ERROR: ", "").replace("ERROR on proc 0: ", "")
    return " ".join(text.split())


def lammps_variables(cfg: Config, out: Path, mass: float, restart: Path | None) -> dict[str, Any]:
    r, m = cfg.run, cfg.material
    v: dict[str, Any] = {
        "dt": repr(r.dt),
        "tend": repr(r.tend),
        "mass": repr(float(mass)),
        "dump_every": r.resolved_dump_every(),
        "thermo_every": r.resolved_dump_every(),
        "restart_every": r.resolved_restart_every(),
        "out": str(out),
        "integrator": r.integrator,
        "temperature": repr(m.temperature),
        "eta": repr(m.eta),
        "dDb0": repr(m.dDb0),
        "Qb": repr(m.Qb),
        "gamma": repr(m.gamma),
        "omega": repr(m.omega),
        "amin": repr(r.resolved_amin()),
        "skin": repr(r.skin),
        "run": "no",
        "od_tol": repr(r.od_tol),
        "od_adaptive": repr(r.od_adaptive),
        "od_hfloor": repr(r.od_hfloor),
        "od_events": r.od_events,
        "od_precond": r.od_precond,
        "frames": r.frames,
    }
    if restart is None:
        v["data"] = str(out / DATA_NAME)
    else:
        v["restart"] = str(restart)
    return v


def check_no_spaces(out: Path) -> None:
    if any(ch.isspace() for ch in str(out)):
        raise UserError(f"the output path may not contain spaces (LAMMPS splits words): {out}")
