"""Pass 1 of ``sinternet refine``: find the force-network events of an analysed run (Fig. 7/8).

Definitions: the docstring of :mod:`sinternet.refine`.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sinternet.errors import UserError
from sinternet.refine.common import DEFAULT_TOP, KINDS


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
    def from_dict(cls, d: dict[str, Any]) -> Event:
        """Inverse of :meth:`as_dict`."""
        return cls(
            kind=d["kind"],
            rank=int(d["rank"]),
            frame=int(d["frame"]),
            step=int(d["step"]),
            time=float(d["time"]),
            window_frames=tuple(int(x) for x in d["window_frames"]),
            window_steps=tuple(int(x) for x in d["window_steps"]),
            window_times=tuple(float(x) for x in d["window_times"]),
            score=float(d["score"]),
            contacts=[(int(a), int(b)) for a, b in d["contacts"]],
            particles=[int(p) for p in d["particles"]],
            details=dict(d["details"]),
        )


class CoarseAnalysis:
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

    def __enter__(self) -> CoarseAnalysis:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def contacts(
        self, k: int, names: Sequence[str] = ("id1", "id2", "N_s", "N_norm", "high", "chain")
    ) -> dict[str, np.ndarray]:
        lo, hi = int(self.c_off[k]), int(self.c_off[k + 1])
        out = {name: self.f[f"contacts/{name}"][lo:hi] for name in names}
        out["key"] = out["id1"].astype(np.int64) * self.base + out["id2"].astype(np.int64)
        return out

    def chains(self, k: int) -> dict[str, Any]:
        lo, hi = int(self.ch_off[k]), int(self.ch_off[k + 1])
        track = self.f["chains/track"][lo:hi]
        sizes = self.f["chains/n_particles"][lo:hi]
        mo = self.ch_moff[lo : hi + 1]
        flat = self.f["chains/members"][int(mo[0]) : int(mo[-1])] if hi > lo else np.zeros(0)
        members = np.split(flat, (mo[1:-1] - mo[0]).astype(np.int64)) if hi > lo else []
        return {"track": track, "sizes": sizes, "members": members}

    def positions(self, k: int) -> np.ndarray:
        return self.f["atoms/position"][k]

    def radius(self, k: int) -> np.ndarray:
        return self.f["atoms/radius"][k]

    def tracks(self) -> dict[str, np.ndarray]:
        g = self.f["chain_tracks"] if "chain_tracks" in self.f else {}
        return {name: g[name][()] for name in g}


def sorted_lookup(keys: np.ndarray, ref_keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions of ``keys`` in ``ref_keys`` (any order) and whether each is present."""
    if len(ref_keys) == 0:
        return np.zeros(len(keys), dtype=np.int64), np.zeros(len(keys), dtype=bool)
    order = np.argsort(ref_keys, kind="stable")
    srt = ref_keys[order]
    pos = np.minimum(np.searchsorted(srt, keys), len(srt) - 1)
    found = srt[pos] == keys
    return order[pos], found


def _window(
    a: CoarseAnalysis, e: int
) -> tuple[tuple[int, int], tuple[int, int], tuple[float, float]]:
    lo, hi = max(e - 1, 0), min(e + 1, a.n - 1)
    return ((lo, hi), (int(a.step[lo]), int(a.step[hi])), (float(a.time[lo]), float(a.time[hi])))


def _new_high_candidates(a: CoarseAnalysis) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    prev = a.contacts(0) if a.n else None
    for k in range(1, a.n):
        cur = a.contacts(k)
        if not prev["high"].any():  # no force network yet to emerge into (see module doc)
            prev = cur
            continue
        where, present = sorted_lookup(cur["key"], prev["key"])
        was_high = np.zeros(len(cur["key"]), dtype=bool)
        was_high[present] = prev["high"][where[present]]
        cand = np.flatnonzero(cur["high"] & ~was_high)
        if len(cand):
            pos = a.positions(k - 1)
            hp = np.flatnonzero(prev["high"])
            mids_prev = 0.5 * (
                pos[[a.row[int(v)] for v in prev["id1"][hp]]]
                + pos[[a.row[int(v)] for v in prev["id2"][hp]]]
            )
            rmean = float(np.mean(a.radius(k)))
        for c in cand:
            id1, id2 = int(cur["id1"][c]), int(cur["id2"][c])
            mid = 0.5 * (pos[a.row[id1]] + pos[a.row[id2]])
            dist = float(np.min(np.linalg.norm(mids_prev - mid, axis=1))) / rmean
            before = float(prev["N_norm"][where[c]]) if present[c] else float("nan")
            out.append(
                {
                    "frame": k,
                    "score": float(abs(cur["N_norm"][c])),
                    "contacts": [(id1, id2)],
                    "particles": [id1, id2],
                    "key": int(cur["key"][c]),
                    "details": {
                        "new_contact": bool(not present[c]),
                        "N_s": float(cur["N_s"][c]),
                        "N_norm": float(cur["N_norm"][c]),
                        "N_norm_before": before,
                        "mean_abs_N": float(a.mean_abs[k]),
                        "distance_to_earlier_high_R": dist,
                        "high_factor": a.high_factor,
                    },
                }
            )
        prev = cur
    return out


