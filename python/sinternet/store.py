"""The HDF5 file of an analysed run (``sinternet analyze``): layout, writer and readers.

One file per run, written frame by frame by :func:`sinternet.analyze.analyze_run` (memory stays
O(one frame): datasets are extendible, gzip-compressed, filled in chunks).  ``F`` is the number of
analysed frames, ``N`` the number of atoms.  Row ``k`` of every per-frame array is analysed frame
``k``.  Every dataset carries a ``units`` attribute (``"1"`` for pure numbers).

Layout
------
``/`` attributes
    ``format = "sinternet-analysis"``, ``layout_version``, ``sinternet_version``, ``run_dir``,
    ``atoms_dump``, ``contacts_dump`` (absolute paths), ``high_factor``, ``every``,
    ``min_chain_particles``, ``close_fraction``, ``dt`` (s, NaN if unknown), ``units`` (JSON
    ``{"length": "m", "time": "s", "force": "N", ...}``), ``n_frames``, ``n_atoms``, ``created``;
    ``run_json`` / ``summary_json`` / ``config_toml``: the text of those files of RUN_DIR when
    present.
``/series/<name>`` (F,) - one value per analysed frame
    Fixed names: ``step``, ``time`` (s), ``contacts``, ``coordination``, ``frac_attractive``,
    ``mean_abs_N`` (N), ``new_contacts``, ``new_contacts_high``, ``high_force_chains``,
    ``rings``, ``pore_area`` (m^2), ``polygons`` (F, K: column k = closed polygons with k sides).
    Also: ``frac_repulsive``, ``high_contacts``, ``lost_contacts``,
    ``new_contacts_high_attractive``, ``new_contacts_high_repulsive``, ``rattlers``,
    ``components``, ``coordination_hist`` (F, K: particles with k contacts),
    ``coordination_nonrattler``, ``faces_closed``, ``open_polygons``, ``open_pore_area`` (m^2),
    ``open_polygon_sides``
    (F, K), ``crossings_dropped``, ``max_chain_particles``, ``ring_ratio_mean``,
    ``hull_area`` (m^2), ``relative_density``, ``shrinkage``, ``gyration_radius`` (m),
    ``gyration_ratio``, ``force_hist`` (F, B: histogram of ``N_s/<|N_s|>`` over the B + 1 bin
    edges ``force_hist_edges``, also its ``edges`` attribute; the outer bins are open),
    ``tracked_split``, ``tracked_closed``.  Scalars without contacts (e.g. ``mean_abs_N``) are
    NaN; the 2D tables are zero-padded to the widest row.
``/atoms``
    ``id`` (N,); per frame ``position`` (F, N, 2) m, ``radius`` (F, N) m, ``degree`` (F, N),
    and when dumped ``velocity`` (F, N, 2) m/s, ``force`` (F, N, 2) N, ``omegaz`` (F, N) rad/s.
``/contacts`` - ragged: frame ``k`` owns rows ``offsets[k]:offsets[k+1]``, sorted by (id1, id2)
    ``offsets`` (F+1,), ``id1 < id2`` (atom ids), ``r``, ``N_s``, ``T_s``, ``a``, ``h``,
    ``hdot`` (as dumped), ``N_norm`` (``N_s/<|N_s|>``), ``high``, ``new`` (absent in the previous
    analysed frame), ``embedded`` (kept in the planar embedding), ``chain`` (index of its chain
    within the frame's ``/chains`` rows, -1 if none).
``/faces`` - ragged by frame, one row per face of the planar embedding (closed and outer)
    ``offsets`` (F+1,), ``sides``, ``area`` (signed shoelace, m^2), ``pore_area`` (m^2, 0 for
    outer faces), ``centroid`` (., 2) m, ``closed`` (bool), ``component``; the boundary walk of
    face row ``q`` is ``vertices[vertex_offsets[q]:vertex_offsets[q+1]]`` (atom ids).
``/open_polygons`` - ragged by frame: ``offsets``, ``sides`` (hull chords included), ``area``,
    ``pore_area`` (m^2), ``vertex_offsets``, ``vertices`` (atom ids along the walk).
``/chains`` - ragged by frame: ``offsets``, ``track``, ``n_particles``, ``n_contacts``,
    ``mean_abs_N``, ``max_abs_N``, ``n_repulsive``, ``n_attractive``, ``member_offsets``,
    ``members`` (atom ids).
``/chain_tracks`` - one row per chain track: ``id``, ``first_frame``, ``last_frame``,
    ``first_step``, ``last_step``, ``first_time``, ``last_time``, ``lifetime_frames``,
    ``lifetime`` (s), ``parent``, ``peak_size``, ``peak_value`` (largest mean |N_s|), ``censored``.
``/rings`` - ragged by frame: ``offsets``, ``track``, ``sign`` (of the boundary contacts),
    ``n_boundary``, ``n_inside``, ``F_on``, ``F_in``, ``ratio`` (F_in/F_on), ``member_offsets``,
    ``members`` (atom ids: the boundary in order, then the inside particles).
``/ring_tracks`` - as ``/chain_tracks`` (``peak_value`` = largest F_on, plus ``sign``).
``/tracking`` - the closed polygons (>= 4 sides) of the first analysed frame, P of them
    ``face`` (row within frame 0 of ``/faces``), ``sides``, ``vertex_offsets``, ``vertices``
    (atom ids), ``initial_pore_area``, ``closed_frame`` (first frame from which on the pore
    area inside stays <= close_fraction of the initial, -1 if it is open at the end); per frame
    (F, P): ``n_inside`` (closed faces whose centroid lies inside), ``n_triangles``,
    ``max_sides``, ``pore_area`` (NaN where no face lies inside: the polygon merged into a
    larger face), ``area``.

Reading back: :func:`read_series`, :func:`read_frame`, :func:`read_faces`,
:func:`load_frame_graph`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import h5py
import networkx as nx
import numpy as np

from sinternet.errors import UserError

FORMAT = "sinternet-analysis"
#: The ``/series`` names other tools rely on (one value per analysed frame).
FIXED_SERIES: tuple[str, ...] = (
    "step",
    "time",
    "contacts",
    "coordination",
    "frac_attractive",
    "mean_abs_N",
    "new_contacts",
    "new_contacts_high",
    "high_force_chains",
    "rings",
    "pore_area",
    "polygons",
)
LAYOUT_VERSION = 1

#: SI units of the datasets (by base name); anything not listed is a pure number ("1").
UNITS: dict[str, str] = {
    "time": "s",
    "mean_abs_N": "N",
    "pore_area": "m^2",
    "hull_area": "m^2",
    "area": "m^2",
    "gyration_radius": "m",
    "position": "m",
    "radius": "m",
    "velocity": "m/s",
    "force": "N",
    "omegaz": "rad/s",
    "r": "m",
    "N_s": "N",
    "T_s": "N",
    "a": "m",
    "h": "m",
    "hdot": "m/s",
    "centroid": "m",
    "max_abs_N": "N",
    "F_on": "N",
    "F_in": "N",
    "initial_pore_area": "m^2",
    "first_time": "s",
    "last_time": "s",
    "lifetime": "s",
}
RUN_UNITS = {
    "length": "m",
    "time": "s",
    "force": "N",
    "velocity": "m/s",
    "area": "m^2",
    "angular_velocity": "rad/s",
}


class _Column:
    """An extendible dataset filled by appending rows, flushed in blocks."""

    def __init__(
        self, h5: h5py.File, path: str, dtype: Any, tail: tuple[int, ...] = (), block: int = 65536
    ) -> None:
        row = int(np.prod(tail)) if tail else 1
        chunk = max(1, min(block, (1 << 16) // row))
        self.ds = h5.create_dataset(
            path,
            shape=(0, *tail),
            maxshape=(None, *tail),
            dtype=dtype,
            chunks=(chunk, *tail),
            compression="gzip",
            compression_opts=1,
            shuffle=True,
        )
        self.ds.attrs["units"] = UNITS.get(path.rsplit("/", 1)[-1], "1")
        self.dtype = np.dtype(dtype)
        self.tail = tail
        self.flush_rows = max(chunk, block // row)
        self.pending: list[np.ndarray] = []
        self.n_pending = 0

    def append(self, rows: Any) -> None:
        arr = np.asarray(rows, dtype=self.dtype)
        if arr.ndim == len(self.tail):
            arr = arr[None]
        self.pending.append(arr)
        self.n_pending += len(arr)
        if self.n_pending >= self.flush_rows:
            self.flush()

    def flush(self) -> None:
        if not self.pending:
            return
        data = np.concatenate(self.pending)
        n0 = self.ds.shape[0]
        self.ds.resize(n0 + len(data), axis=0)
        self.ds[n0:] = data
        self.pending, self.n_pending = [], 0


class _Hist:
    """A (rows, K) integer table whose width K grows as needed (histogram per frame)."""

    def __init__(self, h5: h5py.File, path: str, block: int = 256) -> None:
        self.ds = h5.create_dataset(
            path,
            shape=(0, 1),
            maxshape=(None, None),
            dtype=np.int64,
            chunks=(block, 16),
            compression="gzip",
            compression_opts=1,
        )
        self.ds.attrs["units"] = "1"
        self.block = block
        self.pending: list[np.ndarray] = []

    def append(self, row: np.ndarray) -> None:
        self.pending.append(np.asarray(row, dtype=np.int64))
        if len(self.pending) >= self.block:
            self.flush()

    def flush(self) -> None:
        if not self.pending:
            return
        width = max(self.ds.shape[1], max(len(r) for r in self.pending))
        data = np.zeros((len(self.pending), width), dtype=np.int64)
        for k, r in enumerate(self.pending):
            data[k, : len(r)] = r
        n0 = self.ds.shape[0]
        self.ds.resize((n0 + len(data), width))
        self.ds[n0:] = data
        self.pending = []


class _Ragged:
    """A group of columns ragged by frame (``offsets``), optionally with member lists."""

    def __init__(
        self,
        h5: h5py.File,
        group: str,
        columns: Mapping[str, tuple],
        members: tuple[str, str] | None = None,
    ) -> None:
        self.group = group
        self.cols = {
            name: _Column(h5, f"{group}/{name}", dt, tail) for name, (dt, tail) in columns.items()
        }
        self.offsets = _Column(h5, f"{group}/offsets", np.int64)
        self.offsets.append([0])
        self.n_rows = 0
        self.members = None
        if members is not None:
            off_name, val_name = members
            self.members = (
                _Column(h5, f"{group}/{off_name}", np.int64),
                _Column(h5, f"{group}/{val_name}", np.int64),
            )
            self.members[0].append([0])
            self.n_members = 0

    def append(
        self,
        columns: Mapping[str, np.ndarray],
        members: list[np.ndarray] | tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        n = None
        for name, col in self.cols.items():
            arr = np.asarray(columns[name])
            n = len(arr) if n is None else n
            if len(arr) != n:
                raise ValueError(f"{self.group}/{name}: {len(arr)} rows, expected {n}")
            col.append(arr.reshape((n, *col.tail)))
        self.n_rows += n or 0
        self.offsets.append([self.n_rows])
        if self.members is not None:
            # members: a list of arrays, or (flat values, lengths) to avoid splitting
            if isinstance(members, tuple):
                flat, lengths = np.asarray(members[0]), np.asarray(members[1], dtype=np.int64)
            else:
                members = members or []
                lengths = np.array([len(m) for m in members], dtype=np.int64)
                flat = np.concatenate(members) if len(members) else np.zeros(0, np.int64)
            self.members[0].append(self.n_members + np.cumsum(lengths))
            if len(flat):
                self.members[1].append(flat)
            self.n_members += int(lengths.sum())

    def flush(self) -> None:
        for col in self.cols.values():
            col.flush()
        self.offsets.flush()
        if self.members is not None:
            for col in self.members:
                col.flush()


F8, I8, B1 = np.float64, np.int64, np.bool_
CONTACT_COLS = {
    "id1": (I8, ()),
    "id2": (I8, ()),
    "r": (F8, ()),
    "N_s": (F8, ()),
    "T_s": (F8, ()),
    "a": (F8, ()),
    "h": (F8, ()),
    "hdot": (F8, ()),
    "N_norm": (F8, ()),
    "high": (B1, ()),
    "new": (B1, ()),
    "embedded": (B1, ()),
    "chain": (np.int32, ()),
}
FACE_COLS = {
    "sides": (I8, ()),
    "area": (F8, ()),
    "pore_area": (F8, ()),
    "centroid": (F8, (2,)),
    "closed": (B1, ()),
    "component": (I8, ()),
}
OPEN_COLS = {"sides": (I8, ()), "area": (F8, ()), "pore_area": (F8, ())}
CHAIN_COLS = {
    "track": (I8, ()),
    "n_particles": (I8, ()),
    "n_contacts": (I8, ()),
    "mean_abs_N": (F8, ()),
    "max_abs_N": (F8, ()),
    "n_repulsive": (I8, ()),
    "n_attractive": (I8, ()),
}
RING_COLS = {
    "track": (I8, ()),
    "sign": (I8, ()),
    "n_boundary": (I8, ()),
    "n_inside": (I8, ()),
    "F_on": (F8, ()),
    "F_in": (F8, ()),
    "ratio": (F8, ()),
}
TRACK_PER_FRAME = {"n_inside": I8, "n_triangles": I8, "max_sides": I8, "pore_area": F8, "area": F8}


class RunWriter:
    """Write the analysis of one run frame by frame (layout in the module docstring).

    Parameters
    ----------
    path : str or Path
        Output HDF5 file (overwritten).
    atom_ids : numpy.ndarray
        (N,) atom ids (fixed for the run).
    attrs : mapping
        Root attributes (provenance, parameters).
    has_velocity, has_force, has_omegaz : bool
        Which optional per-atom arrays are stored.
    """

    def __init__(
        self,
        path: str | Path,
        atom_ids: np.ndarray,
        attrs: Mapping[str, Any],
        *,
        has_velocity: bool = False,
        has_force: bool = False,
        has_omegaz: bool = False,
    ) -> None:
        self.path = Path(path)
        try:
            # a small chunk cache: rows are appended once, so caching chunks only costs memory
            self.h5 = h5py.File(self.path, "w", rdcc_nbytes=1 << 18)
        except OSError as exc:
            raise UserError(f"cannot write {self.path}: {exc}") from None
        h5 = self.h5
        h5.attrs["format"] = FORMAT
        h5.attrs["layout_version"] = LAYOUT_VERSION
        h5.attrs["units"] = json.dumps(RUN_UNITS)
        for k, v in attrs.items():
            h5.attrs[k] = v
        n = len(atom_ids)
        self.n_atoms = n
        h5.create_dataset("atoms/id", data=np.asarray(atom_ids, dtype=np.int64))
        blk = max(1, 4096 // max(n, 1)) * max(n, 1)
        self.atoms = {
            "position": _Column(h5, "atoms/position", F8, (n, 2), blk),
            "radius": _Column(h5, "atoms/radius", F8, (n,), blk),
            "degree": _Column(h5, "atoms/degree", np.int32, (n,), blk),
        }
        if has_velocity:
            self.atoms["velocity"] = _Column(h5, "atoms/velocity", np.float32, (n, 2), blk)
        if has_force:
            self.atoms["force"] = _Column(h5, "atoms/force", np.float32, (n, 2), blk)
        if has_omegaz:
            self.atoms["omegaz"] = _Column(h5, "atoms/omegaz", F8, (n,), blk)
        self.series: dict[str, _Column | _Hist] = {}
        self.contacts = _Ragged(h5, "contacts", CONTACT_COLS)
        self.faces = _Ragged(h5, "faces", FACE_COLS, ("vertex_offsets", "vertices"))
        self.open = _Ragged(h5, "open_polygons", OPEN_COLS, ("vertex_offsets", "vertices"))
        self.chains = _Ragged(h5, "chains", CHAIN_COLS, ("member_offsets", "members"))
        self.rings = _Ragged(h5, "rings", RING_COLS, ("member_offsets", "members"))
        self.tracking: dict[str, _Column] | None = None
        self.n_frames = 0

    def set_tracking(
        self,
        face: np.ndarray,
        sides: np.ndarray,
        vertex_offsets: np.ndarray,
        vertices: np.ndarray,
        initial_pore_area: np.ndarray,
    ) -> None:
        """Describe the polygons followed from the first frame (``/tracking``)."""
        g = self.h5.require_group("tracking")
        for name, arr in (
            ("face", face),
            ("sides", sides),
            ("vertex_offsets", vertex_offsets),
            ("vertices", vertices),
            ("initial_pore_area", initial_pore_area),
        ):
            ds = g.create_dataset(name, data=np.asarray(arr))
            ds.attrs["units"] = UNITS.get(name, "1")
        p = len(face)
        # HDF5 cannot chunk a zero-width axis: without polygons the (F, 0) tables are made last
        self.tracking = (
            {
                name: _Column(self.h5, f"tracking/{name}", dt, (p,), 4096)
                for name, dt in TRACK_PER_FRAME.items()
            }
            if p
            else None
        )
        self._empty_tracking = p == 0

    def append(self, rec: Mapping[str, Any]) -> None:
        """Append one analysed frame (a record from :func:`sinternet.analyze.analyze_frame`)."""
        for name, value in rec["series"].items():
            col = self.series.get(name)
            if col is None:
                dt = np.int64 if isinstance(value, (int, np.integer)) else F8
                col = self.series[name] = _Column(self.h5, f"series/{name}", dt, (), 4096)
            col.append([value])
        for name, row in rec["hist"].items():
            col = self.series.get(name)
            if col is None:
                col = self.series[name] = _Hist(self.h5, f"series/{name}")
            col.append(row)
        for name, arr in rec["atoms"].items():
            if name in self.atoms:
                self.atoms[name].append(arr)
        self.contacts.append(rec["contacts"])
        self.faces.append(rec["faces"], rec["face_vertices"])
        self.open.append(rec["open"], rec["open_vertices"])
        self.chains.append(rec["chains"], rec["chain_members"])
        self.rings.append(rec["rings"], rec["ring_members"])
        if self.tracking is not None and rec.get("tracking") is not None:
            for name, col in self.tracking.items():
                col.append(rec["tracking"][name])
        self.n_frames += 1

    def finish(
        self,
        tables: Mapping[str, Mapping[str, np.ndarray]],
        extra: Mapping[str, Mapping[str, np.ndarray]] | None = None,
        attrs: Mapping[str, Any] | None = None,
    ) -> None:
        """Flush everything, write the whole-run tables (tracks) and close the file."""
        for col in list(self.series.values()) + list(self.atoms.values()):
            col.flush()
        for rag in (self.contacts, self.faces, self.open, self.chains, self.rings):
            rag.flush()
        if self.tracking is not None:
            for col in self.tracking.values():
                col.flush()
        for group, cols in list(tables.items()) + list((extra or {}).items()):
            g = self.h5.require_group(group)
            for name, arr in cols.items():
                if name in g:
                    del g[name]
                ds = g.create_dataset(name, data=np.asarray(arr))
                ds.attrs["units"] = UNITS.get(name, "1")
        if getattr(self, "_empty_tracking", False):
            for name, dt in TRACK_PER_FRAME.items():
                self.h5.create_dataset(f"tracking/{name}", shape=(self.n_frames, 0), dtype=dt)
        self.h5.attrs["n_frames"] = self.n_frames
        self.h5.attrs["n_atoms"] = self.n_atoms
        for k, v in (attrs or {}).items():
            self.h5.attrs[k] = v
        self.h5.close()

    def abort(self) -> None:
        """Close the file after an error (what was flushed stays readable)."""
        try:
            self.h5.close()
        except Exception:  # noqa: BLE001 - best effort on the error path
            pass


# ----------------------------------------------------------------------------- readers


def _open(h5path: str | Path) -> h5py.File:
    try:
        f = h5py.File(h5path, "r")
    except (OSError, FileNotFoundError) as exc:
        raise UserError(f"cannot read {h5path}: {exc}") from None
    if f.attrs.get("format") != FORMAT:
        f.close()
        raise UserError(f"{h5path} is not a sinternet analysis file")
    return f


def _frame_slice(f: h5py.File, group: str, frame: int) -> slice:
    off = f[f"{group}/offsets"]
    n = off.shape[0] - 1
    if not -n <= frame < n:
        raise UserError(f"frame {frame} out of range (the file has {n} frames)")
    frame %= n
    lo, hi = off[frame : frame + 2]
    return slice(int(lo), int(hi))


def read_series(h5path: str | Path) -> dict[str, np.ndarray]:
    """All ``/series`` arrays of an analysis file."""
    with _open(h5path) as f:
        return {name: ds[()] for name, ds in f["series"].items()}


def read_frame(h5path: str | Path, frame: int) -> dict[str, Any]:
    """Atoms and contacts of one analysed frame.

    Returns
    -------
    dict
        ``step``, ``time``, ``ids``, ``pos``, ``radius`` and ``contacts`` (dict of the
        ``/contacts`` columns for that frame).
    """
    with _open(h5path) as f:
        sl = _frame_slice(f, "contacts", frame)
        n = f["series/step"].shape[0]
        k = frame % n
        out = {
            "step": int(f["series/step"][k]),
            "time": float(f["series/time"][k]),
            "ids": f["atoms/id"][()],
            "pos": f["atoms/position"][k],
            "radius": f["atoms/radius"][k],
            "high_factor": float(f.attrs.get("high_factor", 1.0)),
        }
        out["contacts"] = {name: ds[sl] for name, ds in f["contacts"].items() if name != "offsets"}
    return out


def read_faces(h5path: str | Path, frame: int) -> dict[str, Any]:
    """The faces of one analysed frame: their columns and ``vertices`` (list of id arrays)."""
    with _open(h5path) as f:
        sl = _frame_slice(f, "faces", frame)
        out = {
            name: ds[sl]
            for name, ds in f["faces"].items()
            if name not in ("offsets", "vertex_offsets", "vertices")
        }
        voff = f["faces/vertex_offsets"][sl.start : sl.stop + 1]
        verts = f["faces/vertices"][int(voff[0]) : int(voff[-1])] if len(voff) else np.zeros(0)
        out["vertices"] = np.split(verts, voff[1:-1] - voff[0]) if len(voff) > 1 else []
    return out


def load_frame_graph(h5path: str | Path, frame: int) -> nx.Graph:
    """One analysed frame of an analysis file as a networkx graph.

    Nodes are atom ids (``pos``, ``radius``); edges are contacts with every ``/contacts`` column
    of that frame as attributes (``N_s``, ``T_s``, ``a``, ``h``, ``r``, ``hdot``, ``N_norm``,
    ``high``, ``new``, ``embedded``, ``chain``) plus ``sign``.  Negative ``frame`` counts from
    the end.
    """
    fr = read_frame(h5path, frame)
    g = nx.Graph(step=fr["step"], time=fr["time"], high_factor=fr["high_factor"])
    g.add_nodes_from(
        (int(k), {"pos": (float(p[0]), float(p[1])), "radius": float(r)})
        for k, p, r in zip(fr["ids"], fr["pos"], fr["radius"])
    )
    c = fr["contacts"]
    names = [n for n in c if n not in ("id1", "id2")]
    cols = {n: c[n].tolist() for n in names}
    N_s = c["N_s"]
    g.graph["mean_abs_N"] = float(np.mean(np.abs(N_s))) if len(N_s) else float("nan")
    sign = np.sign(N_s).astype(int).tolist()
    for k, (a, b) in enumerate(zip(c["id1"].tolist(), c["id2"].tolist())):
        attrs = {n: cols[n][k] for n in names}
        attrs["sign"] = sign[k]
        g.add_edge(a, b, **attrs)
    return g
