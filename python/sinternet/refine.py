"""Dense output around force-network events (Wang & Chen, Fig. 7 and Fig. 8): ``sinternet refine``.

A new high force appears suddenly (Fig. 7) and a high-force chain decays gradually (Fig. 8);
the coarse frames of a run (``frames = 200`` over the run) see such an event only as a jump from
one frame to the next.  This module resolves them the LAMMPS way, in two passes:

1. **Find the events** in a finished, analysed run (:func:`find_events`, from the run's analysis
   HDF5, see :mod:`sinternet.store`), rank them and keep the ``top`` of each kind.
2. **Re-run a window around each event** (:func:`rerun_window`) from the last restart file at or
   before the window start, with the very same ``in.sinter`` run path as ``sinternet run``
   (:class:`sinternet.driver._Simulation` with the variables of
   :func:`sinternet.driver._variables`: same script, same settings, same mass), but with dense
   dumps *inside the window only*, into ``RUN_DIR/events/<kind>_<k>/``.  The window is then
   analysed with :func:`sinternet.analyze.analyze_run` into its own ``network.h5``, checked
   against the coarse frames it contains (:func:`compare_with_coarse`) and drawn
   (:func:`event_figures`).

Definitions
-----------
Coarse frames
    The analysed frames of the run (rows of ``/series`` in its HDF5); ``F`` of them.
High force
    As in the analysis (:mod:`sinternet.network.forces`): ``|N_s| > high_factor <|N_s|>``, with
    the ``high_factor`` the run was analysed with.
``new_high`` (Fig. 7)
    A contact that is a high-force contact in coarse frame ``k >= 1`` and was not one in frame
    ``k - 1``: either it did not exist (a *new contact* carrying a high force) or its force was
    below the threshold (a *crossing*).  Only frames ``k`` whose predecessor has high forces at
    all count (the packings start with equal necks, hence equal forces: no high force in frame
    0, and the force network's first appearance in frame 1 is not a local event).  Score:
    ``|N_s| / <|N_s|>`` in frame ``k``.
``chain_decay`` (Fig. 8)
    A high-force chain track (:mod:`sinternet.network.events`) seen in at least
    ``min_lifetime`` coarse frames whose last frame ``L`` is before the last frame of the run,
    and that *decays*: in frame ``L + 1`` at most ``decay_fraction`` of the contacts it had in
    frame ``L`` are still high-force contacts (a track that ends because its chain merged into
    another one keeps its high forces and is not a decay), and the mean ``|N_s|`` of those
    contacts falls from ``L`` to ``L + 1`` by the fraction ``drop > 0`` (a lost contact counts
    with no force): the chain's own forces decrease, it is not only overtaken by a rising
    ``<|N_s|>``.  Score: ``size * drop`` (particles in frame ``L`` times the relative drop of
    their forces), then the lifetime, then the mean ``|N_s| / <|N_s|>`` in frame ``L``.
Ranking
    Candidates are sorted by score; the ``top`` highest are kept, at most one per contact
    (``new_high``) and, with ``distinct_frames`` (default), at most one per event frame of each
    kind (so that the windows differ).
Event frame and window
    The event frame ``e`` is ``k`` (``new_high``: first frame with the high force) or ``L``
    (``chain_decay``: last frame with the chain).  The window runs from the coarse frame before
    to the coarse frame after it, ``[e - 1, e + 1]`` (clipped to the run), in steps
    ``[s0, s1]`` and times ``[t0, t1]``.
Dense schedule (:func:`dense_schedule`)
    Explicit integrator (fixed dt): the steps ``round(linspace(s0, s1, frames + 1))`` together
    with the coarse frame steps inside the window, written through ``dump_modify every v_...``
    with an equal-style variable that returns the next step of that list.  Overdamped adaptive
    integrator (steps unknown in advance): the times ``linspace(t0, t1, frames + 1)`` with the
    coarse frame times inside the window, through ``dump_modify every/time v_...`` (LAMMPS
    writes the first step at or after each time; ``tend = t1``, so the fix's ``stoptime`` lands
    the last step exactly on ``t1``).  No frame is written before ``s0`` / ``t0`` or after
    ``s1`` / ``t1``, and no restart file.
Start of a re-run
    The last restart file ``restart.<step>`` of the run with ``step <= s0``.  When the window
    starts before the first restart file, the re-run starts from the run's ``packing.data`` (with
    the run's mass), exactly as the run itself did.  The *lead-in* from there to ``s0`` is
    integrated without output; it is at most ``restart_every`` steps.

Restart files and lead-in cost
    ``sinternet run`` keeps a *sequence* of restart files, ``restart.<step>``, one every
    ``run.restart_every`` steps (default about 10 per run; none is ever deleted or overwritten),
    so no option had to be added: a re-run costs at most ``restart_every`` steps of lead-in plus
    the window.  For a long run with many events, a smaller ``run.restart_every`` (down to
    ``dump_every``) shortens every lead-in at the price of one restart file (~65 kB for 500
    discs) each.  A run without any restart file (``lmp`` without ``-var restart_every``, or one
    killed before its first) is refused unless ``from_start`` is given (every window is then
    re-run from ``packing.data``).

Reproduction (measured; README, "Dense output around events")
    Explicit integrator: from ``packing.data`` the re-run repeats the run bit for bit.  From a
    restart file, LAMMPS evaluates the velocity-dependent forces of the restart step with
    full-step velocities (the unbroken run used half-step velocities; README, "split by
    write_restart/read_restart"): on the 50-disc benchmark the coarse frames inside the window
    are reproduced to the dump precision in positions (%.10g) and to <= 2e-6 of ``<|N_s|>`` in
    ``N_s`` (``tests/test_refine.py`` bounds it by 1e-5).  The overdamped integrator restarts
    with an Euler step and its own step sequence, so its frames lie at other times (compared by
    interpolation) and agree to the integration accuracy in positions (~1e-6..1e-4 R; up to
    ~1e-2 R across a new contact) and to the CG tolerance in ``N_s``; its dense frames are at
    most one per step.  Several ranks: the ``N_s`` that ``contacts.dump`` holds for a contact
    between particles of different ranks are evaluated with the ghost's half-step velocity
    (``compute pair/local`` runs after the end of the step), 1-10 % of ``<|N_s|>``; positions
    and velocities do not depend on the ranks, so a 1-rank re-run (``np = 1``, the default)
    gives consistent ``N_s``.

The results of :func:`refine_events` are also written to ``RUN_DIR/events/index.json``;
:func:`event_figures` reads them back (for the report).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import time as _time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from . import driver
from .config import Config, load_config
from .errors import UserError
from .geometry import contact_keys

#: Event kinds, in the paper's order (Fig. 7, Fig. 8).
KINDS: tuple[str, ...] = ("new_high", "chain_decay")
#: Paper figure of each kind.
FIGURE_OF = {"new_high": "fig7", "chain_decay": "fig8"}
#: Folder of the event windows inside the run directory.
EVENTS_DIR = "events"
#: Index of a refine pass inside ``RUN_DIR/events``.
INDEX_NAME = "index.json"
#: Description of one re-run window inside its folder.
WINDOW_NAME = "refine.json"
#: The spec a re-run worker reads (``python -m sinternet.refine SPEC``).
SPEC_NAME = "refine_spec.json"
#: Default number of dense frame intervals inside a window.
DEFAULT_FRAMES = 30
#: Default number of events of each kind.
DEFAULT_TOP = 3
#: Name of the LAMMPS variable that schedules the dense dumps.
SCHEDULE_VARIABLE = "refine_next"


# ---------------------------------------------------------------------------------------------
# Events
# ---------------------------------------------------------------------------------------------
@dataclass
class Event:
    """One force-network event of a coarse run and its window.

    Attributes
    ----------
    kind : str
        ``new_high`` or ``chain_decay``.
    rank : int
        1 for the highest score of its kind.
    frame : int
        Coarse event frame (first frame with the new high force / last frame with the chain).
    step, time : int, float
        Step and time of that frame.
    window_frames : tuple of int
        First and last coarse frame of the window.
    window_steps : tuple of int
        Steps ``(s0, s1)`` of the window.
    window_times : tuple of float
        Times ``(t0, t1)`` of the window, s.
    score : float
        The ranking value (``|N_s|/<|N_s|>``, or the chain's size times the drop of its
        forces).
    contacts : list of tuple of int
        The event's contacts as ``(id1, id2)`` with ``id1 < id2``: the new high-force contact,
        or the chain's high-force contacts in its last frame.
    particles : list of int
        Atom ids of the event (the contact's two particles / the chain's members).
    details : dict
        Kind-specific numbers (forces, whether the contact is new, track id, size, lifetime,
        the fraction still high after the decay, distance to the nearest earlier high force).
    """

    kind: str
    rank: int
    frame: int
    step: int
    time: float
    window_frames: tuple[int, int]
    window_steps: tuple[int, int]
    window_times: tuple[float, float]
    score: float
    contacts: list[tuple[int, int]]
    particles: list[int]
    details: dict[str, Any] = field(default_factory=dict)

    @property
    def name(self) -> str:
        """Folder name of the event, ``<kind>_<rank>``."""
        return f"{self.kind}_{self.rank}"

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dict (tuples as lists)."""
        d = asdict(self)
        d["name"] = self.name
        d["window_frames"] = list(self.window_frames)
        d["window_steps"] = list(self.window_steps)
        d["window_times"] = list(self.window_times)
        d["contacts"] = [list(c) for c in self.contacts]
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "Event":
        """Inverse of :meth:`as_dict`."""
        return cls(kind=d["kind"], rank=int(d["rank"]), frame=int(d["frame"]),
                   step=int(d["step"]), time=float(d["time"]),
                   window_frames=tuple(int(x) for x in d["window_frames"]),
                   window_steps=tuple(int(x) for x in d["window_steps"]),
                   window_times=tuple(float(x) for x in d["window_times"]),
                   score=float(d["score"]),
                   contacts=[(int(a), int(b)) for a, b in d["contacts"]],
                   particles=[int(p) for p in d["particles"]], details=dict(d["details"]))


