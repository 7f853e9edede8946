"""Streaming reader of the per-atom dump, ``atoms.dump`` (``dump custom``), through MDAnalysis.

Positions, velocities and forces come from MDAnalysis's own columns, ``radius``, ``omegaz`` and
``tqz`` as *additional columns*.  MDAnalysis keeps positions, velocities and forces in float32
(relative precision ~6e-8, i.e. ~1e-10 m on a 1 cm layer: fine for the geometry, well below any
overlap ``h`` of interest); :func:`sinternet.dumps.read_text_frames` reads float64.
"""

from __future__ import annotations

import gzip
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sinternet.dumps.base import TruncatedFrameWarning, check_dump_file, keep_last_of_step
from sinternet.dumps.text import open_text
from sinternet.errors import UserError

#: Per-atom columns without which nothing can be analysed.
REQUIRED_ATOM_COLUMNS: tuple[str, ...] = ("id", "x", "y", "radius")
#: Per-atom columns read when present (NaN-free ``None`` otherwise).
OPTIONAL_ATOM_COLUMNS: tuple[str, ...] = ("vx", "vy", "fx", "fy", "omegaz", "tqz")


@dataclass
class AtomFrame:
    """One frame of the per-atom dump, rows sorted by atom id.

    Attributes
    ----------
    step : int
        LAMMPS timestep.
    box : numpy.ndarray
        (3, 2) box bounds (lo, hi) in m.
    ids : numpy.ndarray
        (N,) int64 atom ids, increasing.
    pos : numpy.ndarray
        (N, 2) float64 centre positions (x, y) in m (float32 precision).
    radius : numpy.ndarray
        (N,) disc radii in m.
    vel, force : numpy.ndarray or None
        (N, 2) velocity (m/s) and force (N), or ``None`` when the columns are absent.
    omegaz, tqz : numpy.ndarray or None
        (N,) angular velocity (rad/s) and torque (N m) about z, or ``None``.
    """

    step: int
    box: np.ndarray
    ids: np.ndarray
    pos: np.ndarray
    radius: np.ndarray
    vel: np.ndarray | None = None
    force: np.ndarray | None = None
    omegaz: np.ndarray | None = None
    tqz: np.ndarray | None = None

    @property
    def n(self) -> int:
        """Number of atoms."""
        return len(self.ids)


def _scan_lines(path: Path) -> tuple[int, bool, set[int]]:
    """Scan a (possibly gzipped) per-atom dump without parsing it.

    Returns the number of newlines, whether the file ends with one, and the set of atom counts
    found after ``ITEM: NUMBER OF ATOMS`` (more than one is an error for MDAnalysis).
    """
    opener = gzip.open if path.suffix == ".gz" else open
    key = b"ITEM: NUMBER OF ATOMS\n"
    count, last, counts, carry = 0, b"\n", set(), b""
    with opener(path, "rb") as f:
        while chunk := f.read(1 << 22):
            count += chunk.count(b"\n")
            last = chunk[-1:]
            buf = carry + chunk
            pos = 0
            while (k := buf.find(key, pos)) >= 0:
                end = buf.find(b"\n", k + len(key))
                if end < 0:
                    break  # the count continues in the next chunk
                counts.add(int(buf[k + len(key) : end]))
                pos = end
            else:
                k = max(pos, len(buf) - len(key))
            carry = buf[k:]
    return count, last == b"\n", counts


