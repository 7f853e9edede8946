"""Events between consecutive analysed frames: new contacts, and births/deaths of structures.

Definitions
-----------
Contact key
    A contact is the unordered pair of atom ids, keyed ``min id * K + max id`` with ``K`` above
    every id.
New contact
    A contact of frame ``t`` whose key is absent from the previous *analysed* frame ``t - 1``
    (with ``--every N`` the interval spans N dumped frames).  The first analysed frame has no
    new contacts (0).  A new contact *carries a high force* when it is a high-force contact of
    frame ``t`` (``|N_s| > high_factor <|N_s|>``).  Lost contacts are the converse.
Tracks (chains and rings)
    Structures of consecutive analysed frames are matched by their member particles: the pair
    sharing the most particles is matched first, greedily, each structure at most once (rings
    also need the same boundary sign).  A matched structure continues its predecessor's track;
    an unmatched one is *born* (its ``parent`` is the predecessor it shares most particles with,
    if any: it split off); a predecessor left unmatched has *died* (it decayed, or merged into
    the structure that took its members).  ``lifetime_frames = last - first + 1`` and
    ``lifetime = time(last) - time(first)``; a track alive in the last frame is ``censored``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sinternet.geometry import contact_keys  # noqa: F401  (the analysis names contacts by it)


def in_sorted(keys: np.ndarray, sorted_ref: np.ndarray) -> np.ndarray:
    """Mask of ``keys`` present in the sorted array ``sorted_ref``."""
    if len(sorted_ref) == 0:
        return np.zeros(len(keys), dtype=bool)
    pos = np.searchsorted(sorted_ref, keys)
    pos = np.minimum(pos, len(sorted_ref) - 1)
    return sorted_ref[pos] == keys


def new_contacts(prev_keys: np.ndarray | None, keys: np.ndarray) -> np.ndarray:
    """Mask of the contacts (by key) absent from the previous frame's sorted keys.

    ``prev_keys=None`` (first frame) gives no new contact.
    """
    if prev_keys is None:
        return np.zeros(len(keys), dtype=bool)
    return ~in_sorted(keys, prev_keys)


def overlaps(prev: list[np.ndarray], cur: list[np.ndarray]) -> tuple[np.ndarray, ...]:
    """Shared members between two lists of member arrays.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray, numpy.ndarray)
        Indices into ``prev`` and ``cur`` and the number of shared members, for every pair that
        shares at least one.
    """
    empty = np.zeros(0, dtype=np.int64)
    if not prev or not cur:
        return empty, empty, empty
    pm = np.concatenate(prev)
    po = np.repeat(np.arange(len(prev)), [len(m) for m in prev])
    cm = np.concatenate(cur)
    co = np.repeat(np.arange(len(cur)), [len(m) for m in cur])
    order = np.argsort(pm, kind="stable")
    pm, po = pm[order], po[order]
    lo = np.searchsorted(pm, cm, "left")
    hi = np.searchsorted(pm, cm, "right")
    reps = hi - lo
    if reps.sum() == 0:
        return empty, empty, empty
    k = np.repeat(np.arange(len(cm)), reps)
    idx = np.repeat(lo, reps) + (np.arange(reps.sum()) - np.repeat(np.cumsum(reps) - reps, reps))
    code = po[idx] * np.int64(len(cur)) + co[k]
    code, count = np.unique(code, return_counts=True)
    return code // len(cur), code % len(cur), count


@dataclass
class Track:
    """Life of one tracked structure."""

    id: int
    first_frame: int
    first_step: int
    first_time: float
    last_frame: int
    last_step: int
    last_time: float
    parent: int = -1
    peak_size: int = 0
    peak_value: float = 0.0
    sign: int = 0

    @property
    def lifetime_frames(self) -> int:
        """Analysed frames the structure was seen in (first to last)."""
        return self.last_frame - self.first_frame + 1


@dataclass
class OverlapTracker:
    """Track structures (lists of member particle ids per frame) by overlapping members.

    ``update`` returns the track id of every structure of the new frame; ``tracks`` holds one
    :class:`Track` per structure ever seen (its size grows with the number of structures, not
    with the frame size).
    """

    tracks: list[Track] = field(default_factory=list)
    _prev_members: list[np.ndarray] = field(default_factory=list)
    _prev_ids: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def update(self, frame: int, step: int, time: float, members: list[np.ndarray],
               sizes: np.ndarray | None = None, values: np.ndarray | None = None,
               signs: np.ndarray | None = None) -> np.ndarray:
        """Match the structures of a new frame against the previous one.

        Parameters
        ----------
        frame, step, time : int, int, float
            Analysed-frame index, timestep and time.
        members : list of numpy.ndarray
            Member keys of each structure (atom ids; for signed structures encode the sign in
            the key so that only same-sign structures match).
        sizes, values, signs : numpy.ndarray, optional
            Per structure: size (for ``peak_size``), a value (for ``peak_value``) and a sign.

        Returns
        -------
        numpy.ndarray
            Track id of each structure.
        """
        n = len(members)
        ids = np.full(n, -1, dtype=np.int64)
        p, c, cnt = overlaps(self._prev_members, members)
        order = np.lexsort((c, p, -cnt))
        used_prev = set()
        best_parent = {}
        for k in order:
            pk, ck = int(p[k]), int(c[k])
            best_parent.setdefault(ck, int(self._prev_ids[pk]))
            if ids[ck] >= 0 or pk in used_prev:
                continue
            ids[ck] = self._prev_ids[pk]
            used_prev.add(pk)
        for ck in range(n):
            if ids[ck] < 0:
                ids[ck] = len(self.tracks)
                self.tracks.append(Track(id=int(ids[ck]), first_frame=frame, first_step=step,
                                         first_time=time, last_frame=frame, last_step=step,
                                         last_time=time, parent=best_parent.get(ck, -1)))
            t = self.tracks[ids[ck]]
            t.last_frame, t.last_step, t.last_time = frame, step, time
            size = len(members[ck]) if sizes is None else int(sizes[ck])
            t.peak_size = max(t.peak_size, size)
            if values is not None:
                t.peak_value = max(t.peak_value, float(values[ck]))
            if signs is not None:
                t.sign = int(signs[ck])
        self._prev_members = list(members)
        self._prev_ids = ids
        return ids

    def table(self, last_frame: int) -> dict[str, np.ndarray]:
        """Columns of all tracks (``censored``: still alive at ``last_frame``)."""
        t = self.tracks
        cols = {
            "id": np.array([x.id for x in t], dtype=np.int64),
            "first_frame": np.array([x.first_frame for x in t], dtype=np.int64),
            "last_frame": np.array([x.last_frame for x in t], dtype=np.int64),
            "first_step": np.array([x.first_step for x in t], dtype=np.int64),
            "last_step": np.array([x.last_step for x in t], dtype=np.int64),
            "first_time": np.array([x.first_time for x in t], dtype=float),
            "last_time": np.array([x.last_time for x in t], dtype=float),
            "parent": np.array([x.parent for x in t], dtype=np.int64),
            "peak_size": np.array([x.peak_size for x in t], dtype=np.int64),
            "peak_value": np.array([x.peak_value for x in t], dtype=float),
            "sign": np.array([x.sign for x in t], dtype=np.int64),
        }
        cols["lifetime_frames"] = cols["last_frame"] - cols["first_frame"] + 1
        cols["lifetime"] = cols["last_time"] - cols["first_time"]
        cols["censored"] = cols["last_frame"] == last_frame
        return cols
