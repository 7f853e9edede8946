"""Hand-built LAMMPS dumps in the exact format that ``inputs/in.sinter`` writes.

Used by the tests and by ``workflows/bench_analysis.py``.  A *frame* here is a plain dict:

``atoms``: ``ids`` (N,), ``pos`` (N, 2), ``radius`` (N,), optional ``vel``/``force`` (N, 2),
``omegaz``/``tqz`` (N,); ``contacts``: ``id1``, ``id2``, ``N_s`` and optional ``r``, ``T_s``,
``a``, ``h``, ``hdot`` (M,) (missing geometry is computed from the positions).
"""

from __future__ import annotations

import gzip
import io
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

HALF_BOX = 9.525e-3
ATOM_COLUMNS = "id type x y z vx vy vz radius fx fy fz omegaz tqz"
CONTACT_COLUMNS = "id1 id2 r N_s T_s a h hdot"
RAW_CONTACT_COLUMNS = "c_ids[1] c_ids[2] c_pc[1] c_pc[2] c_pc[3] c_pc[4] c_pc[5] c_pc[6]"


def _box_lines(half: float = HALF_BOX) -> str:
    return f"{-half:.6e} {half:.6e}\n{-half:.6e} {half:.6e}\n-5e-04 5e-04\n"


def _open(path: Path, mode: str):
    if str(path).endswith(".gz"):
        return gzip.open(path, mode + "t")
    return open(path, mode)


