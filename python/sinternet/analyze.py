"""``sinternet analyze``: dumps of a run -> contact and force networks -> one HDF5 file.

:func:`analyze_run` streams the paired frames of ``atoms.dump`` and ``contacts.dump`` (memory
O(one frame)), computes every measure with :func:`analyze_frame` and writes them with
:class:`sinternet.store.RunWriter` (layout in :mod:`sinternet.store`).

Definitions of the scalar series (the network measures are defined in the docstrings of
:mod:`sinternet.network.polygons`, :mod:`~sinternet.network.forces` and
:mod:`~sinternet.network.events`):

``contacts``
    Number of rows of the contact dump in the frame (``M``).
``coordination``
    Mean coordination number ``Z = 2 M / N`` over all ``N`` particles (rattlers included);
    ``coordination_nonrattler`` excludes the particles without contact; ``coordination_hist``
    counts the particles with ``k`` contacts.
``frac_attractive`` / ``frac_repulsive``
    Fraction of contacts with ``N_s < 0`` / ``N_s > 0`` (NaN without contacts).
``mean_abs_N``
    ``<|N_s|>``, the mean of ``|N_s|`` over the frame's contacts (N).
``force_hist``
    Histogram of ``N_s / <|N_s|>`` over fixed bin edges (the dataset's ``edges`` attribute).
``hull_area``
    Area of the convex hull of the discs (of 64 points on the circle of every disc that can
    touch the hull), m^2.
``relative_density``
    ``(sum pi R^2 - sum over contacts of the lens area) / hull_area``: the area fraction of
    solid within the layer's convex outline.
``shrinkage``
    Linear shrinkage of the layer relative to the first analysed frame,
    ``1 - sqrt(hull_area / hull_area[0])``.
``gyration_radius`` / ``gyration_ratio``
    ``R_g = sqrt(<|x - <x>|^2>)`` of the centres, and ``R_g / R_g[0]``.
``tracked_split`` / ``tracked_closed``
    Initial polygons (>= 4 sides) holding more than one closed face now / already closed.
"""

from __future__ import annotations

import datetime as _dt
import math
import os
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import ConvexHull

import sinternet
from sinternet.dumps import (
    AtomDumpReader,
    AtomFrame,
    ContactFrame,
    LocalDumpReader,
    find_dumps,
    paired_frames,
    run_timestep,
)
from sinternet.errors import UserError
from sinternet.network.events import OverlapTracker, contact_keys, new_contacts
from sinternet.network.forces import force_chains, force_rings, high_force_mask
from sinternet.network.graphs import contact_rows
from sinternet.network.polygons import lens_area, open_polygons, planar_faces, planarize, pore_areas
from sinternet.network.tracking import PolygonTracker
from sinternet.store import RunWriter

#: Bin edges of ``/series/force_hist`` (in units of <|N_s|>); the outer bins are open.
FORCE_EDGES = np.concatenate([[-np.inf], np.linspace(-10.0, 10.0, 81), [np.inf]])
MIN_CHAIN_PARTICLES = 3
CLOSE_FRACTION = 0.01


def disc_hull_area(pos: np.ndarray, radius: np.ndarray, n_points: int = 64) -> float:
    """Area of the convex hull of a set of discs (see ``hull_area`` in the module docstring)."""
    if len(pos) == 0:
        return 0.0
    if len(pos) < 3:
        cand = np.arange(len(pos))
    else:
        try:
            hull = ConvexHull(pos)
            # a disc reaches the hull only if its centre is within R_max - R_i of the centres'
            # hull; the margin also covers the facet-normal discretisation of that test
            spread = float(radius.max() - radius.min())
            dist = (pos @ hull.equations[:, :2].T + hull.equations[:, 2]).max(axis=1)
            cand = np.flatnonzero(dist >= -2 * spread - 1e-12 * float(radius.max()))
        except Exception:  # noqa: BLE001 - collinear centres: use every disc
            cand = np.arange(len(pos))
    t = np.linspace(0, 2 * np.pi, n_points, endpoint=False)
    ring = np.stack([np.cos(t), np.sin(t)], axis=1)
    pts = (pos[cand, None, :] + radius[cand, None, None] * ring[None]).reshape(-1, 2)
    return float(ConvexHull(pts).volume)