def _chain_decay_candidates(
    a: CoarseAnalysis, min_lifetime: int, decay_fraction: float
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
        where, present = sorted_lookup(cur["key"][mine], nxt["key"])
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
        out.append(
            {
                "frame": L,
                "score": size * drop,
                "order": (size * drop, int(tr["lifetime_frames"][q]), float(absn.mean())),
                "contacts": [(int(cur["id1"][m]), int(cur["id2"][m])) for m in mine],
                "particles": members,
                "key": int(tr["id"][q]),
                "details": {
                    "track": int(tr["id"][q]),
                    "size": int(ch["sizes"][r]),
                    "peak_size": int(tr["peak_size"][q]),
                    "lifetime_frames": int(tr["lifetime_frames"][q]),
                    "first_time": float(tr["first_time"][q]),
                    "last_time": float(tr["last_time"][q]),
                    "mean_N_norm": float(absn.mean()),
                    "mean_abs_N": f_now,
                    "mean_abs_N_after": float(after.mean()),
                    "drop": drop,
                    "still_high_after": frac,
                    "attractive": int((cur["N_s"][mine] < 0).sum()),
                    "repulsive": int((cur["N_s"][mine] > 0).sum()),
                    "decay_fraction": float(decay_fraction),
                    "high_factor": a.high_factor,
                },
            }
        )
    return out


def find_events(
    h5: str | os.PathLike,
    kinds: Sequence[str] = KINDS,
    top: int = DEFAULT_TOP,
    *,
    min_lifetime: int = 2,
    decay_fraction: float = 0.5,
    distinct_frames: bool = True,
) -> dict[str, list[Event]]:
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
    kinds = check_kinds(kinds)
    if int(top) < 1:
        raise UserError(f"top must be >= 1, not {top}")
    result: dict[str, list[Event]] = {}
    with CoarseAnalysis(Path(h5)) as a:
        for kind in kinds:
            if kind == "new_high":
                cands = sorted(_new_high_candidates(a), key=lambda c: (-c["score"], c["frame"]))
            else:
                cands = sorted(
                    _chain_decay_candidates(a, min_lifetime, decay_fraction),
                    key=lambda c: tuple(-x for x in c["order"]) + (c["frame"],),
                )
            picked: list[Event] = []
            keys, frames_used = set(), set()
            for c in cands:
                if c["key"] in keys or (distinct_frames and c["frame"] in frames_used):
                    continue
                keys.add(c["key"])
                frames_used.add(c["frame"])
                wf, ws, wt = _window(a, c["frame"])
                picked.append(
                    Event(
                        kind=kind,
                        rank=len(picked) + 1,
                        frame=c["frame"],
                        step=int(a.step[c["frame"]]),
                        time=float(a.time[c["frame"]]),
                        window_frames=wf,
                        window_steps=ws,
                        window_times=wt,
                        score=c["score"],
                        contacts=c["contacts"],
                        particles=c["particles"],
                        details=c["details"],
                    )
                )
                if len(picked) == top:
                    break
            result[kind] = picked
    return result


def check_kinds(kinds: Sequence[str] | str) -> tuple[str, ...]:
    if isinstance(kinds, str):
        kinds = [k.strip() for k in kinds.split(",") if k.strip()]
    kinds = tuple(kinds)
    bad = [k for k in kinds if k not in KINDS]
    if bad or not kinds:
        raise UserError(
            f"unknown event kind {bad[0] if bad else '(none)'!r}; the kinds are {', '.join(KINDS)}"
        )
    return kinds
