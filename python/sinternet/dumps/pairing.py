"""The two dumps of a run folder, found and walked together frame by frame."""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from sinternet.dumps.atoms import AtomDumpReader, AtomFrame
from sinternet.dumps.base import TruncatedFrameWarning
from sinternet.dumps.local import ContactFrame, LocalDumpReader
from sinternet.errors import UserError


def find_dumps(run_dir: str | Path) -> tuple[Path, Path]:
    """The ``atoms.dump`` and ``contacts.dump`` (or their ``.gz``) of a run folder.

    Raises
    ------
    UserError
        If the folder or either file is missing.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise UserError(f"run folder not found: {run_dir}")
    found = []
    for stem in ("atoms.dump", "contacts.dump"):
        for name in (stem, stem + ".gz"):
            if (run_dir / name).is_file():
                found.append(run_dir / name)
                break
        else:
            raise UserError(f"{stem} not found in {run_dir}")
    return found[0], found[1]


def run_timestep(run_dir: str | Path) -> float | None:
    """The timestep ``dt`` (s) recorded in ``run.json`` or ``summary.json`` of a run, if any."""
    for name in ("run.json", "summary.json"):
        p = Path(run_dir) / name
        if p.is_file():
            try:
                doc = json.loads(p.read_text())
            except (OSError, ValueError):
                continue
            for holder in (doc, doc.get("run", {}) if isinstance(doc, dict) else {}):
                if isinstance(holder, dict):
                    for key in ("dt", "timestep"):
                        try:
                            value = float(holder[key])
                        except (KeyError, TypeError, ValueError):
                            continue
                        if math.isfinite(value) and value > 0:
                            return value
    return None


def paired_frames(
    atoms_path: str | Path | AtomDumpReader,
    contacts_path: str | Path | LocalDumpReader,
    *,
    dt: float | None = None,
) -> Iterator[tuple[AtomFrame, ContactFrame]]:
    """Yield ``(AtomFrame, ContactFrame)`` pairs with the same timestep, in order.

    Parameters
    ----------
    atoms_path, contacts_path : str, Path or reader
        The per-atom and local dumps (paths, or an :class:`AtomDumpReader` and a
        :class:`LocalDumpReader` already opened).
    dt : float, optional
        Timestep (s) for the time of frames without ``ITEM: TIME``; if neither is available,
        time is NaN (with a warning).

    Raises
    ------
    UserError
        At the first timestep held by one file and not the other.  Exception: when one file
        ends in a truncated frame, the other's frames beyond it are dropped with a warning.
    """
    atoms = atoms_path if isinstance(atoms_path, AtomDumpReader) else AtomDumpReader(atoms_path)
    contacts = (
        contacts_path
        if isinstance(contacts_path, LocalDumpReader)
        else LocalDumpReader(contacts_path, dt=dt)
    )
    ia, ic = iter(atoms), iter(contacts)
    warned_time = False
    while True:
        fa = next(ia, None)
        fc = next(ic, None)
        if fa is None or fc is None:
            rest, other, name, rname = (
                (fc, ic, atoms, contacts) if fa is None else (fa, ia, contacts, atoms)
            )
            if rest is None:
                return
            if name.truncated:
                n_extra = 1 + sum(1 for _ in other)
                warnings.warn(
                    f"{name.path.name} ends early (truncated); {n_extra} trailing frame(s) of "
                    f"{rname.path.name} from step {rest.step} skipped",
                    TruncatedFrameWarning,
                    stacklevel=2,
                )
                return
            raise UserError(
                f"timestep {rest.step} is in {rname.path.name} but not in {name.path.name}"
            )
        if fa.step != fc.step:
            first = min(fa.step, fc.step)
            has, lacks = (atoms, contacts) if fa.step == first else (contacts, atoms)
            raise UserError(
                f"timesteps differ: step {first} is in {has.path.name} but not in "
                f"{lacks.path.name} (which has {max(fa.step, fc.step)} there)"
            )
        shift = fc.box[:2, 0] - fa.box[:2, 0]
        if np.any(shift != 0):  # the box moved since the first frame: use this frame's corner
            fa.pos += shift
            fa.box[:, 0] = fc.box[:, 0]
            fa.box[:, 1] = fc.box[:, 1]
        if math.isnan(fc.time) and not warned_time:
            warned_time = True
            warnings.warn(
                f"{contacts.path.name} has no 'ITEM: TIME' and no dt is known; time is NaN",
                stacklevel=2,
            )
        yield fa, fc