@dataclass
class AnalysisState:
    """What one frame's analysis needs from the previous ones."""

    high_factor: float = 1.0
    key_base: int = 0
    frame: int = -1
    prev_keys: np.ndarray | None = None
    polygons: PolygonTracker | None = None
    chains: OverlapTracker = field(default_factory=OverlapTracker)
    rings: OverlapTracker = field(default_factory=OverlapTracker)
    hull0: float = math.nan
    rg0: float = math.nan


def _split_lengths(values: np.ndarray, lengths: np.ndarray) -> list[np.ndarray]:
    return np.split(values, np.cumsum(lengths)[:-1]) if len(lengths) else []


def analyze_frame(atoms: AtomFrame, contacts: ContactFrame, state: AnalysisState) -> dict[str, Any]:
    """Every measure of one frame, as a record for :meth:`sinternet.store.RunWriter.append`.

    Parameters
    ----------
    atoms, contacts : AtomFrame, ContactFrame
        The paired frames (same step).
    state : AnalysisState
        Carried between frames (updated in place).

    Returns
    -------
    dict
        ``series`` (name -> scalar), ``hist`` (name -> 1D counts), ``atoms``, ``contacts``,
        ``faces`` / ``face_vertices``, ``open`` / ``open_vertices``, ``chains`` /
        ``chain_members``, ``rings`` / ``ring_members``, ``tracking`` and ``tracking_init``
        (first frame only).
    """
    state.frame += 1
    k = state.frame
    ids, pos, radius = atoms.ids, atoms.pos, atoms.radius
    n = atoms.n
    if state.key_base == 0:
        state.key_base = int(ids.max()) + 1 if n else 1
    i, j = contact_rows(ids, contacts.id1, contacts.id2, contacts.step)
    m = contacts.n
    N_s = contacts.N_s
    absN = np.abs(N_s)
    mean = float(absN.mean()) if m else math.nan
    with np.errstate(invalid="ignore", divide="ignore"):
        N_norm = N_s / mean if m else np.zeros(0)
    high = high_force_mask(N_s, state.high_factor)
    degree = np.bincount(np.concatenate([i, j]), minlength=n)

    new, lost = _new_and_lost(contacts, state)  # since the previous analysed frame

    # planar embedding, faces, pores, polygon lineage
    keep, faces, deg_emb, pore, pockets, tracking_init, tracked = _embedding(
        ids, pos, radius, i, j, state
    )

    chains, chain_members, chain_of_contact = _chains(ids, i, j, N_s, high, contacts, state)
    rings, ring_members, ring_ratio = _rings(ids, faces, keep, N_s, contacts, state)
    layer = _layer_geometry(pos, radius, i, j, m, k, state)

    new_high = new & high
    series = {
        "step": int(contacts.step),
        "time": float(contacts.time),
        "contacts": int(m),
        "coordination": 2.0 * m / n if n else math.nan,
        "coordination_nonrattler": 2.0 * m / max(int((degree > 0).sum()), 1),
        "rattlers": int((degree == 0).sum()),
        "components": int(len(np.unique(faces.component))) + int((deg_emb == 0).sum()),
        "frac_attractive": float((N_s < 0).mean()) if m else math.nan,
        "frac_repulsive": float((N_s > 0).mean()) if m else math.nan,
        "mean_abs_N": mean,
        "high_contacts": int(high.sum()),
        "new_contacts": int(new.sum()),
        "new_contacts_high": int(new_high.sum()),
        "new_contacts_high_attractive": int((new_high & (N_s < 0)).sum()),
        "new_contacts_high_repulsive": int((new_high & (N_s > 0)).sum()),
        "lost_contacts": int(lost),
        "high_force_chains": int(len(chains["n_particles"])),
        "max_chain_particles": int(chains["n_particles"].max())
        if len(chains["n_particles"])
        else 0,
        "rings": int(len(rings["sign"])),
        "ring_ratio_mean": float(np.nanmean(ring_ratio))
        if len(ring_ratio) and np.any(np.isfinite(ring_ratio))
        else math.nan,
        "pore_area": float(pore[faces.closed].sum()),
        "faces_closed": int(faces.closed.sum()),
        "open_polygons": int(pockets.n),
        "open_pore_area": float(pockets.pore_area.sum()),
        "crossings_dropped": int((~keep).sum()),
        **layer,
        "tracked_split": int((tracked["n_inside"] > 1).sum()),
        "tracked_closed": int((state.polygons.closed_frame >= 0).sum()),
    }
    return {
        "series": series,
        "hist": _histograms(faces, degree, pockets, N_norm),
        "atoms": _atoms_record(atoms, degree),
        "contacts": {
            "id1": contacts.id1,
            "id2": contacts.id2,
            "r": contacts.r,
            "N_s": N_s,
            "T_s": contacts.T_s,
            "a": contacts.a,
            "h": contacts.h,
            "hdot": contacts.hdot,
            "N_norm": N_norm,
            "high": high,
            "new": new,
            "embedded": keep,
            "chain": chain_of_contact,
        },
        "faces": {
            "sides": faces.sides,
            "area": faces.area,
            "pore_area": pore,
            "centroid": faces.centroid,
            "closed": faces.closed,
            "component": faces.component,
        },
        "face_vertices": (ids[faces.he_origin], faces.sides),
        "open": {"sides": pockets.sides, "area": pockets.area, "pore_area": pockets.pore_area},
        "open_vertices": [ids[p] for p in pockets.vertices],
        "chains": chains,
        "chain_members": chain_members,
        "rings": rings,
        "ring_members": ring_members,
        "tracking": tracked,
        "tracking_init": tracking_init,
    }


