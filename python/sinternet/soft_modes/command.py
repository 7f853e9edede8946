"""``sinternet check-solve``: a state from a run directory or a data file, checked and reported."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sinternet.errors import UserError
from sinternet.physics import COPPER, Material

#: the tols of --scan
SCAN_TOLS = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
#: the fix's defaults, for a data file (a run directory has its own settings; a test reads
#: them from the fix's header)
FIX_TOL = 1e-5
FIX_AMIN = 0.01


@dataclass
class State:
    """Positions and radii of one frame, with the settings of the run that made it."""

    x: np.ndarray
    radii: np.ndarray
    ids: np.ndarray
    where: str  # what was read, for the report
    material: Material = COPPER
    tol: float = FIX_TOL
    amin: float = FIX_AMIN
    masses: np.ndarray | None = None  # the run's (default: copper's, from the radii)
    precond: str = "globalmass"  # the run's run.od_precond


def load_states(target: str | Path, frame: int = -1, every: int | None = None) -> list[State]:
    """The states to check: frame ``frame`` of ``TARGET/atoms.dump`` (or, with ``every``,
    every ``every``-th frame and the last) with the run's material, ``run.od_tol`` and neck
    floor, or a LAMMPS data file with the fix's defaults.

    Raises
    ------
    UserError
        Missing files, a frame out of range, or a run of the explicit integrator.
    """
    target = Path(target)
    if target.is_dir():
        return _run_states(target, frame, every)
    if not target.is_file():
        raise UserError(f"check-solve: no run directory or data file {target}")
    if every is not None:
        raise UserError("check-solve: --every needs a run directory, not a data file")
    from sinternet.packing.files import read_atom_ids, read_data

    p = read_data(target)
    ids = read_atom_ids(target)
    return [State(p.positions, p.radii, ids, f"{target} (fix defaults)")]


def _run_states(run_dir: Path, frame: int, every: int | None) -> list[State]:
    from sinternet.config import load_config
    from sinternet.dumps.text import read_text_frames
    from sinternet.rundir import CONFIG_NAME

    cfg_path, dump = run_dir / CONFIG_NAME, run_dir / "atoms.dump"
    for path in (cfg_path, dump):
        if not path.is_file():
            raise UserError(f"check-solve: {run_dir} has no {path.name}: not a run directory")
    cfg = load_config(cfg_path, check_files=False)
    if cfg.run.integrator != "overdamped":
        raise UserError(
            f"check-solve: {run_dir} ran the {cfg.run.integrator} integrator; the check is of "
            "fix sinter/overdamped's solve"
        )
    seen: list[int] = []
    read_text_frames(dump, keep=lambda s, t: seen.append(s) or False)
    steps = sorted(set(seen))
    if every is not None:
        chosen = sorted(set(steps[::every] + steps[-1:]))
    elif steps and -len(steps) <= frame < len(steps):
        chosen = [steps[frame]]
    else:
        raise UserError(f"check-solve: {dump} has {len(steps)} frames; --frame {frame} is not one")
    frames = read_text_frames(dump, keep=lambda s, t: s in chosen)
    material, tol, amin = cfg.material.material(), cfg.run.od_tol, cfg.run.resolved_amin()
    precond = cfg.run.od_precond
    mass = cfg.run.mass if isinstance(cfg.run.mass, float) else None  # (resolved: a number)
    return [
        State(
            np.stack([f.col("x"), f.col("y")], axis=1),
            f.col("radius"),
            f.col("id").astype(np.int64),
            f"{dump}, step {f.step}",
            material,
            tol,
            amin,
            None if mass is None else np.full(len(f.data), mass),
            precond,
        )
        for f in frames
    ]


def _scan_line(c) -> dict:
    verdict = "resolved" if c.resolved else "NOT resolved"
    text = (
        f"tol {c.tol:g}: {c.iterations} iterations, misses {100 * c.missed:.3g} %, "
        f"{c.flagged} discs flagged: {verdict}"
    )
    return {
        "tol": c.tol,
        "iterations": c.iterations,
        "missed": c.missed,
        "flagged": c.flagged,
        "resolved": c.resolved,
        "text": text,
    }


def cmd_check_solve(args) -> int:
    """Run the check on ``args.target`` and print it (and write ``args.json``)."""
    from sinternet.soft_modes.check import check_tols, report_lines

    states = load_states(args.target, args.frame, args.every)
    results = []
    for k, state in enumerate(states):
        tol = args.tol if args.tol is not None else state.tol
        amin = args.amin if args.amin is not None else state.amin
        if not 0.0 <= amin < 1.0:
            raise UserError(f"check-solve: --amin must be in [0, 1), not {amin!r}")
        last = k == len(states) - 1
        tols = [tol] + (list(SCAN_TOLS) if args.scan and last else [])
        precond = args.precond if args.precond is not None else state.precond
        checks = check_tols(
            state.x, state.radii, tols, state.material, amin, args.maxiter, state.masses, precond
        )
        check = checks[0]
        out = check.as_dict()
        out["worst"] = [(int(state.ids[i]), e, sh) for i, e, sh in check.worst]
        out.update(source=state.where, amin=amin)
        results.append(out)
        if k < len(states) - 1:  # --every: one line per frame, the last in full
            print(
                f"check-solve: {state.where}: {'resolved' if check.resolved else 'NOT resolved'}"
                f" at tol {tol:g}, misses {100 * check.missed:.3g} %, {check.flagged} discs flagged, "
                f"softest mode {check.softest:.2g} lambda_max",
                flush=True,
            )
            continue
        print(f"check-solve: {state.where}, tol {tol:g}, amin {amin:g}, precond {precond}")
        for line in report_lines(check, state.ids):
            print(line)
        if args.scan:
            out["scan"] = [_scan_line(c) for c in checks[1:]]
            for c in checks[1:]:
                print(f"  scan: {_scan_line(c)['text']}")
            loosest = next((c.tol for c in checks[1:] if c.resolved), None)
            print(
                f"the loosest tol that resolves this state: {loosest:g}"
                if loosest is not None
                else f"no tol down to {SCAN_TOLS[-1]:g} resolves this state (a run that reached "
                "it is stuck in a near-mechanism: run at tol 1e-8 from the start)"
            )
    if args.json:
        data = {"frames": results} if args.every is not None else results[0]
        Path(args.json).write_text(json.dumps(data, indent=1) + "\n")
    return 3 if args.strict and not all(r["resolved"] for r in results) else 0