class AtomDumpReader:
    """Stream the frames of a per-atom ``dump custom`` file through MDAnalysis.

    Parameters
    ----------
    path : str or Path
        The ``atoms.dump`` file (plain or ``.gz``).

    Attributes
    ----------
    n_atoms : int
        Atoms per frame (constant; MDAnalysis does not support a changing count).
    columns : list of str
        Column names of the ``ITEM: ATOMS`` line.
    truncated : bool
        Whether an incomplete last frame was found (and skipped, with a warning).
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        check_dump_file(self.path, "atom dump")
        with open_text(self.path) as f:
            head = [f.readline() for _ in range(9)]
        if not head[0].startswith("ITEM: TIMESTEP"):
            raise UserError(f"{self.path.name}: not a LAMMPS dump (no 'ITEM: TIMESTEP')")
        if head[2].startswith("ITEM: TIME"):
            raise UserError(
                f"{self.path.name}: has 'ITEM: TIME', which MDAnalysis cannot read; "
                "write the per-atom dump without 'dump_modify time yes'"
            )
        if not head[2].startswith("ITEM: NUMBER OF ATOMS") or not head[8].startswith("ITEM: ATOMS"):
            raise UserError(f"{self.path.name}: not a LAMMPS dump custom file")
        self.n_atoms = int(head[3])
        # MDAnalysis moves the origin to the box's low corner; this undoes it (see paired_frames
        # for boxes that change between frames)
        self.box_lo = np.array([float(head[k].split()[0]) for k in (5, 6, 7)])
        self.columns = head[8].split()[2:]
        for col in REQUIRED_ATOM_COLUMNS:
            if col not in self.columns:
                raise UserError(
                    f"{self.path.name}: column '{col}' missing from '{head[8].strip()}'"
                )
        nlines, ends_nl, counts = _scan_lines(self.path)
        if len(counts) > 1:
            raise UserError(
                f"{self.path.name}: the number of atoms changes between frames "
                f"({', '.join(map(str, sorted(counts)))}); MDAnalysis needs a fixed count"
            )
        per_frame = self.n_atoms + 9
        self.n_complete = nlines // per_frame
        if nlines % per_frame or not ends_nl:
            self.truncated = True
            if not ends_nl and nlines % per_frame == 0:
                self.n_complete -= 1  # last line cut short inside a frame of full length
        else:
            self.truncated = False
        if self.n_complete <= 0:
            raise UserError(f"{self.path.name}: no complete frame")

    def __iter__(self) -> Iterator[AtomFrame]:
        return keep_last_of_step(self._frames(), self.path)

    def _frames(self) -> Iterator[AtomFrame]:
        import MDAnalysis as mda

        extra = [c for c in ("radius", "omegaz", "tqz") if c in self.columns]
        try:
            with warnings.catch_warnings():
                # masses/types guessed by the topology parser: irrelevant here
                warnings.simplefilter("ignore")
                u = mda.Universe(
                    str(self.path), format="LAMMPSDUMP", additional_columns=extra, dt=1.0
                )
            ids = np.sort(np.asarray(u.atoms.ids, dtype=np.int64))
            if np.any(np.diff(ids) == 0):
                raise UserError(f"{self.path.name}: duplicate atom ids")
            has_v = "vx" in self.columns and "vy" in self.columns
            has_f = "fx" in self.columns and "fy" in self.columns
            traj = u.trajectory
            for k in range(self.n_complete):
                ts = traj[0] if k == 0 else traj.next()
                lo = self.box_lo
                box = np.stack([lo, lo + np.asarray(ts.dimensions[:3], dtype=np.float64)], axis=1)
                yield AtomFrame(
                    step=int(ts.data["step"]),
                    box=box,
                    ids=ids,
                    pos=ts.positions[:, :2].astype(np.float64) + lo[:2],
                    radius=np.array(ts.data["radius"], dtype=np.float64),
                    vel=ts.velocities[:, :2].astype(np.float64) if has_v else None,
                    force=ts.forces[:, :2].astype(np.float64) if has_f else None,
                    omegaz=np.array(ts.data["omegaz"]) if "omegaz" in extra else None,
                    tqz=np.array(ts.data["tqz"]) if "tqz" in extra else None,
                )
        except (ValueError, IndexError, EOFError, StopIteration) as exc:
            raise UserError(f"{self.path.name}: cannot read per-atom frame: {exc}") from None
        if self.truncated:
            warnings.warn(
                f"{self.path.name}: last frame is truncated; skipped",
                TruncatedFrameWarning,
                stacklevel=2,
            )