def _new_and_lost(contacts: ContactFrame, state: AnalysisState) -> tuple[np.ndarray, int]:
    """The frame's new contacts (mask) and the number lost since the previous analysed frame."""
    keys = contact_keys(contacts.id1, contacts.id2, state.key_base)
    new = new_contacts(state.prev_keys, keys)
    lost = 0 if state.prev_keys is None else len(state.prev_keys) - int(contacts.n - new.sum())
    state.prev_keys = np.sort(keys)
    return new, lost


def _embedding(ids, pos, radius, i, j, state: AnalysisState):
    """The frame's planar embedding, its faces, pores and open polygons, and the lineage of the
    first frame's polygons (``tracking_init`` on the first frame only, else None)."""
    n = len(ids)
    keep = planarize(pos, radius, i, j)
    ei, ej = i[keep], j[keep]
    faces = planar_faces(pos, ei, ej)
    deg_emb = np.bincount(np.concatenate([ei, ej]), minlength=n)
    pore = pore_areas(faces, pos, radius, deg_emb)
    pockets = open_polygons(faces, pos, radius, ei, ej)
    tracking_init = None
    if state.polygons is None:
        state.polygons = PolygonTracker(faces, ids, pore, close_fraction=CLOSE_FRACTION)
        tr = state.polygons
        tracking_init = {
            "face": tr.face_index,
            "sides": tr.sides,
            "vertex_offsets": tr.start,
            "vertices": tr.vertex_ids,
            "initial_pore_area": tr.initial_pore,
        }
    tracked = state.polygons.update(ids, pos, faces, pore)
    return keep, faces, deg_emb, pore, pockets, tracking_init, tracked


def _histograms(faces, degree: np.ndarray, pockets, N_norm: np.ndarray) -> dict[str, np.ndarray]:
    """The frame's histograms: polygon sides, coordination, open polygon sides, N_s/<|N_s|>."""
    closed_sides = faces.sides[faces.closed]
    return {
        "polygons": np.bincount(closed_sides) if len(closed_sides) else np.zeros(1, dtype=np.int64),
        "coordination_hist": np.bincount(degree) if len(degree) else np.zeros(1, dtype=np.int64),
        "open_polygon_sides": np.bincount(pockets.sides)
        if pockets.n
        else np.zeros(1, dtype=np.int64),
        "force_hist": np.histogram(N_norm[np.isfinite(N_norm)], FORCE_EDGES)[0],
    }


def _atoms_record(atoms: AtomFrame, degree: np.ndarray) -> dict[str, np.ndarray]:
    """The frame's per-particle record (velocity, force and omegaz when the dump has them)."""
    rec_atoms = {"position": atoms.pos, "radius": atoms.radius, "degree": degree}
    for name, value in (("velocity", atoms.vel), ("force", atoms.force), ("omegaz", atoms.omegaz)):
        if value is not None:
            rec_atoms[name] = value
    return rec_atoms


