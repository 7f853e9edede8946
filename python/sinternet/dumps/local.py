"""Streaming reader of the local (contact) dump, ``contacts.dump`` (``dump local``).

Rows come in no fixed order, each contact once, ids in either order; the pair is keyed as
``(min id, max id)`` and the rows of each frame are sorted by that key.  ``ITEM: TIME`` is
optional.  NumPy parses the rows of a frame at once (the file can hold millions of contacts).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from itertools import islice
from pathlib import Path

import numpy as np

from sinternet.dumps.base import TruncatedFrameWarning, check_dump_file, keep_last_of_step
from sinternet.dumps.text import open_text
from sinternet.errors import UserError

#: Columns of the local dump, in the order the raw LAMMPS names map to them.
CONTACT_COLUMNS: tuple[str, ...] = ("id1", "id2", "r", "N_s", "T_s", "a", "h", "hdot")
#: The raw ``dump local`` names (without ``dump_modify colname``) for :data:`CONTACT_COLUMNS`.
RAW_CONTACT_COLUMNS: tuple[str, ...] = (
    "c_ids[1]",
    "c_ids[2]",
    "c_pc[1]",
    "c_pc[2]",
    "c_pc[3]",
    "c_pc[4]",
    "c_pc[5]",
    "c_pc[6]",
)


@dataclass
class ContactFrame:
    """One frame of the local (contact) dump, rows sorted by ``(id1, id2)`` with ``id1 < id2``.

    Attributes
    ----------
    step : int
        LAMMPS timestep.
    time : float
        Physical time in s (from ``ITEM: TIME``, else ``step * dt``, else NaN).
    box : numpy.ndarray
        (3, 2) box bounds.
    id1, id2 : numpy.ndarray
        (M,) int64 atom ids of each contact, ``id1 < id2``.
    r, N_s, T_s, a, h, hdot : numpy.ndarray
        (M,) centre distance (m), signed normal force (N, > 0 repulsive), |tangential force| (N),
        neck radius (m), overlap (m), dh/dt (m/s).
    """

    step: int
    time: float
    box: np.ndarray
    id1: np.ndarray
    id2: np.ndarray
    r: np.ndarray
    N_s: np.ndarray
    T_s: np.ndarray
    a: np.ndarray
    h: np.ndarray
    hdot: np.ndarray

    @property
    def n(self) -> int:
        """Number of contacts."""
        return len(self.id1)


class LocalDumpReader:
    """Stream the frames of a LAMMPS ``dump local`` contact file (plain or ``.gz``).

    Parameters
    ----------
    path : str or Path
        The ``contacts.dump`` file.
    dt : float, optional
        Timestep in s, used for ``time = step * dt`` when ``ITEM: TIME`` is absent.

    Attributes
    ----------
    truncated : bool
        Set once iteration has met (and skipped) an incomplete last frame.
    has_time : bool or None
        Whether frames carried ``ITEM: TIME`` (known after the first frame).
    """

    def __init__(self, path: str | Path, dt: float | None = None) -> None:
        self.path = Path(path)
        self.dt = dt
        self.truncated = False
        self.has_time: bool | None = None
        check_dump_file(self.path, "contact dump")
        self._columns: dict[str, int] | None = None

    def __iter__(self) -> Iterator[ContactFrame]:
        return keep_last_of_step(self._frames(), self.path)

    def _map_columns(self, header: str) -> tuple[dict[str, int], int]:
        names = header.split()[2:]
        index = {}
        for name, raw in zip(CONTACT_COLUMNS, RAW_CONTACT_COLUMNS):
            if name in names:
                index[name] = names.index(name)
            elif raw in names:
                index[name] = names.index(raw)
            else:
                raise UserError(
                    f"{self.path.name}: column '{name}' (or '{raw}') missing from '{header.strip()}'"
                )
        return index, len(names)

    def _truncated(self, step: object) -> None:
        self.truncated = True
        warnings.warn(
            f"{self.path.name}: last frame (step {step}) is truncated; skipped",
            TruncatedFrameWarning,
            stacklevel=3,
        )

    def _frames(self) -> Iterator[ContactFrame]:
        empty = True
        with open_text(self.path) as f:
            while True:
                line = f.readline()
                if not line:
                    break
                if not line.strip():
                    continue
                # LAMMPS writes 'ITEM: TIME' (dump_modify time yes) before 'ITEM: TIMESTEP'
                leading_time = None
                if line.strip() == "ITEM: TIME":
                    tline = f.readline()
                    line = f.readline()
                    if not line.endswith("\n"):
                        self._truncated("?")
                        return
                    leading_time = float(tline)
                if not line.startswith("ITEM: TIMESTEP"):
                    raise UserError(
                        f"{self.path.name}: expected 'ITEM: TIMESTEP', found '{line.strip()[:40]}'"
                    )
                head = [f.readline() for _ in range(2)]
                if not head[1].endswith("\n"):
                    self._truncated("?")
                    return
                step = int(head[0])
                time = math.nan if self.dt is None else step * self.dt
                item = head[1]
                if leading_time is not None:
                    time = leading_time
                    self.has_time = True
                elif item.startswith("ITEM: TIME"):
                    tline = f.readline()
                    item = f.readline()
                    if not item.endswith("\n"):
                        self._truncated(step)
                        return
                    time = float(tline)
                    self.has_time = True
                elif self.has_time is None:
                    self.has_time = False
                if not item.startswith("ITEM: NUMBER OF ENTRIES"):
                    raise UserError(
                        f"{self.path.name}: step {step}: expected 'ITEM: NUMBER OF ENTRIES', "
                        f"found '{item.strip()[:40]}'"
                    )
                rest = [f.readline() for _ in range(6)]
                if not rest[-1].endswith("\n"):
                    self._truncated(step)
                    return
                n = int(rest[0])
                box = np.array([[float(v) for v in ln.split()[:2]] for ln in rest[2:5]])
                if not rest[5].startswith("ITEM: ENTRIES"):
                    raise UserError(f"{self.path.name}: step {step}: missing 'ITEM: ENTRIES'")
                index, ncol = self._map_columns(rest[5])
                lines = list(islice(f, n))
                if len(lines) < n or (n and not lines[-1].endswith("\n")):
                    self._truncated(step)
                    return
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", DeprecationWarning)
                    data = np.fromstring("".join(lines), sep=" ") if n else np.zeros(0)
                if data.size != n * ncol:
                    raise UserError(
                        f"{self.path.name}: step {step}: malformed entries "
                        f"(expected {n} rows of {ncol} numbers)"
                    )
                data = data.reshape(n, ncol)
                empty = False
                yield _contact_frame(step, time, box, data, index)
        if empty and not self.truncated:
            raise UserError(f"{self.path.name}: no frame found")


def _contact_frame(
    step: int, time: float, box: np.ndarray, data: np.ndarray, index: dict[str, int]
) -> ContactFrame:
    a = data[:, index["id1"]].astype(np.int64)
    b = data[:, index["id2"]].astype(np.int64)
    id1, id2 = np.minimum(a, b), np.maximum(a, b)
    order = np.lexsort((id2, id1))
    cols = {k: np.ascontiguousarray(data[order, index[k]]) for k in CONTACT_COLUMNS[2:]}
    return ContactFrame(step=step, time=time, box=box, id1=id1[order], id2=id2[order], **cols)
