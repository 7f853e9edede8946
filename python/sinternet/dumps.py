"""Readers for the two dump files that ``inputs/in.sinter`` writes, streamed frame by frame.

``atoms.dump`` (``dump custom``, ``dump_modify sort id``, no ``ITEM: TIME``) is read through
MDAnalysis (:class:`MDAnalysis.coordinates.LAMMPS.DumpReader`): positions, velocities and forces
from its own columns, ``radius``, ``omegaz`` and ``tqz`` as *additional columns*.  MDAnalysis
keeps positions, velocities and forces in float32 (relative precision ~6e-8, i.e. ~1e-10 m on a
1 cm layer: fine for the geometry, well below any overlap ``h`` of interest).

``contacts.dump`` (``dump local``) is read by :class:`LocalDumpReader`, a streaming parser of our
own: rows in no fixed order, each contact once, ids in either order; the pair is keyed as
``(min id, max id)`` and the rows of each frame are sorted by that key.  Columns ``id1 id2 r N_s
T_s a h hdot`` (or the raw LAMMPS names ``c_ids[1] c_ids[2] c_pc[1] ... c_pc[6]``, mapped in that
order).  ``ITEM: TIME`` is optional.

Both readers (and ``.gz`` files):

* yield one frame at a time (memory O(one frame));
* keep the *later* of two consecutive frames with the same timestep (a restarted run appends and
  rewrites its first step); a timestep that goes backwards is an error;
* warn about a truncated last frame and skip it (the complete frames are still read);
* raise :class:`sinternet.errors.UserError` (one line) for a missing or empty file, a missing
  column (named) or malformed data.

:func:`paired_frames` walks both files together and checks that they hold the same timesteps,
naming the first mismatch.  Where float32 is too coarse (comparing a dense re-run with its run
to 1e-7 R, :mod:`sinternet.refine`), :func:`read_text_frames` parses any dump as text in float64.
"""

from __future__ import annotations

import gzip
import io
import json
import math
import os
import warnings
from dataclasses import dataclass
from itertools import islice
from pathlib import Path
from typing import IO, Callable, Iterator

import numpy as np

from sinternet.errors import UserError

#: Columns of the local dump, in the order the raw LAMMPS names map to them.
CONTACT_COLUMNS: tuple[str, ...] = ("id1", "id2", "r", "N_s", "T_s", "a", "h", "hdot")
#: The raw ``dump local`` names (without ``dump_modify colname``) for :data:`CONTACT_COLUMNS`.
RAW_CONTACT_COLUMNS: tuple[str, ...] = (
    "c_ids[1]", "c_ids[2]", "c_pc[1]", "c_pc[2]", "c_pc[3]", "c_pc[4]", "c_pc[5]", "c_pc[6]",
)
#: Per-atom columns without which nothing can be analysed.
REQUIRED_ATOM_COLUMNS: tuple[str, ...] = ("id", "x", "y", "radius")
#: Per-atom columns read when present (NaN-free ``None`` otherwise).
OPTIONAL_ATOM_COLUMNS: tuple[str, ...] = ("vx", "vy", "fx", "fy", "omegaz", "tqz")


class TruncatedFrameWarning(UserWarning):
    """The last frame of a dump is incomplete (the run was killed while writing); it is skipped."""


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


def open_text(path: str | Path) -> IO[str]:
    """Open a dump for reading as text, decompressing ``.gz`` transparently."""
    path = Path(path)
    if path.suffix == ".gz":
        return io.TextIOWrapper(gzip.open(path, "rb"), encoding="ascii", newline="\n")
    return open(path, "r", encoding="ascii", newline="\n")


def _check_file(path: Path, what: str) -> None:
    if not path.is_file():
        raise UserError(f"{what} not found: {path}")
    if path.stat().st_size == 0:
        raise UserError(f"{what} is empty: {path}")


def _dedup(frames: Iterator, path: Path) -> Iterator:
    """Yield frames, keeping the later of two consecutive frames with the same step."""
    prev = None
    for fr in frames:
        if prev is not None:
            if fr.step == prev.step:
                prev = fr  # a restart rewrote this step: the later one wins
                continue
            if fr.step < prev.step:
                raise UserError(
                    f"{path.name}: timestep goes backwards from {prev.step} to {fr.step}"
                )
            yield prev
        prev = fr
    if prev is not None:
        yield prev


# ----------------------------------------------------------------------------- local dump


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
        _check_file(self.path, "contact dump")
        self._columns: dict[str, int] | None = None

    def __iter__(self) -> Iterator[ContactFrame]:
        return _dedup(self._frames(), self.path)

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
            TruncatedFrameWarning, stacklevel=3,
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


def _contact_frame(step: int, time: float, box: np.ndarray, data: np.ndarray,
                   index: dict[str, int]) -> ContactFrame:
    a = data[:, index["id1"]].astype(np.int64)
    b = data[:, index["id2"]].astype(np.int64)
    id1, id2 = np.minimum(a, b), np.maximum(a, b)
    order = np.lexsort((id2, id1))
    cols = {k: np.ascontiguousarray(data[order, index[k]]) for k in CONTACT_COLUMNS[2:]}
    return ContactFrame(step=step, time=time, box=box, id1=id1[order], id2=id2[order], **cols)