class _Analysis:
    """Frame-wise read access to an analysis HDF5 (contacts and chains of one frame at a time)."""

    def __init__(self, path: Path) -> None:
        import h5py

        try:
            self.f = h5py.File(path, "r")
        except OSError as exc:
            raise UserError(f"cannot read the analysis {path}: {exc}") from None
        f = self.f
        if f.attrs.get("format") != "sinternet-analysis":
            f.close()
            raise UserError(f"{path} is not a sinternet analysis file (sinternet analyze)")
        self.path = path
        self.step = f["series/step"][()].astype(np.int64)
        self.time = f["series/time"][()].astype(float)
        self.mean_abs = f["series/mean_abs_N"][()].astype(float)
        self.n = len(self.step)
        self.high_factor = float(f.attrs.get("high_factor", 1.0))
        self.ids = f["atoms/id"][()].astype(np.int64)
        self.base = int(self.ids.max()) + 1 if len(self.ids) else 1
        self.row = {int(v): q for q, v in enumerate(self.ids)}
        self.c_off = f["contacts/offsets"][()]
        self.ch_off = f["chains/offsets"][()]
        self.ch_moff = f["chains/member_offsets"][()]

    def close(self) -> None:
        self.f.close()

    def __enter__(self) -> "_Analysis":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def contacts(self, k: int, names: Sequence[str] = ("id1", "id2", "N_s", "N_norm", "high",
                                                        "chain")) -> dict[str, np.ndarray]:
        lo, hi = int(self.c_off[k]), int(self.c_off[k + 1])
        out = {name: self.f[f"contacts/{name}"][lo:hi] for name in names}
        out["key"] = out["id1"].astype(np.int64) * self.base + out["id2"].astype(np.int64)
        return out

    def chains(self, k: int) -> dict[str, Any]:
        lo, hi = int(self.ch_off[k]), int(self.ch_off[k + 1])
        track = self.f["chains/track"][lo:hi]
        sizes = self.f["chains/n_particles"][lo:hi]
        mo = self.ch_moff[lo:hi + 1]
        flat = self.f["chains/members"][int(mo[0]):int(mo[-1])] if hi > lo else np.zeros(0)
        members = np.split(flat, (mo[1:-1] - mo[0]).astype(np.int64)) if hi > lo else []
        return {"track": track, "sizes": sizes, "members": members}

    def positions(self, k: int) -> np.ndarray:
        return self.f["atoms/position"][k]

    def radius(self, k: int) -> np.ndarray:
        return self.f["atoms/radius"][k]

    def tracks(self) -> dict[str, np.ndarray]:
        g = self.f["chain_tracks"] if "chain_tracks" in self.f else {}
        return {name: g[name][()] for name in g}