def _chains(ids, i, j, N_s, high, contacts: ContactFrame, state: AnalysisState):
    """The frame's high-force chains: their rows, member ids and each contact's chain index."""
    absN = np.abs(N_s)
    ch = force_chains(len(ids), i, j, high, MIN_CHAIN_PARTICLES)
    chain_of_contact = np.where(high, ch.label[i], -1).astype(np.int32)
    c_mean = np.array([absN[c].mean() for c in ch.contacts])
    members = [ids[mb] for mb in ch.members]
    track = state.chains.update(state.frame, contacts.step, contacts.time, members, values=c_mean)
    rows = {
        "track": track,
        "n_particles": ch.sizes,
        "n_contacts": np.array([len(c) for c in ch.contacts], dtype=np.int64),
        "mean_abs_N": c_mean,
        "max_abs_N": np.array([absN[c].max() for c in ch.contacts]),
        "n_repulsive": np.array([int((N_s[c] > 0).sum()) for c in ch.contacts], dtype=np.int64),
        "n_attractive": np.array([int((N_s[c] < 0).sum()) for c in ch.contacts], dtype=np.int64),
    }
    return rows, members, chain_of_contact


def _rings(ids, faces, keep, N_s, contacts: ContactFrame, state: AnalysisState):
    """The frame's force rings: their rows, member ids and F_in/F_on ratios."""
    rings = force_rings(faces, len(ids), np.sign(N_s[keep]).astype(np.int64), np.abs(N_s)[keep])
    members = [ids[r.members] for r in rings]
    sign = np.array([r.sign for r in rings], dtype=np.int64)
    ring_keys = [mb * 2 + (s > 0) for mb, s in zip(members, sign)]
    track = state.rings.update(
        state.frame,
        contacts.step,
        contacts.time,
        ring_keys,
        sizes=np.array([len(x) for x in members]),
        values=np.array([r.F_on for r in rings]),
        signs=sign,
    )
    ratio = np.array([r.ratio for r in rings])
    rows = {
        "track": track,
        "sign": sign,
        "n_boundary": np.array([len(r.boundary) for r in rings], dtype=np.int64),
        "n_inside": np.array([len(r.inside) for r in rings], dtype=np.int64),
        "F_on": np.array([r.F_on for r in rings]),
        "F_in": np.array([r.F_in for r in rings]),
        "ratio": ratio,
    }
    return rows, members, ratio


def _layer_geometry(pos, radius, i, j, m: int, k: int, state: AnalysisState) -> dict[str, float]:
    """Hull area, relative density, shrinkage and radius of gyration of the layer."""
    n = len(radius)
    hull = disc_hull_area(pos, radius)
    solid = float(np.sum(np.pi * radius**2))
    if m:
        solid -= float(
            lens_area(np.linalg.norm(pos[i] - pos[j], axis=1), radius[i], radius[j]).sum()
        )
    rg = float(np.sqrt(np.mean(np.sum((pos - pos.mean(axis=0)) ** 2, axis=1)))) if n else 0.0
    if k == 0:
        state.hull0, state.rg0 = hull, rg
    return {
        "hull_area": hull,
        "relative_density": solid / hull if hull > 0 else math.nan,
        "shrinkage": 1.0 - math.sqrt(hull / state.hull0) if state.hull0 > 0 else math.nan,
        "gyration_radius": rg,
        "gyration_ratio": rg / state.rg0 if state.rg0 > 0 else math.nan,
    }


def _provenance(
    run_dir: Path, apath: Path, cpath: Path, high_factor: float, every: int, dt: float | None
) -> dict[str, Any]:
    attrs: dict[str, Any] = {
        "sinternet_version": sinternet.__version__,
        "run_dir": str(run_dir.resolve()),
        "atoms_dump": str(apath.resolve()),
        "contacts_dump": str(cpath.resolve()),
        "high_factor": float(high_factor),
        "every": int(every),
        "min_chain_particles": MIN_CHAIN_PARTICLES,
        "close_fraction": CLOSE_FRACTION,
        "dt": math.nan if dt is None else float(dt),
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    }
    for name in ("run.json", "summary.json", "config.toml"):
        p = run_dir / name
        if p.is_file():
            try:
                attrs[name.replace(".", "_")] = p.read_text(errors="replace")
            except OSError:
                pass
    return attrs


def _open_writer(output: Path, fa: AtomFrame, rec: dict, attrs: dict) -> RunWriter:
    """The HDF5 writer of a run, opened at its first analysed frame ``fa`` (record ``rec``)."""
    writer = RunWriter(
        output,
        fa.ids,
        attrs,
        has_velocity=fa.vel is not None,
        has_force=fa.force is not None,
        has_omegaz=fa.omegaz is not None,
    )
    ti = rec["tracking_init"]
    writer.set_tracking(**ti)
    writer.h5.create_dataset("series/force_hist_edges", data=FORCE_EDGES)
    return writer