# ----------------------------------------------------------------------------- per-atom dump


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
                counts.add(int(buf[k + len(key):end]))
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
        _check_file(self.path, "atom dump")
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
                raise UserError(f"{self.path.name}: column '{col}' missing from '{head[8].strip()}'")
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
        return _dedup(self._frames(), self.path)

    def _frames(self) -> Iterator[AtomFrame]:
        import MDAnalysis as mda

        extra = [c for c in ("radius", "omegaz", "tqz") if c in self.columns]
        try:
            with warnings.catch_warnings():
                # masses/types guessed by the topology parser: irrelevant here
                warnings.simplefilter("ignore")
                u = mda.Universe(str(self.path), format="LAMMPSDUMP", additional_columns=extra,
                                 dt=1.0)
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
                    step=int(ts.data["step"]), box=box, ids=ids,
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
                f"{self.path.name}: last frame is truncated; skipped", TruncatedFrameWarning,
                stacklevel=2,
            )


# ----------------------------------------------------------------------------- pairing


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


def paired_frames(atoms_path: str | Path | AtomDumpReader,
                  contacts_path: str | Path | LocalDumpReader, *,
                  dt: float | None = None) -> Iterator[tuple[AtomFrame, ContactFrame]]:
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
    contacts = (contacts_path if isinstance(contacts_path, LocalDumpReader)
                else LocalDumpReader(contacts_path, dt=dt))
    ia, ic = iter(atoms), iter(contacts)
    warned_time = False
    while True:
        fa = next(ia, None)
        fc = next(ic, None)
        if fa is None or fc is None:
            rest, other, name, rname = (fc, ic, atoms, contacts) if fa is None else \
                (fa, ia, contacts, atoms)
            if rest is None:
                return
            if name.truncated:
                n_extra = 1 + sum(1 for _ in other)
                warnings.warn(
                    f"{name.path.name} ends early (truncated); {n_extra} trailing frame(s) of "
                    f"{rname.path.name} from step {rest.step} skipped", TruncatedFrameWarning,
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


# ---------------------------------------------------------------------------------------------
# Full precision: frames parsed as text in float64 (MDAnalysis keeps positions in float32)
# ---------------------------------------------------------------------------------------------
@dataclass
class TextFrame:
    """One frame of a dump parsed as text in float64 (:func:`read_text_frames`)."""

    step: int
    time: float | None
    columns: list[str]
    data: np.ndarray

    def col(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]


def read_text_frames(path: str | os.PathLike, keep: Callable[[int, float | None], bool]
                     = lambda s, t: True, stop_after: int | None = None) -> list[TextFrame]:
    """Frames of a per-atom or local dump (``.gz`` too) for which ``keep(step, time)`` holds.

    A frame repeated with the same step keeps the later copy; reading stops after the first
    frame with a step above ``stop_after``.
    """
    frames: dict[int, TextFrame] = {}
    with open_text(Path(path)) as fh:
        pending_time = None
        while True:
            line = fh.readline()
            if not line:
                break
            if line.startswith("ITEM: TIME") and not line.startswith("ITEM: TIMESTEP"):
                pending_time = float(fh.readline())
                continue
            if not line.startswith("ITEM: TIMESTEP"):
                continue
            step = int(fh.readline())
            fh.readline()
            n = int(fh.readline())
            for _ in range(5):  # ITEM: BOX BOUNDS, its 3 lines, ITEM: ATOMS/ENTRIES ...
                header = fh.readline()
            cols = header.split()[2:]
            rows = [fh.readline() for _ in range(n)]
            t, pending_time = pending_time, None
            if stop_after is not None and step > stop_after:
                break
            if keep(step, t):
                data = (np.loadtxt(rows, ndmin=2) if n else np.zeros((0, len(cols))))
                frames[step] = TextFrame(step, t, cols, data.reshape(n, len(cols)))
    return [frames[s] for s in sorted(frames)]


def truncate_dump(path: Path, step: int) -> int:
    """Cut a LAMMPS dump (per-atom or local, with or without ``ITEM: TIME``) before ``step``.

    Frames of timestep >= ``step`` are removed (the resumed run writes them again).  Returns
    the number of frames kept.
    """
    if not path.exists():
        return 0
    kept = 0
    cut = None
    frame_start = 0  # offset where the current frame starts (its ITEM: TIME, if any)
    with path.open("rb") as fh:
        offset = 0
        pending_time = None  # offset of an "ITEM: TIME" line that opens the next frame
        expect = None
        for line in fh:
            if expect == "time":
                expect = None
            elif expect == "step":
                expect = None
                if int(line.split()[0]) >= step:
                    cut = frame_start
                    break
                kept += 1
            elif line.startswith(b"ITEM: TIME") and not line.startswith(b"ITEM: TIMESTEP"):
                pending_time = offset
                expect = "time"
            elif line.startswith(b"ITEM: TIMESTEP"):
                frame_start = pending_time if pending_time is not None else offset
                pending_time = None
                expect = "step"
            offset += len(line)
    if cut is not None:
        with path.open("r+b") as fh:
            fh.truncate(cut)
    return kept
