"""Helpers of the run tests: data files from the packing presets, subprocess runs, dump frames,
and the workflows' scripts loaded as modules."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from sinternet import packing
from sinternet.lammps_env import executable, mpiexec_command, subprocess_env

REPO = Path(__file__).resolve().parents[1]
IN_SINTER = REPO / "inputs" / "in.sinter"


def load_workflow(name: str):
    """The script ``workflows/<name>.py`` as a module (its ``main`` and helpers)."""
    spec = importlib.util.spec_from_file_location(name, REPO / "workflows" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def sinternet_exe() -> str:
    return str(Path(sys.executable).parent / "sinternet")


def write_preset(name: str, path: Path, seed: int = 0) -> Path:
    """A data file of a packing preset (through the packing API)."""
    packing.write_data(packing.make_preset(name, seed=seed), path)
    return path


def write_config(path: Path, data: Path, **run) -> Path:
    """A small TOML config on an existing data file, with [run] keys."""
    lines = ["[packing]", f'data = "{data}"', "", "[run]"]
    for key, value in run.items():
        lines.append(f"{key} = {value!r}" if not isinstance(value, str) else f'{key} = "{value}"')
    path.write_text("\n".join(lines) + "\n")
    return path


def run(
    cmd: list[str], cwd: Path | None = None, timeout: float = 300, check: bool = True
) -> subprocess.CompletedProcess:
    proc = subprocess.run(
        cmd, cwd=cwd, env=subprocess_env(), capture_output=True, text=True, timeout=timeout
    )
    if check and proc.returncode != 0:
        raise AssertionError(
            f"{' '.join(map(str, cmd))} failed ({proc.returncode}):\n"
            f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
        )
    return proc


def sinternet(*args: str, np_: int = 0, **kw) -> subprocess.CompletedProcess:
    cmd = ([] if np_ == 0 else mpiexec_command(np_)) + [sinternet_exe(), *map(str, args)]
    return run(cmd, **kw)


def lmp(*args: str, np_: int = 0, **kw) -> subprocess.CompletedProcess:
    cmd = ([] if np_ == 0 else mpiexec_command(np_)) + [executable("lmp"), *map(str, args)]
    return run(cmd, **kw)


def lmp_in_sinter(variables: dict, *args: str, np_: int = 0, **kw) -> subprocess.CompletedProcess:
    """``lmp -in inputs/in.sinter -var NAME VALUE ... ARGS`` (``variables``: NAME -> VALUE)."""
    pairs = [str(x) for name, value in variables.items() for x in ("-var", name, value)]
    return lmp("-in", IN_SINTER, *pairs, *args, np_=np_, **kw)


def frames(path: Path) -> list[tuple[int, np.ndarray, list[str]]]:
    """All frames of a dump (per-atom or local): (timestep, rows as floats, column names)."""
    out = []
    lines = Path(path).read_text().splitlines()
    k = 0
    while k < len(lines):
        if lines[k].startswith("ITEM: TIMESTEP"):
            step = int(lines[k + 1])
            n = int(lines[k + 3])
            header = lines[k + 8]
            cols = header.split()[2:]
            rows = lines[k + 9 : k + 9 + n]
            data = np.array([r.split() for r in rows], dtype=float).reshape(n, len(cols))
            out.append((step, data, cols))
            k += 9 + n
        else:
            k += 1
    return out


def frame_positions(run_dir: Path, k: int) -> np.ndarray:
    """Positions (x, y) sorted by id of frame k of atoms.dump."""
    step, data, cols = frames(Path(run_dir) / "atoms.dump")[k]
    order = np.argsort(data[:, cols.index("id")])
    return data[order][:, [cols.index("x"), cols.index("y")]]


def last_positions(run_dir: Path) -> np.ndarray:
    """Positions (x, y) sorted by id of the last frame of atoms.dump."""
    return frame_positions(run_dir, -1)


def thermo(run_dir: Path) -> np.ndarray:
    return np.loadtxt(Path(run_dir) / "thermo.dat", comments="#", ndmin=2)


def no_traceback(text: str) -> bool:
    return "Traceback" not in text


__all__ = [
    "REPO",
    "IN_SINTER",
    "write_preset",
    "write_config",
    "run",
    "sinternet",
    "lmp",
    "frames",
    "frame_positions",
    "last_positions",
    "thermo",
    "no_traceback",
    "os",
]
