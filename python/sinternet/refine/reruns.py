"""Pass 2 of ``sinternet refine``: re-run a window of a run with dense dumps.

The dense schedule and the start of a re-run: the docstring of :mod:`sinternet.refine`.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time as _time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sinternet import driver
from sinternet.config import Config, load_config
from sinternet.errors import UserError
from sinternet.refine.common import DEFAULT_FRAMES, SCHEDULE_VARIABLE, SPEC_NAME
from sinternet.simulation import (
    Simulation,
    check_no_spaces,
    lammps_message,
    lammps_variables,
    world,
)


@dataclass
class Schedule:
    """When the dense dumps of a window are written.

    Attributes
    ----------
    mode : str
        ``step`` (fixed dt: the points are steps) or ``time`` (adaptive: simulated times).
    points : list
        Sorted dump points within the window, its ends included.
    coarse : list
        The coarse frame points inside the window (a subset of ``points``).
    """

    mode: str
    points: list
    coarse: list

    @property
    def start(self):
        return self.points[0]

    @property
    def end(self):
        return self.points[-1]

    def formula(self) -> str:
        """An equal-style LAMMPS formula: the next point after the current step / time.

        ``sum_i p_i [p_{i-1} <= x < p_i]`` over the points (``x`` = ``step`` or ``time``), and
        beyond the last point a value past the end of the window (the re-run stops there).
        """
        x = "step" if self.mode == "step" else "time"
        fmt = (lambda v: str(int(v))) if self.mode == "step" else (lambda v: repr(float(v)))
        terms, prev = [], None
        for p in self.points:
            cond = f"({x}<{fmt(p)})" if prev is None else f"({x}>={fmt(prev)})*({x}<{fmt(p)})"
            terms.append(f"{fmt(p)}*{cond}")
            prev = p
        if self.mode == "step":
            beyond = fmt(self.end + 1)
        else:
            beyond = fmt(self.end + max(self.end - self.start, 1.0))
        terms.append(f"{beyond}*({x}>={fmt(prev)})")
        return "+".join(terms)


def dense_schedule(
    mode: str, start: float, end: float, frames: int, coarse: Sequence[float] = ()
) -> Schedule:
    """The dense dump points of a window (see "Dense schedule" in the module docstring).

    Parameters
    ----------
    mode : str
        ``step`` (``start``/``end`` are steps) or ``time`` (simulated times, s).
    start, end : float
        The window.
    frames : int
        Number of dense intervals (``frames + 1`` evenly spaced points, ends included); for
        ``step`` at most one point per step.
    coarse : sequence
        Coarse frame points; those inside the window are added.

    Returns
    -------
    Schedule

    Raises
    ------
    UserError
        ``frames < 2`` or an empty window.
    """
    if int(frames) != frames or frames < 2:
        raise UserError(f"frames must be an integer >= 2, not {frames}")
    if not end > start:
        raise UserError(f"empty window: {start} .. {end}")
    inside = [c for c in coarse if start <= c <= end]
    if mode == "step":
        s0, s1 = int(start), int(end)
        pts = set(np.round(np.linspace(s0, s1, int(frames) + 1)).astype(np.int64).tolist())
        pts |= {int(c) for c in inside}
        return Schedule("step", sorted(int(p) for p in pts), sorted(int(c) for c in inside))
    if mode != "time":
        raise ValueError(f"mode must be 'step' or 'time', not {mode!r}")
    t0, t1 = float(start), float(end)
    pts = [float(t) for t in np.linspace(t0, t1, int(frames) + 1)]
    pts[0], pts[-1] = t0, t1
    tol = 1e-9 * (t1 - t0)
    for c in inside:  # a coarse time replaces an even point it nearly equals
        pts = [p for p in pts if abs(p - c) > tol]
    pts = sorted(set(pts) | {float(c) for c in inside})
    return Schedule("time", pts, sorted(float(c) for c in inside))


def run_config(run_dir: Path) -> Config:
    path = run_dir / driver.CONFIG_NAME
    if not path.is_file():
        raise UserError(
            f"{run_dir} is not a sinternet run directory (no {driver.CONFIG_NAME}): "
            "refine re-runs windows with the run's own config; make the run with "
            "'sinternet run' (or 'sinternet pipeline')"
        )
    cfg = load_config(path, check_files=False)
    if isinstance(cfg.run.mass, str):
        raise UserError(
            f"{path} has no resolved mass (mass = {cfg.run.mass!r}): it is not the "
            "config.toml written by sinternet run"
        )
    return cfg


def _data_file(run_dir: Path, cfg: Config) -> Path:
    p = cfg.data_path() or run_dir / driver.DATA_NAME
    if not p.is_file():
        p = run_dir / driver.DATA_NAME
    if not p.is_file():
        raise UserError(f"no packing.data in {run_dir}: the window cannot start from step 0")
    return p


def choose_start(run_dir: Path, step: int, from_start: bool = False) -> tuple[int, Path, bool]:
    """Where a re-run of a window starting at ``step`` begins.

    Returns
    -------
    (int, Path, bool)
        Start step, the file (a restart file or the data file) and whether it is a restart.

    Raises
    ------
    UserError
        The run has no restart file at all and ``from_start`` is false.
    """
    restarts = driver.restart_files(run_dir)
    if not restarts and not from_start:
        raise UserError(
            f"no restart files in {run_dir}: refine re-runs each window from the "
            "last restart before it; run with run.restart_every > 0 (sinternet run "
            "keeps ~10 by default), or give --from-start to re-run from step 0"
        )
    before = [(s, p) for s, p in restarts if s <= step]
    if before:
        s, p = before[-1]
        return s, p, True
    return 0, _data_file(run_dir, run_config(run_dir)), False


def _spec(
    out: Path,
    cfg: Config,
    sched: Schedule,
    start: tuple[int, Path, bool],
    window_steps: tuple[int, int],
    window_times: tuple[float, float],
) -> dict[str, Any]:
    """What a re-run worker needs: the driver's in.sinter variables, the dump schedule."""
    s_start, path, is_restart = start
    r = cfg.run
    v = lammps_variables(cfg, out, float(r.mass), path if is_restart else None)
    if not is_restart:
        v["data"] = str(path)
    v["restart_every"] = 0
    if sched.mode == "step":
        every = max(1, (window_steps[1] - window_steps[0]) // max(1, len(sched.points) - 1))
        v["dump_every"] = every
        v["thermo_every"] = every
    else:
        # the adaptive fix lands on tend (stoptime) and fix halt ends the run there, and on the
        # multiples of tend / frames (in.sinter's landevery): chosen so that every point of the
        # dense schedule is one of them, or the frames would be the first step after each point
        v["tend"] = repr(float(window_times[1]))
        v["frames"] = _landing_frames(sched.points, float(window_times[1]))
    # a window that starts at the start step: its first frame is written at setup (with
    # adaptive steps the start time is only known once the file is read, see _run_spec)
    first = sched.mode == "step" and sched.start == s_start
    return {
        "variables": {k: str(x) for k, x in v.items()},
        "mode": sched.mode,
        "formula": sched.formula(),
        "points": sched.points,
        "start_step": s_start,
        "first": bool(first),
        "end_step": window_steps[1],
        "end_time": window_times[1],
        "chunk": r.resolved_progress_every(),
        "out": str(out),
    }


def _landing_frames(points: Sequence[float], tend: float, max_divisor: int = 1000) -> int:
    """The ``frames`` of in.sinter that make the adaptive fix land on every dense point.

    The fix lands on the multiples of ``L = tend / frames``.  ``L`` is the smallest even
    spacing of the schedule divided by the least integer q for which every point is a multiple
    of it (to 1e-9 of ``L``).  The driver's frames are multiples of its own interval, so q is
    small (e.g. 30 dense frames over two coarse intervals: q = 1).

    >>> _landing_frames([2000.0, 2100.0, 2200.0, 3000.0], 3000.0)
    30
    >>> _landing_frames([1000.0, 1500.0, 2000.0], 2000.0)
    4
    """
    pts = np.asarray(points, dtype=float)
    d = float(np.diff(pts).min())
    for q in range(1, max_divisor + 1):
        land = d / q
        k = pts / land
        if np.all(np.abs(k - np.round(k)) <= 1e-9 * np.maximum(1.0, np.abs(k))):
            return int(round(tend / land))
    warnings.warn(
        f"the dense frames of the window (from t = {pts[0]:.6g} s) are no multiples "
        f"of one interval; the adaptive steps land on each frame's first step after "
        f"it, and close frames may merge",
        stacklevel=2,
    )
    return int(round(tend / d))


def _run_spec(spec: dict[str, Any], comm) -> dict[str, Any]:
    """Run a window spec on every rank of ``comm`` (the worker of :func:`rerun_window`)."""
    sim = Simulation(comm, spec["variables"])
    t_wall = _time.perf_counter()
    try:
        if sim.step != spec["start_step"]:
            raise UserError(f"the start file holds step {sim.step}, not {spec['start_step']}")
        t_start = sim.time
        if spec["mode"] == "time" and abs(t_start - spec["points"][0]) <= 1e-12 * max(
            abs(t_start), 1.0
        ):
            spec["first"] = True  # the window starts at the start file: write it at setup
        sim.lmp.command(f'variable {SCHEDULE_VARIABLE} equal "{spec["formula"]}"')
        every = "every" if spec["mode"] == "step" else "every/time"
        first = " first yes" if spec["first"] else ""
        for dump in ("atoms", "contacts"):
            sim.lmp.command(f"dump_modify {dump} {every} v_{SCHEDULE_VARIABLE}{first}")
        if spec["mode"] == "step":
            sim.run_to(int(spec["end_step"]))
        else:
            t_end = float(spec["end_time"])
            while sim.time < t_end * (1.0 - 1e-12):
                before = sim.step
                sim.run_to(before + int(spec["chunk"]))
                if sim.step == before:
                    raise UserError(
                        f"the re-run stopped at step {before} (t = {sim.time:.6g} s) "
                        f"before the window end {t_end:.6g} s"
                    )
        state = sim.state()
        if not np.isfinite(state["x"]).all():
            raise UserError(f"non-finite positions in the re-run at step {sim.step}")
        return {
            "start_step": int(spec["start_step"]),
            "start_time": float(t_start),
            "end_step": sim.step,
            "end_time": sim.time,
            "wall_time": _time.perf_counter() - t_wall,
            "ranks": comm.size,
        }
    except UserError:
        raise
    except Exception as exc:  # a LAMMPS error: one line, like the driver
        raise UserError(
            f"LAMMPS stopped in the re-run: {lammps_message(exc)} (see {spec['out']}/log.lammps)"
        ) from None
    finally:
        sim.close()


def rerun_window(
    run_dir: str | os.PathLike,
    out_dir: str | os.PathLike,
    window_steps: tuple[int, int],
    window_times: tuple[float, float],
    frames: int = DEFAULT_FRAMES,
    np: int = 1,
    *,
    from_start: bool = False,
    coarse_steps: Sequence[int] = (),
    coarse_times: Sequence[float] = (),
) -> dict[str, Any]:
    """Re-run one window of a run with dense dumps (module docstring: schedule, start).

    Parameters
    ----------
    run_dir : path
        The coarse run (``config.toml``, ``restart.<step>`` files, ``packing.data``).
    out_dir : path
        Folder of the window (replaced if it exists).
    window_steps, window_times : tuple
        ``(s0, s1)`` and ``(t0, t1)`` of the window (coarse frame steps and times).
    frames : int
        Dense intervals inside the window.
    np : int
        MPI ranks (``np > 1``: ``mpiexec -n np python -m sinternet.refine SPEC``; 1: this
        process).
    from_start : bool
        Allow a start from ``packing.data`` when the run has no restart file.
    coarse_steps, coarse_times : sequence
        The coarse frames, added to the schedule inside the window.

    Returns
    -------
    dict
        ``dir``, ``start`` (file name), ``start_step``, ``start_time``, ``lead_in_steps``,
        ``mode``, ``scheduled`` (number of points), ``end_step``, ``end_time``, ``wall_time``,
        ``ranks``.

    Raises
    ------
    UserError
        Not a run directory, no restart file, LAMMPS errors.
    """
    ranks = int(np)  # ``np`` is the rank count here (numpy is not used in this function)
    run_dir = Path(run_dir).resolve()
    out = Path(out_dir).resolve()
    check_no_spaces(out)
    cfg = run_config(run_dir)
    s0, s1 = int(window_steps[0]), int(window_steps[1])
    t0, t1 = float(window_times[0]), float(window_times[1])
    if cfg.run.adaptive:
        sched = dense_schedule("time", t0, t1, frames, coarse_times)
    else:
        sched = dense_schedule("step", s0, s1, frames, coarse_steps)
    start = choose_start(run_dir, s0, from_start)
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    spec = _spec(out, cfg, sched, start, (s0, s1), (t0, t1))
    if ranks <= 1:
        info = _run_spec(spec, world(None))
    else:
        spec_path = out / SPEC_NAME
        spec_path.write_text(json.dumps(spec, indent=1) + "\n")
        info = _run_subprocess(spec_path, ranks)
        spec_path.unlink()
    info.update(
        {
            "dir": str(out),
            "start": start[1].name,
            "from_restart": start[2],
            "lead_in_steps": s0 - start[0],
            "mode": sched.mode,
            "scheduled": len(sched.points),
            "window_steps": [s0, s1],
            "window_times": [t0, t1],
        }
    )
    return info


def _run_subprocess(spec_path: Path, ranks: int) -> dict[str, Any]:
    from sinternet.lammps_env import mpiexec_command, subprocess_env

    result = spec_path.with_suffix(".result.json")
    cmd = mpiexec_command(ranks) + [sys.executable, "-m", "sinternet.refine", str(spec_path)]
    proc = subprocess.run(cmd, env=subprocess_env(), capture_output=True, text=True)
    if proc.returncode != 0 or not result.is_file():
        lines = [ln for ln in (proc.stderr or "").splitlines() if ln.strip()]
        msg = lines[-1] if lines else f"exit status {proc.returncode}"
        msg = msg.removeprefix("sinternet: error: ")
        raise UserError(f"the re-run on {ranks} ranks failed: {msg}")
    info = json.loads(result.read_text())
    result.unlink()
    return info


def worker_main(argv: Sequence[str]) -> int:
    """``python -m sinternet.refine SPEC.json``: run a window spec on the MPI ranks."""
    from sinternet.lammps_env import mpi_comm

    comm = mpi_comm()
    try:
        spec = json.loads(Path(argv[0]).read_text())
        info = _run_spec(spec, comm)
    except UserError as exc:
        if comm.rank == 0:
            print(f"sinternet: error: {exc}", file=sys.stderr, flush=True)
        return 2
    if comm.rank == 0:
        Path(argv[0]).with_suffix(".result.json").write_text(json.dumps(info) + "\n")
    return 0