def analyze_run(
    run_dir: str | os.PathLike,
    output: str | os.PathLike,
    *,
    high_factor: float = 1.0,
    every: int = 1,
    progress: bool = True,
    dt: float | None = None,
) -> dict[str, Any]:
    """Analyse the dumps of a run folder into one HDF5 file.

    Parameters
    ----------
    run_dir : path
        Folder with ``atoms.dump`` and ``contacts.dump`` (or ``.gz``).
    output : path
        HDF5 file to write (overwritten; removed again if the analysis fails).
    high_factor : float
        High-force threshold: ``|N_s| > high_factor * <|N_s|>``.
    every : int
        Analyse every ``every``-th frame (new contacts are then counted over that interval).
    progress : bool
        Show a progress bar on stderr.
    dt : float, optional
        Timestep (s) for frames without ``ITEM: TIME``; default from ``run.json`` /
        ``summary.json`` of the run folder.

    Returns
    -------
    dict
        Summary: ``output``, ``frames``, ``atoms``, ``first_step``, ``last_step``,
        ``coordination`` (first, last), ``relative_density`` (first, last), ``new_contacts``,
        ``new_contacts_high``, ``chain_tracks``, ``ring_tracks``, ``max_rings``,
        ``tracked_polygons``, ``tracked_split``, ``tracked_closed``, ``seconds``,
        ``frames_per_second``.

    Raises
    ------
    UserError
        Missing files or columns, empty dumps, mismatched timesteps, a bad ``every`` or
        ``high_factor``.
    """
    if int(every) != every or every < 1:
        raise UserError(f"--every must be a positive integer, not {every}")
    if not (high_factor > 0 and math.isfinite(high_factor)):
        raise UserError(f"--high-factor must be a positive number, not {high_factor}")
    run_dir = Path(run_dir)
    output = Path(output)
    apath, cpath = find_dumps(run_dir)
    if dt is None:
        dt = run_timestep(run_dir)
    areader = AtomDumpReader(apath)
    creader = LocalDumpReader(cpath, dt=dt)
    t0 = _time.perf_counter()
    state = AnalysisState(high_factor=float(high_factor))
    writer: RunWriter | None = None
    first = last = None
    totals = {"new_contacts": 0, "new_contacts_high": 0, "max_rings": 0}
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=areader.n_complete, unit="frame", desc="analyze", leave=False)
    try:
        for count, (fa, fc) in enumerate(paired_frames(areader, creader)):
            if bar is not None:
                bar.update(1)
            if count % every:
                continue
            rec = analyze_frame(fa, fc, state)
            if writer is None:
                attrs = _provenance(run_dir, apath, cpath, high_factor, every, dt)
                writer = _open_writer(output, fa, rec, attrs)
                first = rec["series"]
            writer.append(rec)
            last = rec["series"]
            totals["new_contacts"] += last["new_contacts"]
            totals["new_contacts_high"] += last["new_contacts_high"]
            totals["max_rings"] = max(totals["max_rings"], last["rings"])
        if writer is None:
            raise UserError(f"no complete frame to analyse in {run_dir}")
        writer.series["force_hist"].ds.attrs["edges"] = FORCE_EDGES
        tr = state.polygons
        writer.finish(
            {
                "chain_tracks": state.chains.table(state.frame),
                "ring_tracks": state.rings.table(state.frame),
            },
            extra={"tracking": {"closed_frame": tr.closed_frame}},
        )
    except BaseException:
        if writer is not None:
            writer.abort()
        if output.exists() and writer is not None:
            output.unlink()
        raise
    finally:
        if bar is not None:
            bar.close()
    seconds = _time.perf_counter() - t0
    n_frames = state.frame + 1
    return {
        "output": str(output),
        "frames": n_frames,
        "atoms": writer.n_atoms,
        "first_step": first["step"],
        "last_step": last["step"],
        "coordination": (first["coordination"], last["coordination"]),
        "relative_density": (first["relative_density"], last["relative_density"]),
        "new_contacts": totals["new_contacts"],
        "new_contacts_high": totals["new_contacts_high"],
        "chain_tracks": len(state.chains.tracks),
        "ring_tracks": len(state.rings.tracks),
        "max_rings": totals["max_rings"],
        "tracked_polygons": tr.n,
        "tracked_split": last["tracked_split"],
        "tracked_closed": last["tracked_closed"],
        "seconds": seconds,
        "frames_per_second": n_frames / seconds if seconds > 0 else math.inf,
    }