def _sorted_lookup(keys: np.ndarray, ref_keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions of ``keys`` in ``ref_keys`` (any order) and whether each is present."""
    if len(ref_keys) == 0:
        return np.zeros(len(keys), dtype=np.int64), np.zeros(len(keys), dtype=bool)
    order = np.argsort(ref_keys, kind="stable")
    srt = ref_keys[order]
    pos = np.minimum(np.searchsorted(srt, keys), len(srt) - 1)
    found = srt[pos] == keys
    return order[pos], found


def _window(a: _Analysis, e: int) -> tuple[tuple[int, int], tuple[int, int], tuple[float, float]]:
    lo, hi = max(e - 1, 0), min(e + 1, a.n - 1)
    return ((lo, hi), (int(a.step[lo]), int(a.step[hi])),
            (float(a.time[lo]), float(a.time[hi])))


def _new_high_candidates(a: _Analysis) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    prev = a.contacts(0) if a.n else None
    for k in range(1, a.n):
        cur = a.contacts(k)
        if not prev["high"].any():  # no force network yet to emerge into (see module doc)
            prev = cur
            continue
        where, present = _sorted_lookup(cur["key"], prev["key"])
        was_high = np.zeros(len(cur["key"]), dtype=bool)
        was_high[present] = prev["high"][where[present]]
        cand = np.flatnonzero(cur["high"] & ~was_high)
        if len(cand):
            pos = a.positions(k - 1)
            hp = np.flatnonzero(prev["high"])
            mids_prev = 0.5 * (pos[[a.row[int(v)] for v in prev["id1"][hp]]]
                               + pos[[a.row[int(v)] for v in prev["id2"][hp]]])
            rmean = float(np.mean(a.radius(k)))
        for c in cand:
            id1, id2 = int(cur["id1"][c]), int(cur["id2"][c])
            mid = 0.5 * (pos[a.row[id1]] + pos[a.row[id2]])
            dist = float(np.min(np.linalg.norm(mids_prev - mid, axis=1))) / rmean
            before = float(prev["N_norm"][where[c]]) if present[c] else float("nan")
            out.append({
                "frame": k, "score": float(abs(cur["N_norm"][c])), "contacts": [(id1, id2)],
                "particles": [id1, id2], "key": int(cur["key"][c]),
                "details": {"new_contact": bool(not present[c]), "N_s": float(cur["N_s"][c]),
                            "N_norm": float(cur["N_norm"][c]), "N_norm_before": before,
                            "mean_abs_N": float(a.mean_abs[k]),
                            "distance_to_earlier_high_R": dist,
                            "high_factor": a.high_factor},
            })
        prev = cur
    return out


def _chain_decay_candidates(a: _Analysis, min_lifetime: int, decay_fraction: float
                            ) -> list[dict[str, Any]]:
    tr = a.tracks()
    out: list[dict[str, Any]] = []
    if not len(tr.get("id", [])):
        return out
    for q in range(len(tr["id"])):
        L = int(tr["last_frame"][q])
        if L >= a.n - 1 or int(tr["lifetime_frames"][q]) < min_lifetime:
            continue
        ch = a.chains(L)
        rows = np.flatnonzero(ch["track"] == tr["id"][q])
        if not len(rows):
            continue
        r = int(rows[0])
        cur = a.contacts(L)
        mine = np.flatnonzero(cur["chain"] == r)
        if not len(mine):
            continue
        nxt = a.contacts(L + 1)
        where, present = _sorted_lookup(cur["key"][mine], nxt["key"])
        still = np.zeros(len(mine), dtype=bool)
        still[present] = nxt["high"][where[present]]
        frac = float(still.mean())
        if frac > decay_fraction:  # the track ended by a merge: its forces stayed high
            continue
        # its own forces must fall (a lost contact carries none), not only the mean rise
        f_now = float(np.abs(cur["N_s"][mine]).mean())
        after = np.zeros(len(mine))
        after[present] = np.abs(nxt["N_s"][where[present]])
        drop = 1.0 - float(after.mean()) / f_now if f_now > 0 else 0.0
        if not drop > 0:
            continue
        absn = np.abs(cur["N_norm"][mine])
        members = [int(v) for v in ch["members"][r]]
        size = int(ch["sizes"][r])
        out.append({
            "frame": L, "score": size * drop,
            "order": (size * drop, int(tr["lifetime_frames"][q]), float(absn.mean())),
            "contacts": [(int(cur["id1"][m]), int(cur["id2"][m])) for m in mine],
            "particles": members, "key": int(tr["id"][q]),
            "details": {"track": int(tr["id"][q]), "size": int(ch["sizes"][r]),
                        "peak_size": int(tr["peak_size"][q]),
                        "lifetime_frames": int(tr["lifetime_frames"][q]),
                        "first_time": float(tr["first_time"][q]),
                        "last_time": float(tr["last_time"][q]),
                        "mean_N_norm": float(absn.mean()),
                        "mean_abs_N": f_now, "mean_abs_N_after": float(after.mean()),
                        "drop": drop, "still_high_after": frac,
                        "attractive": int((cur["N_s"][mine] < 0).sum()),
                        "repulsive": int((cur["N_s"][mine] > 0).sum()),
                        "decay_fraction": float(decay_fraction),
                        "high_factor": a.high_factor},
        })
    return out


def find_events(h5: str | os.PathLike, kinds: Sequence[str] = KINDS, top: int = DEFAULT_TOP,
                *, min_lifetime: int = 2, decay_fraction: float = 0.5,
                distinct_frames: bool = True) -> dict[str, list[Event]]:
    """The ranked force-network events of an analysed run (definitions in the module docstring).

    Parameters
    ----------
    h5 : path
        Analysis HDF5 of the run (:func:`sinternet.analyze.analyze_run`).
    kinds : sequence of str
        Any of :data:`KINDS`.
    top : int
        Events kept per kind.
    min_lifetime : int
        Coarse frames a chain must live to count as decaying.
    decay_fraction : float
        Largest fraction of a chain's contacts still high after its last frame.
    distinct_frames : bool
        At most one event of a kind per coarse event frame.

    Returns
    -------
    dict
        ``kind -> list of Event``, best first (possibly empty).

    Raises
    ------
    UserError
        Unknown kind, ``top < 1``, unreadable file.
    """
    kinds = _check_kinds(kinds)
    if int(top) < 1:
        raise UserError(f"top must be >= 1, not {top}")
    result: dict[str, list[Event]] = {}
    with _Analysis(Path(h5)) as a:
        for kind in kinds:
            if kind == "new_high":
                cands = sorted(_new_high_candidates(a), key=lambda c: (-c["score"], c["frame"]))
            else:
                cands = sorted(_chain_decay_candidates(a, min_lifetime, decay_fraction),
                               key=lambda c: tuple(-x for x in c["order"]) + (c["frame"],))
            picked: list[Event] = []
            keys, frames_used = set(), set()
            for c in cands:
                if c["key"] in keys or (distinct_frames and c["frame"] in frames_used):
                    continue
                keys.add(c["key"])
                frames_used.add(c["frame"])
                wf, ws, wt = _window(a, c["frame"])
                picked.append(Event(kind=kind, rank=len(picked) + 1, frame=c["frame"],
                                    step=int(a.step[c["frame"]]),
                                    time=float(a.time[c["frame"]]), window_frames=wf,
                                    window_steps=ws, window_times=wt, score=c["score"],
                                    contacts=c["contacts"], particles=c["particles"],
                                    details=c["details"]))
                if len(picked) == top:
                    break
            result[kind] = picked
    return result


def _check_kinds(kinds: Sequence[str] | str) -> tuple[str, ...]:
    if isinstance(kinds, str):
        kinds = [k.strip() for k in kinds.split(",") if k.strip()]
    kinds = tuple(kinds)
    bad = [k for k in kinds if k not in KINDS]
    if bad or not kinds:
        raise UserError(f"unknown event kind {bad[0] if bad else '(none)'!r}; the kinds are "
                        f"{', '.join(KINDS)}")
    return kinds


# ---------------------------------------------------------------------------------------------
# Dense schedule
# ---------------------------------------------------------------------------------------------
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


def dense_schedule(mode: str, start: float, end: float, frames: int,
                   coarse: Sequence[float] = ()) -> Schedule:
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


# ---------------------------------------------------------------------------------------------
# Re-running a window
# ---------------------------------------------------------------------------------------------
def _run_config(run_dir: Path) -> Config:
    path = run_dir / driver.CONFIG_NAME
    if not path.is_file():
        raise UserError(f"{run_dir} is not a sinternet run directory (no {driver.CONFIG_NAME}): "
                        "refine re-runs windows with the run's own config; make the run with "
                        "'sinternet run' (or 'sinternet pipeline')")
    cfg = load_config(path, check_files=False)
    if isinstance(cfg.run.mass, str):
        raise UserError(f"{path} has no resolved mass (mass = {cfg.run.mass!r}): it is not the "
                        "config.toml written by sinternet run")
    return cfg


def _data_file(run_dir: Path, cfg: Config) -> Path:
    p = cfg.data_path() or run_dir / driver.DATA_NAME
    if not p.is_file():
        p = run_dir / driver.DATA_NAME
    if not p.is_file():
        raise UserError(f"no packing.data in {run_dir}: the window cannot start from step 0")
    return p


def choose_start(run_dir: Path, step: int, from_start: bool = False
                 ) -> tuple[int, Path, bool]:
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
        raise UserError(f"no restart files in {run_dir}: refine re-runs each window from the "
                        "last restart before it; run with run.restart_every > 0 (sinternet run "
                        "keeps ~10 by default), or give --from-start to re-run from step 0")
    before = [(s, p) for s, p in restarts if s <= step]
    if before:
        s, p = before[-1]
        return s, p, True
    return 0, _data_file(run_dir, _run_config(run_dir)), False


def _spec(out: Path, cfg: Config, sched: Schedule, start: tuple[int, Path, bool],
          window_steps: tuple[int, int], window_times: tuple[float, float]) -> dict[str, Any]:
    """What a re-run worker needs: the driver's in.sinter variables, the dump schedule."""
    s_start, path, is_restart = start
    r = cfg.run
    v = driver._variables(cfg, out, float(r.mass), path if is_restart else None)
    if not is_restart:
        v["data"] = str(path)
    v["restart_every"] = 0
    if sched.mode == "step":
        every = max(1, (window_steps[1] - window_steps[0]) // max(1, len(sched.points) - 1))
        v["dump_every"] = every
        v["thermo_every"] = every
    else:
        # the adaptive fix lands on tend (stoptime) and fix halt ends the run there
        v["tend"] = repr(float(window_times[1]))
    # a window that starts at the start step: its first frame is written at setup (with
    # adaptive steps the start time is only known once the file is read, see _run_spec)
    first = sched.mode == "step" and sched.start == s_start
    return {"variables": {k: str(x) for k, x in v.items()}, "mode": sched.mode,
            "formula": sched.formula(), "points": sched.points, "start_step": s_start,
            "first": bool(first), "end_step": window_steps[1], "end_time": window_times[1],
            "chunk": r.resolved_progress_every(), "out": str(out)}


def _run_spec(spec: dict[str, Any], comm) -> dict[str, Any]:
    """Run a window spec on every rank of ``comm`` (the worker of :func:`rerun_window`)."""
    sim = driver._Simulation(comm, spec["variables"])
    t_wall = _time.perf_counter()
    try:
        if sim.step != spec["start_step"]:
            raise UserError(f"the start file holds step {sim.step}, not {spec['start_step']}")
        t_start = sim.time
        if spec["mode"] == "time" and abs(t_start - spec["points"][0]) <= 1e-12 * max(
                abs(t_start), 1.0):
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
                    raise UserError(f"the re-run stopped at step {before} (t = {sim.time:.6g} s) "
                                    f"before the window end {t_end:.6g} s")
        state = sim.state()
        if not np.isfinite(state["x"]).all():
            raise UserError(f"non-finite positions in the re-run at step {sim.step}")
        return {"start_step": int(spec["start_step"]), "start_time": float(t_start),
                "end_step": sim.step, "end_time": sim.time,
                "wall_time": _time.perf_counter() - t_wall, "ranks": comm.size}
    except UserError:
        raise
    except Exception as exc:  # a LAMMPS error: one line, like the driver
        raise UserError(f"LAMMPS stopped in the re-run: {driver._lammps_message(exc)} (see "
                        f"{spec['out']}/log.lammps)") from None
    finally:
        sim.close()


def rerun_window(run_dir: str | os.PathLike, out_dir: str | os.PathLike,
                 window_steps: tuple[int, int], window_times: tuple[float, float],
                 frames: int = DEFAULT_FRAMES, np: int = 1, *, from_start: bool = False,
                 coarse_steps: Sequence[int] = (), coarse_times: Sequence[float] = ()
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
    driver._check_no_spaces(out)
    cfg = _run_config(run_dir)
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
        info = _run_spec(spec, driver._world(None))
    else:
        spec_path = out / SPEC_NAME
        spec_path.write_text(json.dumps(spec, indent=1) + "\n")
        info = _run_subprocess(spec_path, ranks)
        spec_path.unlink()
    info.update({"dir": str(out), "start": start[1].name, "from_restart": start[2],
                 "lead_in_steps": s0 - start[0], "mode": sched.mode,
                 "scheduled": len(sched.points), "window_steps": [s0, s1],
                 "window_times": [t0, t1]})
    return info


def _run_subprocess(spec_path: Path, ranks: int) -> dict[str, Any]:
    from .lammps_env import mpiexec_command, subprocess_env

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


def _worker_main(argv: Sequence[str]) -> int:
    """``python -m sinternet.refine SPEC.json``: run a window spec on the MPI ranks."""
    from .lammps_env import mpi_comm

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


# ---------------------------------------------------------------------------------------------
# Dumps at full precision, and the comparison with the coarse run
# ---------------------------------------------------------------------------------------------
@dataclass
class TextFrame:
    """One frame of an ``in.sinter`` dump, parsed in float64 (the readers of
    :mod:`sinternet.dumps` keep positions in float32)."""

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
    from .dumps import open_text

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


def _contact_table(fr: TextFrame) -> tuple[np.ndarray, np.ndarray]:
    """Sorted (min id, max id) keys and N_s of a local-dump frame."""
    a, b = fr.col("id1").astype(np.int64), fr.col("id2").astype(np.int64)
    key = contact_keys(a, b, 1 << 32)  # one base for every frame, so keys compare across frames
    order = np.argsort(key)
    return key[order], fr.col("N_s")[order]


def compare_with_coarse(run_dir: str | os.PathLike, window_dir: str | os.PathLike,
                        window_steps: tuple[int, int], start_step: int | None = None,
                        mode: str = "step") -> dict[str, Any]:
    """How well the dense frames of a window reproduce the coarse frames inside it.

    Both dumps are read as text in float64.  Every coarse frame of the run with
    ``s0 <= step <= s1`` is compared with

    * ``mode="step"`` (fixed dt): the dense frame of the same step;
    * ``mode="time"`` (adaptive steps, which differ between the runs): the dense frames linearly
      interpolated to the coarse frame's time (positions, ``N_s`` of the contacts present in both
      bracketing frames; the nearest frame outside the dense range).

    A dense frame at ``start_step`` (the restart step) carries the net forces ``f`` of LAMMPS's
    setup after ``read_restart`` (evaluated with full-step velocities where the run used
    half-step ones), so its ``df`` is reported as ``df_start`` and left out of the maximum
    ``df``; its positions and ``N_s`` (``compute pair/local`` uses the full-step velocities in
    both runs) are the run's.

    Returns
    -------
    dict
        ``frames``: per coarse frame ``step``, ``time``, ``dense_step`` / ``dense_time`` (the
        nearest dense frame), ``dx_R`` (largest position difference over the mean radius),
        ``dx_window`` (the same over the largest displacement of a particle across the window),
        ``dN`` (largest ``|Delta N_s|`` of the common contacts over the coarse ``<|N_s|>``),
        ``df`` (largest ``|Delta f|`` of the atoms over their mean ``|f|``; step mode only),
        ``same_contacts``, ``at_start``; the maxima ``dx_R``, ``dx_window``, ``dN``, ``df``
        (these two without the frame at the restart step, which is ``dN_start`` /
        ``df_start``), ``dt`` (largest time offset to the nearest dense frame),
        ``same_contacts`` (all frames); and ``mode``.
    """
    from .dumps import find_dumps

    run_dir, wdir = Path(run_dir), Path(window_dir)
    s0, s1 = int(window_steps[0]), int(window_steps[1])
    ra, rc = find_dumps(run_dir)
    wa, wc = find_dumps(wdir)
    in_win = lambda s, t: s0 <= s <= s1  # noqa: E731
    ca = read_text_frames(ra, in_win, stop_after=s1)
    cc = {f.step: f for f in read_text_frames(rc, in_win, stop_after=s1)}
    da = read_text_frames(wa)
    dc = {f.step: f for f in read_text_frames(wc)}
    empty = {"frames": [], "dx_R": math.nan, "dx_window": math.nan, "dN": math.nan,
             "dN_start": math.nan,
             "df": math.nan, "df_start": math.nan, "dt": math.nan, "same_contacts": False,
             "mode": mode}
    if not ca or not da:
        return empty
    dense_t = np.array([dc[f.step].time if f.step in dc and dc[f.step].time is not None
                        else math.nan for f in da])

    def cols(fr: TextFrame, names: Sequence[str]) -> np.ndarray:
        order = np.argsort(fr.col("id"))
        return fr.data[order][:, [fr.columns.index(n) for n in names]]

    def contacts_at(q: int) -> tuple[np.ndarray, np.ndarray]:
        return _contact_table(dc[da[q].step]) if da[q].step in dc else (np.zeros(0, np.int64),
                                                                         np.zeros(0))

    rmean = float(np.mean(ca[0].col("radius")))
    x_first, x_last = cols(ca[0], ("x", "y")), cols(ca[-1], ("x", "y"))
    moved = float(np.max(np.linalg.norm(x_last - x_first, axis=1))) if len(ca) > 1 else 0.0
    by_step = {f.step: q for q, f in enumerate(da)}
    rows = []
    for f in ca:
        t = cc[f.step].time if f.step in cc else None
        if mode == "step" or t is None:
            if f.step not in by_step:
                continue
            q0 = q1 = by_step[f.step]
            w = 0.0
        else:
            if not np.isfinite(dense_t).any():
                continue
            q1 = int(np.searchsorted(dense_t, t))
            if q1 <= 0 or q1 >= len(da):
                q0 = q1 = min(max(q1, 0), len(da) - 1)
                w = 0.0
            else:
                q0 = q1 - 1
                span = dense_t[q1] - dense_t[q0]
                w = float((t - dense_t[q0]) / span) if span > 0 else 0.0
        near = q1 if w >= 0.5 else q0
        x = (1 - w) * cols(da[q0], ("x", "y")) + w * cols(da[q1], ("x", "y"))
        dx = float(np.max(np.linalg.norm(x - cols(f, ("x", "y")), axis=1)))
        row: dict[str, Any] = {
            "step": f.step, "time": t, "dense_step": da[near].step,
            "dense_time": float(dense_t[near]) if np.isfinite(dense_t[near]) else None,
            "dx_R": dx / rmean, "dx_window": dx / moved if moved > 0 else math.nan,
            "at_start": start_step is not None and q0 == q1 and da[q0].step == start_step}
        if q0 == q1:
            fc = cols(f, ("fx", "fy"))
            row["df"] = float(np.max(np.abs(cols(da[q0], ("fx", "fy")) - fc))
                              / max(float(np.mean(np.abs(fc))), 1e-300))
        if f.step in cc:
            k1, n1 = _contact_table(cc[f.step])
            ka, na = contacts_at(q0)
            kb, nb = contacts_at(q1)
            common, ia, ib = np.intersect1d(ka, kb, return_indices=True)
            n2 = (1 - w) * na[ia] + w * nb[ib]
            both, i1, i2 = np.intersect1d(k1, common, return_indices=True)
            mean = float(np.mean(np.abs(n1))) if len(n1) else math.nan
            row["dN"] = float(np.max(np.abs(n1[i1] - n2[i2])) / mean) if len(both) else math.nan
            row["same_contacts"] = bool(np.array_equal(k1, ka) and np.array_equal(k1, kb))
        rows.append(row)

    def mx(name: str, skip_start: bool = False) -> float:
        vals = [r[name] for r in rows if r.get(name) is not None and np.isfinite(r[name])
                and not (skip_start and r["at_start"])]
        return float(max(vals)) if vals else math.nan

    dts = [abs(r["dense_time"] - r["time"]) for r in rows
           if r["time"] is not None and r["dense_time"] is not None]
    starts = [r["df"] for r in rows if r["at_start"] and "df" in r]
    nstarts = [r["dN"] for r in rows if r["at_start"] and "dN" in r]
    # the frame at the restart step is skipped in df and dN: LAMMPS's setup after read_restart
    # computes the forces with the full-step velocities of the restart file, where the run
    # itself had used its half-step ones (the dumped N_s is the applied force)
    return {"frames": rows, "dx_R": mx("dx_R"), "dx_window": mx("dx_window"),
            "dN": mx("dN", skip_start=True), "dN_start": nstarts[0] if nstarts else math.nan,
            "df": mx("df", skip_start=True), "df_start": starts[0] if starts else math.nan,
            "dt": float(max(dts)) if dts else math.nan,
            "same_contacts": bool(rows) and all(r.get("same_contacts", False) for r in rows),
            "mode": mode}


# ---------------------------------------------------------------------------------------------
# The whole pass
# ---------------------------------------------------------------------------------------------
def find_analysis(run_dir: str | os.PathLike, analysis: str | os.PathLike | None = None) -> Path:
    """The analysis HDF5 of a run: ``analysis``, else ``network.h5`` / ``analysis.h5``.

    Raises
    ------
    UserError
        None found, naming the command that makes one.
    """
    run_dir = Path(run_dir)
    if analysis is not None:
        p = Path(analysis)
        if not p.is_file():
            raise UserError(f"analysis file not found: {p}")
        return p
    for name in ("network.h5", "analysis.h5"):
        if (run_dir / name).is_file():
            return run_dir / name
    raise UserError(f"no analysis in {run_dir} (network.h5): run 'sinternet analyze {run_dir} "
                    f"--output {run_dir / 'network.h5'}' first (or give --analysis FILE)")


def _say(quiet: bool) -> Callable[[str], None]:
    return (lambda msg: None) if quiet else (lambda msg: print(msg, flush=True))


def _event_line(ev: Event) -> str:
    d = ev.details
    w = f"window t = {ev.window_times[0]:.4g}..{ev.window_times[1]:.4g} s"
    if ev.kind == "new_high":
        a, b = ev.contacts[0]
        what = "new contact" if d.get("new_contact") else "crossing"
        return (f"{ev.name:14s} frame {ev.frame} (t = {ev.time:.4g} s): contact {a}-{b} "
                f"({what}), N_s/<|N_s|> = {d['N_norm']:.3g}, {d['distance_to_earlier_high_R']:.1f}"
                f" R from the earlier high forces; {w}")
    return (f"{ev.name:14s} frame {ev.frame} (t = {ev.time:.4g} s): chain track {d['track']}, "
            f"{d['size']} particles (peak {d['peak_size']}), {d['lifetime_frames']} frames, "
            f"forces -{100 * d['drop']:.0f} %, {100 * d['still_high_after']:.0f} % still high "
            f"after; {w}")


def refine_events(run_dir: str | os.PathLike, kinds: Sequence[str] = KINDS,
                  top: int = DEFAULT_TOP, frames: int = DEFAULT_FRAMES, np: int = 1, *,
                  analysis: str | os.PathLike | None = None, from_start: bool = False,
                  figures: bool = True, quiet: bool = True, min_lifetime: int = 2,
                  decay_fraction: float = 0.5) -> dict[str, Any]:
    """Find the events of an analysed run, re-run a dense window around each, analyse and draw.

    Parameters
    ----------
    run_dir : path
        A finished run of ``sinternet run`` (config.toml, dumps, restart files) with its
        analysis HDF5 (``network.h5``).
    kinds : sequence of str
        Event kinds (:data:`KINDS`).
    top : int
        Events per kind.
    frames : int
        Dense frame intervals per window (the window spans two coarse intervals).
    np : int
        MPI ranks of each re-run.
    analysis : path, optional
        The analysis HDF5 (default ``RUN_DIR/network.h5`` or ``analysis.h5``).
    from_start : bool
        Re-run from ``packing.data`` when the run has no restart file.
    figures : bool
        Draw the figures (:func:`event_figures`).
    quiet : bool
        No progress lines.
    min_lifetime, decay_fraction
        See :func:`find_events`.

    Returns
    -------
    dict
        ``run_dir``, ``analysis``, ``events_dir``, ``index`` (the JSON file), ``events`` (one
        dict per event: the :class:`Event` fields, ``dir``, ``h5``, ``rerun`` (see
        :func:`rerun_window`), ``dense_frames``, ``agreement`` (see :func:`compare_with_coarse`)),
        ``agreement`` (maxima over the events), ``figures`` (see :func:`event_figures`),
        ``wall_time``.

    Raises
    ------
    UserError
        No config, analysis or restart files (naming the fix), bad arguments, a failed re-run.
    """
    from .analyze import analyze_run

    ranks = int(np)  # ``np`` is the rank count here (numpy is not used in this function)
    t_wall = _time.perf_counter()
    say = _say(quiet)
    run_dir = Path(run_dir).resolve()
    if not run_dir.is_dir():
        raise UserError(f"run directory not found: {run_dir}")
    kinds = _check_kinds(kinds)
    if int(frames) != frames or frames < 3:
        raise UserError(f"--frames must be an integer >= 3 (denser than the 2 coarse intervals "
                        f"of a window), not {frames}")
    if ranks < 1:
        raise UserError(f"--np must be >= 1, not {ranks}")
    cfg = _run_config(run_dir)
    h5 = find_analysis(run_dir, analysis)
    if not driver.restart_files(run_dir) and not from_start:
        choose_start(run_dir, 0, False)  # raises the one-line error naming the fix
    events = find_events(h5, kinds, top, min_lifetime=min_lifetime,
                         decay_fraction=decay_fraction)
    with _Analysis(h5) as a:
        coarse_steps, coarse_times = a.step.tolist(), a.time.tolist()
        n_frames, high_factor = a.n, a.high_factor
    say(f"events in {h5} ({n_frames} frames, high force > {high_factor:g} <|N_s|>, "
        f"{cfg.run.integrator} run):")
    for kind in kinds:
        if not events[kind]:
            say(f"  {kind}: none found")
        for ev in events[kind]:
            say("  " + _event_line(ev))
    edir = run_dir / EVENTS_DIR
    edir.mkdir(exist_ok=True)
    out_events: list[dict[str, Any]] = []
    n_all = sum(len(v) for v in events.values())
    if n_all:
        say(f"re-running {n_all} window(s), {frames} dense intervals each, on {ranks} rank(s):")
    for kind in kinds:
        for ev in events[kind]:
            wdir = edir / ev.name
            info = rerun_window(run_dir, wdir, ev.window_steps, ev.window_times, frames,
                                ranks, from_start=from_start, coarse_steps=coarse_steps,
                                coarse_times=coarse_times)
            summ = analyze_run(wdir, wdir / "network.h5", high_factor=high_factor,
                               progress=False)
            agree = compare_with_coarse(run_dir, wdir, ev.window_steps, info["start_step"],
                                        info["mode"])
            rec = ev.as_dict()
            rec.update({"dir": str(wdir), "h5": str(wdir / "network.h5"), "rerun": info,
                        "analysis": str(h5),
                        "dense_frames": int(summ["frames"]),
                        "coarse_frames": int(ev.window_frames[1] - ev.window_frames[0] + 1),
                        "agreement": agree})
            (wdir / WINDOW_NAME).write_text(json.dumps(_plain(rec), indent=1) + "\n")
            out_events.append(rec)
            say(f"  {ev.name}: {info['start']} (lead-in {info['lead_in_steps']} steps) -> "
                f"{summ['frames']} frames in t = {ev.window_times[0]:.4g}..{ev.window_times[1]:.4g}"
                f" s ({info['wall_time']:.2f} s); vs the coarse frames: positions "
                f"{agree['dx_R']:.2g} R, N_s {agree['dN']:.2g} <|N_s|>")
    result: dict[str, Any] = {
        "run_dir": str(run_dir), "analysis": str(h5), "events_dir": str(edir),
        "index": str(edir / INDEX_NAME), "integrator": cfg.run.integrator,
        "high_factor": high_factor, "frames": int(frames), "ranks": ranks,
        "kinds": list(kinds), "top": int(top), "events": out_events,
        "agreement": {name: _nanmax([e["agreement"][name] for e in out_events])
                      for name in ("dx_R", "dx_window", "dN", "df", "dt")},
    }
    (edir / INDEX_NAME).write_text(json.dumps(_plain(result), indent=1) + "\n")
    if figures and out_events:
        result["figures"] = event_figures(run_dir, out_events, analysis=h5)
        for fig in result["figures"]["figures"].values():
            say(f"  figure {fig}")
    result["wall_time"] = _time.perf_counter() - t_wall
    (edir / INDEX_NAME).write_text(json.dumps(_plain(result), indent=1) + "\n")
    say(f"index: {edir / INDEX_NAME}")
    return result


def _nanmax(values: Sequence[float]) -> float:
    vals = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    return max(vals) if vals else math.nan


def _plain(x: Any) -> Any:
    """JSON-ready copy (numpy scalars and arrays, tuples, NaN as null)."""
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return [_plain(v) for v in x.tolist()]
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(float(x)) else None
    if isinstance(x, Path):
        return str(x)
    return x


# ---------------------------------------------------------------------------------------------
# Figures
# ---------------------------------------------------------------------------------------------
def _dense_series(h5: Path, ev: Event) -> dict[str, np.ndarray]:
    """Per dense (or coarse) frame of ``h5``: time, the event contacts' forces, thresholds."""
    with _Analysis(h5) as a:
        keys = np.array([x * a.base + y for x, y in ev.contacts], dtype=np.int64)
        n = a.n
        absn = np.full((n, len(keys)), np.nan)
        sign = np.zeros((n, len(keys)))
        high = np.zeros((n, len(keys)), dtype=bool)
        for k in range(n):
            c = a.contacts(k, ("id1", "id2", "N_s", "N_norm", "high"))
            where, present = _sorted_lookup(keys, c["key"])
            absn[k, present] = np.abs(c["N_s"][where[present]])
            sign[k, present] = np.sign(c["N_s"][where[present]])
            high[k, present] = c["high"][where[present]]
        return {"time": a.time.copy(), "step": a.step.copy(), "mean_abs": a.mean_abs.copy(),
                "high_factor": a.high_factor, "abs_N": absn, "sign": sign, "high": high}


def _bracket(times: np.ndarray, state: np.ndarray, lo: int, hi: int, frm: bool,
             last: bool) -> tuple[float, float]:
    """Dense times ``(t_k-1, t_k)`` of a change of ``state`` from ``frm`` to ``not frm`` with
    ``lo < k <= hi``: the last such change (``last``) or the first one; NaN without one."""
    found = [k for k in range(max(lo, 0) + 1, min(hi, len(state) - 1) + 1)
             if state[k - 1] == frm and state[k] != frm]
    if not found:
        return math.nan, math.nan
    k = found[-1] if last else found[0]
    return float(times[k - 1]), float(times[k])


def _panel_frames(n: int, key: Sequence[int], panels: int) -> list[int]:
    chosen = {int(k) for k in key if 0 <= k < n}
    for k in np.linspace(0, n - 1, panels).round().astype(int):
        if len(chosen) >= panels:
            break
        chosen.add(int(k))
    return sorted(chosen)


def event_figures(run_dir: str | os.PathLike, events: Sequence[dict[str, Any]] | None = None,
                  folder: str | os.PathLike | None = None, panels: int = 5,
                  zoom: float = 6.0, analysis: str | os.PathLike | None = None
                  ) -> dict[str, Any]:
    """Fig. 7 / Fig. 8 of every refined event: force networks over the window and |N_s| vs time.

    Each figure has a row of force-network panels of dense frames (the paper's convention,
    :func:`sinternet.plots.force_network`: red attractive, black repulsive, width
    ``|N_s|/<|N_s|>`` of the whole frame), zoomed on the event's particles (``zoom`` mean radii
    around them), the event contacts marked; below, ``|N_s|`` of the event contact (Fig. 7) or
    the mean ``|N_s|`` of the chain's contacts (Fig. 8) against time from the dense frames, with
    the coarse frames overlaid and the high-force threshold ``high_factor <|N_s|>``.

    Parameters
    ----------
    run_dir : path
        The run (its ``events/index.json`` is read when ``events`` is None).
    events : sequence of dict, optional
        Event records as in :func:`refine_events` (``events``).
    folder : path, optional
        Where the PNGs go (default ``RUN_DIR/events``).
    panels : int
        Force-network panels per figure (key frames first: the frames around the refined event).
    zoom : float
        Half-size of the zoomed view beyond the event's particles, in mean radii.
    analysis : path, optional
        The coarse run's analysis HDF5 (default: the one the events were found in).

    Returns
    -------
    dict
        ``figures`` (event name -> PNG path) and ``events`` (event name -> numbers: ``kind``,
        ``window`` (t0, t1), ``coarse_time``, ``dense_frames``, ``coarse_interval`` and
        ``dense_interval`` (s), ``panel_times``, the refined event ``bracket`` (t_before, t_after)
        from the dense frames, and forces: for ``new_high`` ``abs_N_before``/``abs_N_after``
        (N) around the bracket, ``abs_N_max``, ``threshold_after``; for ``chain_decay``
        ``mean_abs_N_start``/``mean_abs_N_end`` (N), ``still_high_end`` (fraction of its
        contacts), ``sign_flipped_end`` (fraction with the opposite sign at the window end);
        ``agreement`` with the coarse frames when known).

    Raises
    ------
    UserError
        No events given and no index in the run.
    """
    from . import plots
    from .store import read_frame

    run_dir = Path(run_dir)
    if events is None:
        index = run_dir / EVENTS_DIR / INDEX_NAME
        if not index.is_file():
            raise UserError(f"no refined events in {run_dir} ({index}): run 'sinternet refine "
                            f"{run_dir}' first")
        events = json.loads(index.read_text())["events"]
    out = Path(folder) if folder is not None else run_dir / EVENTS_DIR
    out.mkdir(parents=True, exist_ok=True)
    coarse_h5 = None
    figs: dict[str, str] = {}
    numbers: dict[str, dict[str, Any]] = {}
    for rec in events:
        ev = Event.from_dict(rec)
        dense_h5 = Path(rec["h5"])
        if coarse_h5 is None:
            coarse_h5 = find_analysis(run_dir, analysis if analysis is not None
                                      else rec.get("analysis"))
        dense = _dense_series(dense_h5, ev)
        coarse = _dense_series(coarse_h5, ev)
        cw = slice(ev.window_frames[0], ev.window_frames[1] + 1)
        t = dense["time"]
        hf = dense["high_factor"]
        thr = hf * dense["mean_abs"]
        num: dict[str, Any] = {"kind": ev.kind, "rank": ev.rank, "figure": FIGURE_OF[ev.kind],
                               "window": [float(t[0]), float(t[-1])],
                               "coarse_time": ev.time, "dense_frames": int(len(t)),
                               "coarse_interval": float(np.median(np.diff(coarse["time"][cw]))),
                               "dense_interval": float(np.median(np.diff(t))),
                               "contacts": [list(c) for c in ev.contacts]}
        if ev.kind == "new_high":
            y = dense["abs_N"][:, 0]
            yc = coarse["abs_N"][cw, 0]
            state = dense["high"][:, 0]
            # the crossing the coarse frames saw: between the frame before and the event frame
            k_event = int(np.argmin(np.abs(t - ev.time)))
            b = _bracket(t, state, 0, k_event, False, last=True)
            kb = int(np.searchsorted(t, b[1])) if np.isfinite(b[1]) else int(np.argmax(state))
            num.update({"bracket": list(b),
                        "abs_N_before": float(y[kb - 1]) if kb >= 1 else math.nan,
                        "abs_N_after": float(y[kb]), "abs_N_max": float(np.nanmax(y)),
                        "threshold_after": float(thr[kb]),
                        "new_contact": bool(ev.details.get("new_contact"))})
            key_frames = [kb - 1, kb, kb + 2, len(t) - 1]
            ylabel = f"|N_s| of contact {ev.contacts[0][0]}-{ev.contacts[0][1]} (N)"
        else:
            y = np.nanmean(dense["abs_N"], axis=1)
            yc = np.nanmean(coarse["abs_N"][cw], axis=1)
            frac = dense["high"].mean(axis=1)
            state = frac > float(ev.details.get("decay_fraction", 0.5))
            # the decay the coarse frames saw: after the chain's last coarse frame
            k_event = int(np.argmin(np.abs(t - ev.time)))
            b = _bracket(t, state, k_event, len(t) - 1, True, last=False)
            kb = int(np.searchsorted(t, b[1])) if np.isfinite(b[1]) else len(t) - 1
            s_end, s_ev = dense["sign"][-1], dense["sign"][k_event]
            ok = (s_end != 0) & (s_ev != 0)
            num.update({"bracket": list(b), "mean_abs_N_start": float(y[0]),
                        "mean_abs_N_event": float(y[k_event]), "mean_abs_N_end": float(y[-1]),
                        "still_high_end": float(frac[-1]),
                        "sign_flipped_end": float(np.mean(s_end[ok] != s_ev[ok]))
                        if ok.any() else math.nan,
                        "size": int(ev.details.get("size", len(ev.particles)))})
            key_frames = [0, k_event, kb - 1, kb, len(t) - 1]
            ylabel = f"mean |N_s| of the chain's {len(ev.contacts)} contacts (N)"
        picks = _panel_frames(len(t), key_frames, panels)
        num["panel_times"] = [float(t[k]) for k in picks]
        if "agreement" in rec:
            num["agreement"] = {k: rec["agreement"].get(k) for k in ("dx_R", "dN", "dt")}

        # ---- the figure
        fig = plots.plt.figure(figsize=(3.2 * len(picks), 6.6))
        gs = fig.add_gridspec(2, len(picks), height_ratios=(1.25, 1.0))
        centre = None
        for col, k in enumerate(picks):
            fr = read_frame(dense_h5, k)
            ids = np.asarray(fr["ids"])
            row = {int(v): q for q, v in enumerate(ids)}
            c = fr["contacts"]
            i = np.array([row[int(v)] for v in c["id1"]], dtype=int)
            j = np.array([row[int(v)] for v in c["id2"]], dtype=int)
            keys = set(ev.contacts)
            mark = np.array([(int(p), int(q)) in keys for p, q in zip(c["id1"], c["id2"])],
                            dtype=bool)
            pos, rad = np.asarray(fr["pos"], dtype=float), np.asarray(fr["radius"], dtype=float)
            ax = fig.add_subplot(gs[0, col])
            plots.force_network(pos, rad, i, j, np.asarray(c["N_s"]), ax=ax, highlight=mark,
                                title=f"({chr(ord('a') + col)}) t = {fr['time']:.6g} s, "
                                f"step {fr['step']}")
            mine = np.array([row[p] for p in ev.particles if p in row], dtype=int)
            if centre is None:
                centre = pos[mine].mean(axis=0)
                half = float(np.max(np.linalg.norm(pos[mine] - centre, axis=1))) + zoom * float(
                    np.mean(rad))
            ax.set_xlim(centre[0] - half, centre[0] + half)
            ax.set_ylim(centre[1] - half, centre[1] + half)
            tip = pos[mine].mean(axis=0)
            ax.annotate("", xy=(tip[0], tip[1]), xytext=(tip[0] + 0.55 * half,
                                                           tip[1] + 0.55 * half),
                        arrowprops={"arrowstyle": "->", "color": "#1f77b4", "lw": 1.5})
        ax = fig.add_subplot(gs[1, :])
        ax.plot(t, y, "o-", ms=3, lw=1, color="#1f77b4", label=f"dense re-run ({len(t)} frames)")
        ax.plot(coarse["time"][cw], yc, "s", ms=9, mfc="none", mew=1.5, color="k",
                label=f"coarse run ({len(yc)} frames)")
        ax.plot(t, thr, "--", lw=1, color="#7f7f7f",
                label=f"high-force threshold {hf:g} <|N_s|>")
        ax.plot(coarse["time"][cw], hf * coarse["mean_abs"][cw], "x", ms=7, color="#7f7f7f",
                label="threshold in the coarse frames")
        for k in picks:
            ax.axvline(t[k], color="#bbbbbb", lw=0.6, zorder=0)
        if np.isfinite(b[0]):
            ax.axvspan(b[0], b[1], color="#ff7f0e", alpha=0.2,
                       label=f"event between {b[0]:.6g} and {b[1]:.6g} s")
        ax.set_xlabel("time (s)")
        ax.set_ylabel(ylabel)
        if np.nanmin(np.concatenate([y, thr])) > 0:
            ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
        title = ("Fig. 7: a new high force appears" if ev.kind == "new_high"
                 else "Fig. 8: a high-force chain decays")
        ax.set_title(f"{title} ({ev.name}, coarse frame {ev.frame} at t = {ev.time:.4g} s; "
                     "panels: red attractive, black repulsive, width |N_s|/<|N_s|>, dots = "
                     "event contacts)", fontsize=9)
        path = plots.save(fig, out / f"{FIGURE_OF[ev.kind]}_{ev.name}.png")
        figs[ev.name] = str(path)
        numbers[ev.name] = _plain(num)
    return {"figures": figs, "events": numbers}


if __name__ == "__main__":  # the re-run worker under mpiexec (see rerun_window)
    sys.exit(_worker_main(sys.argv[1:]))