def atoms_frame_text(
    step: int,
    ids: np.ndarray,
    pos: np.ndarray,
    radius: np.ndarray,
    vel: np.ndarray | None = None,
    force: np.ndarray | None = None,
    omegaz: np.ndarray | None = None,
    columns: str = ATOM_COLUMNS,
) -> str:
    """One ``dump custom`` frame (sorted by id, no ``ITEM: TIME``) as text."""
    n = len(ids)
    order = np.argsort(ids)
    vel = np.zeros((n, 2)) if vel is None else np.asarray(vel)
    force = np.zeros((n, 2)) if force is None else np.asarray(force)
    omegaz = np.zeros(n) if omegaz is None else np.asarray(omegaz)
    values = {
        "id": ids,
        "type": np.ones(n, dtype=int),
        "x": pos[:, 0],
        "y": pos[:, 1],
        "z": np.zeros(n),
        "vx": vel[:, 0],
        "vy": vel[:, 1],
        "vz": np.zeros(n),
        "radius": radius,
        "fx": force[:, 0],
        "fy": force[:, 1],
        "fz": np.zeros(n),
        "omegaz": omegaz,
        "tqz": np.zeros(n),
    }
    cols = columns.split()
    out = io.StringIO()
    out.write(f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{n}\n")
    out.write("ITEM: BOX BOUNDS ff ff pp\n" + _box_lines())
    out.write("ITEM: ATOMS " + " ".join(cols) + "\n")
    table = np.column_stack([np.asarray(values[c], dtype=float)[order] for c in cols])
    fmt = ["%d" if c in ("id", "type") else "%.10g" for c in cols]
    np.savetxt(out, table, fmt=fmt)
    return out.getvalue()


def contacts_frame_text(
    step: int,
    contacts: dict,
    *,
    time: float | None = None,
    columns: str = CONTACT_COLUMNS,
    shuffle: np.random.Generator | None = None,
) -> str:
    """One ``dump local`` frame as text; ``time=None`` omits ``ITEM: TIME``."""
    id1 = np.asarray(contacts["id1"], dtype=int)
    m = len(id1)
    cols = [
        contacts[k] if k in contacts else np.zeros(m)
        for k in ("id1", "id2", "r", "N_s", "T_s", "a", "h", "hdot")
    ]
    order = np.arange(m) if shuffle is None else shuffle.permutation(m)
    out = io.StringIO()
    # LAMMPS's order with dump_modify time yes: ITEM: TIME comes before ITEM: TIMESTEP
    if time is not None:
        out.write(f"ITEM: TIME\n{float(time)!r}\n")
    out.write(f"ITEM: TIMESTEP\n{step}\n")
    out.write(f"ITEM: NUMBER OF ENTRIES\n{m}\nITEM: BOX BOUNDS ff ff pp\n" + _box_lines())
    out.write("ITEM: ENTRIES " + columns + "\n")
    if m:
        table = np.column_stack([np.asarray(c, dtype=float)[order] for c in cols])
        np.savetxt(out, table, fmt=["%d", "%d"] + ["%.10g"] * 6)
    return out.getvalue()


def geometry_contacts(
    pos: np.ndarray,
    radius: np.ndarray,
    pairs: Sequence[tuple[int, int]],
    N_s: Sequence[float],
    ids: np.ndarray | None = None,
    rng: np.random.Generator | None = None,
) -> dict:
    """Contacts dict for index pairs, with r, h, a (Coble, a = sqrt(2 h R)) from the geometry.

    When ``rng`` is given, the two ids of each row are randomly swapped (rows in any order).
    """
    pairs = np.asarray(pairs, dtype=int).reshape(-1, 2)
    ids = np.arange(1, len(pos) + 1) if ids is None else np.asarray(ids)
    i, j = pairs[:, 0], pairs[:, 1]
    r = np.linalg.norm(pos[i] - pos[j], axis=1)
    h = np.maximum(radius[i] + radius[j] - r, 0.0)
    reff = radius[i] * radius[j] / (radius[i] + radius[j])
    a = np.sqrt(2 * h * reff)
    id1, id2 = ids[i], ids[j]
    if rng is not None:
        swap = rng.random(len(i)) < 0.5
        id1, id2 = np.where(swap, id2, id1), np.where(swap, id1, id2)
    n = np.asarray(N_s, dtype=float)
    return {
        "id1": id1,
        "id2": id2,
        "r": r,
        "N_s": n,
        "T_s": 0.1 * np.abs(n),
        "a": a,
        "h": h,
        "hdot": np.full(len(i), 1e-12),
    }


def write_run(
    run_dir: Path,
    frames: Iterable[dict],
    *,
    gz: bool = False,
    time: bool = True,
    dt: float = 1.0,
    raw_columns: bool = False,
    atom_columns: str = ATOM_COLUMNS,
    rng: np.random.Generator | None = None,
) -> tuple[Path, Path]:
    """Write ``atoms.dump`` and ``contacts.dump`` (``.gz`` if asked) for a sequence of frames.

    Each frame dict holds ``step``, ``ids``, ``pos``, ``radius``, ``contacts`` and optionally
    ``vel``, ``force``, ``omegaz``.  Returns the two paths.
    """
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    suffix = ".gz" if gz else ""
    apath, cpath = run_dir / f"atoms.dump{suffix}", run_dir / f"contacts.dump{suffix}"
    columns = RAW_CONTACT_COLUMNS if raw_columns else CONTACT_COLUMNS
    with _open(apath, "w") as fa, _open(cpath, "w") as fc:
        for fr in frames:
            fa.write(
                atoms_frame_text(
                    fr["step"],
                    np.asarray(fr["ids"]),
                    np.asarray(fr["pos"]),
                    np.asarray(fr["radius"]),
                    fr.get("vel"),
                    fr.get("force"),
                    fr.get("omegaz"),
                    columns=atom_columns,
                )
            )
            fc.write(
                contacts_frame_text(
                    fr["step"],
                    fr["contacts"],
                    time=fr["step"] * dt if time else None,
                    columns=columns,
                    shuffle=rng,
                )
            )
    return apath, cpath


def frame(
    step: int,
    pos: np.ndarray,
    radius: np.ndarray | float,
    pairs,
    N_s,
    rng: np.random.Generator | None = None,
    **extra,
) -> dict:
    """A frame dict for :func:`write_run` from index pairs and normal forces."""
    pos = np.asarray(pos, dtype=float)
    radius = np.broadcast_to(np.asarray(radius, dtype=float), (len(pos),)).copy()
    ids = np.arange(1, len(pos) + 1)
    fr = {
        "step": step,
        "ids": ids,
        "pos": pos,
        "radius": radius,
        "contacts": geometry_contacts(pos, radius, pairs, N_s, ids, rng),
    }
    fr.update(extra)
    return fr


def touching_pairs(pos: np.ndarray, radius: np.ndarray | float, tol: float = 1e-9) -> np.ndarray:
    """Index pairs (i < j) whose discs touch or overlap: |x_i - x_j| <= R_i + R_j + tol."""
    from scipy.spatial import cKDTree

    pos = np.asarray(pos, dtype=float)
    radius = np.broadcast_to(np.asarray(radius, dtype=float), (len(pos),))
    pairs = cKDTree(pos).query_pairs(2 * radius.max() + tol, output_type="ndarray")
    d = np.linalg.norm(pos[pairs[:, 0]] - pos[pairs[:, 1]], axis=1)
    keep = d <= radius[pairs[:, 0]] + radius[pairs[:, 1]] + tol
    return pairs[keep]


def triangular_patch(nx_: int, ny: int, R: float, overlap: float = 0.0) -> np.ndarray:
    """Centres of a triangular lattice patch (rows offset by half a spacing), spacing 2R - overlap."""
    d = 2 * R - overlap
    pts = [
        ((ix + 0.5 * (iy % 2)) * d, iy * d * np.sqrt(3) / 2)
        for iy in range(ny)
        for ix in range(nx_)
    ]
    p = np.array(pts)
    return p - p.mean(axis=0)


def square_patch(nx_: int, ny: int, R: float, overlap: float = 0.0) -> np.ndarray:
    """Centres of a square lattice patch, spacing 2R - overlap."""
    d = 2 * R - overlap
    p = np.array([(ix * d, iy * d) for iy in range(ny) for ix in range(nx_)], dtype=float)
    return p - p.mean(axis=0)


def jittered_packing(
    n: int, R: float, rng: np.random.Generator, jitter: float = 0.02, overlap: float = 0.02
) -> tuple[np.ndarray, np.ndarray]:
    """About ``n`` discs on a jittered triangular lattice clipped to a circle; (pos, pairs)."""
    side = int(np.ceil(np.sqrt(n / 0.9069 * 1.3))) + 2
    pos = triangular_patch(side, side, R, overlap * R)
    pos = pos[np.argsort(np.linalg.norm(pos, axis=1), kind="stable")[:n]]
    pos = pos + rng.normal(scale=jitter * R, size=pos.shape)
    return pos, touching_pairs(pos, R)
