"""LAMMPS data files and the metadata JSON of a packing."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import UserError
from ..physics import COPPER_DENSITY
from .base import Packing, _positive

# ---------------------------------------------------------------------------------------------
# Files
# ---------------------------------------------------------------------------------------------
_HEADER_TAG = "LAMMPS data file (atom_style sphere, SI units, 2D) written by sinternet:"


def write_data(
    packing: Packing, path: str | Path, density: float = COPPER_DENSITY, box_margin: float = 3.0
) -> Path:
    """Write a LAMMPS data file for ``atom_style sphere`` (SI units, ``dimension 2``).

    The box is ``+- box_margin`` circle radii in x and y (free sintering never reaches it) and
    ``+-`` twice the largest diameter in z; all z are 0.  Columns of ``Atoms # sphere``:
    ``atom-ID atom-type diameter density x y z`` with 1-based ids.  Floats are written with
    ``repr`` so that the file round-trips exactly (the overlap h0 ~ 1e-7 m survives).  The first
    line (which LAMMPS skips) carries the packing's metadata as JSON for :func:`read_data`.
    """
    density = _positive("the density", density)
    box_margin = _positive("the box margin", box_margin)
    half = box_margin * packing.circle_radius
    if packing.n and packing.layer_radius >= half:
        raise UserError(f"box margin {box_margin:g} circle radii does not hold the packing")
    half = float(half)
    zhalf = 4.0 * float(packing.radii.max()) if packing.n else 1.0
    meta = {
        "method": packing.method,
        "seed": packing.seed,
        "N": packing.n,
        "circle_diameter": packing.circle_diameter,
        "h0_over_R": packing.h0_over_R,
        "density": density,
        "params": packing.params,
    }
    lines = [
        f"{_HEADER_TAG} {json.dumps(meta, sort_keys=True)}",
        "",
        f"{packing.n} atoms",
        "1 atom types",
        "",
        f"{-half!r} {half!r} xlo xhi",
        f"{-half!r} {half!r} ylo yhi",
        f"{-zhalf!r} {zhalf!r} zlo zhi",
        "",
        "Atoms # sphere",
        "",
    ]
    # float(): repr of a numpy scalar is "np.float64(...)"; repr of a float is exact
    diameters = (2.0 * packing.radii).tolist()
    xs, ys = packing.positions[:, 0].tolist(), packing.positions[:, 1].tolist()
    for k in range(packing.n):
        lines.append(f"{k + 1} 1 {diameters[k]!r} {density!r} {xs[k]!r} {ys[k]!r} 0.0")
    path = Path(path)
    path.write_text("\n".join(lines) + "\n")
    return path


def read_data(path: str | Path) -> Packing:
    """Read a data file written by :func:`write_data` back into a :class:`Packing`.

    Files without the sinternet header line are read too (method ``"unknown"``, the circle
    taken as the smallest centred circle holding the centres); ``params["density"]`` holds the
    mean density of the file.

    Raises
    ------
    UserError
        Missing file or a file that is not an ``atom_style sphere`` data file.
    """
    meta, rows = _atom_rows(Path(path))
    ids = np.array([int(r[0]) for r in rows])
    data = np.array([[float(v) for v in r[2:7]] for r in rows])
    order = np.argsort(ids, kind="stable")
    data = data[order]
    positions = data[:, 2:4]
    radii = 0.5 * data[:, 0]
    params = dict(meta.get("params", {}))
    params["density"] = float(meta.get("density", data[:, 1].mean()))
    if "circle_diameter" in meta:
        diameter = float(meta["circle_diameter"])
    else:
        diameter = 2.0 * float(np.max(np.hypot(positions[:, 0], positions[:, 1]))) or 1.0
    return Packing(
        positions=positions,
        radii=radii,
        circle_diameter=diameter,
        seed=meta.get("seed"),
        method=meta.get("method", "unknown"),
        h0_over_R=float(meta.get("h0_over_R", math.nan)),
        params=params,
    )


def read_atom_ids(path: str | Path) -> np.ndarray:
    """The atom ids of a data file, in the order of :func:`read_data`'s discs (increasing)."""
    return np.sort(np.array([int(r[0]) for r in _atom_rows(Path(path))[1]], dtype=np.int64))


def _atom_rows(path: Path) -> tuple[dict[str, Any], list[list[str]]]:
    """The sinternet header's metadata and the rows of the Atoms section (checked)."""
    try:
        text = path.read_text().splitlines()
    except OSError as exc:
        raise UserError(f"cannot read data file {path}: {exc.strerror}") from None
    meta: dict[str, Any] = {}
    if text and text[0].startswith(_HEADER_TAG):
        meta = json.loads(text[0][len(_HEADER_TAG) :])
    n_atoms = None
    start = None
    for k, line in enumerate(text[1:], start=1):
        body = line.split("#", 1)[0].strip()
        if body.endswith(" atoms"):
            n_atoms = int(body.split()[0])
        if body == "Atoms":
            start = k + 1
            break
    if n_atoms is None or start is None:
        raise UserError(f"{path} is not a LAMMPS data file with an Atoms section")
    rows = []
    for line in text[start:]:
        body = line.split("#", 1)[0].strip()
        if not body:
            if rows:
                break
            continue
        rows.append(body.split())
    if len(rows) != n_atoms or any(len(r) < 7 for r in rows):
        raise UserError(f"{path}: expected {n_atoms} atom lines 'id type diameter density x y z'")
    return meta, rows


def write_metadata(packing: Packing, path: str | Path) -> Path:
    """Write the packing's figures (:meth:`Packing.stats`) as JSON."""
    path = Path(path)
    path.write_text(json.dumps(packing.stats(), indent=2, sort_keys=True) + "\n")
    return path
