"""Creating LAMMPS instances with the plugin loaded (serial or under MPI).

The ``lammps`` wheel links ``liblammps.so`` against ``libmpi.so.12`` of the ``mpich`` wheel but
does not put it on the loader path; importing :mod:`mpi4py.MPI` first loads that library (and
initialises MPI), after which ``lammps.lammps`` can be created.  Always go through
:func:`new_lammps`.
"""

from __future__ import annotations

import os
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path

from . import load_plugin


def mpi_comm():
    """``MPI.COMM_WORLD`` (imports mpi4py, which loads the MPICH library of the wheel)."""
    from mpi4py import MPI

    return MPI.COMM_WORLD


def new_lammps(cmdargs: Sequence[str] = ("-log", "none", "-screen", "none"), comm=None):
    """A ``lammps.lammps`` instance on ``comm`` (default COMM_WORLD) with sinter/coble loaded."""
    world = comm if comm is not None else mpi_comm()
    from lammps import lammps

    lmp = lammps(cmdargs=list(cmdargs), comm=world)
    load_plugin(lmp)
    return lmp


def executable(name: str) -> str:
    """Path of ``lmp`` or ``mpiexec`` next to the running interpreter (the project's venv)."""
    here = Path(sys.executable).parent / name
    if here.exists():
        return str(here)
    found = shutil.which(name)
    if found is None:
        raise FileNotFoundError(f"'{name}' not found next to {sys.executable} or on PATH")
    return found


def mpiexec_command(n: int) -> list[str]:
    """The command prefix that starts ``n`` MPI ranks with the wheel's MPICH."""
    return [executable("mpiexec"), "-n", str(n)]


def subprocess_env() -> dict[str, str]:
    """Environment for child ``lmp``/``mpiexec`` processes (OpenMP threads pinned to 1)."""
    env = dict(os.environ)
    env.setdefault("OMP_NUM_THREADS", "1")
    return env
