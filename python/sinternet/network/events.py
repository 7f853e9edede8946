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

    def update(
        self,
        frame: int,
        step: int,
        time: float,
        members: list[np.ndarray],
        sizes: np.ndarray | None = None,
        values: np.ndarray | None = None,
        signs: np.ndarray | None = None,
    ) -> np.ndarray:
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
                self.tracks.append(
                    Track(
                        id=int(ids[ck]),
                        first_frame=frame,
                        first_step=step,
                        first_time=time,
                        last_frame=frame,
                        last_step=step,
                        last_time=time,
                        parent=best_parent.get(ck, -1),
                    )
                )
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


# ----------------------------------------------------------------------------- lifetimes


def survival_curve(durations: np.ndarray, censored: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Kaplan-Meier survival curve of track lifetimes (:func:`scipy.stats.ecdf`).

    Parameters
    ----------
    durations : numpy.ndarray
        Lifetime of each track (any unit; see :func:`track_durations`).
    censored : numpy.ndarray of bool
        The track was still alive when observation ended (its lifetime is a lower bound).

    Returns
    -------
    (times, survival) : tuple of numpy.ndarray
        The distinct event times and the probability to live longer than each (empty arrays
        when every track is censored or there is none).
    """
    from scipy.stats import CensoredData, ecdf

    d = np.asarray(durations, dtype=float)
    c = np.asarray(censored, dtype=bool)
    if not np.any(~c):
        return np.zeros(0), np.zeros(0)
    sf = ecdf(CensoredData.right_censored(d, c)).sf
    return np.asarray(sf.quantiles, dtype=float), np.asarray(sf.probabilities, dtype=float)


def median_survival(durations: np.ndarray, censored: np.ndarray) -> float:
    """Smallest time at which the Kaplan-Meier survival falls to 1/2 or below (NaN: never)."""
    t, s = survival_curve(durations, censored)
    hit = np.flatnonzero(s <= 0.5)
    return float(t[hit[0]]) if len(hit) else float("nan")


def track_durations(lifetime_frames: np.ndarray, interval: float) -> np.ndarray:
    """Lifetime of tracks seen in ``k`` consecutive frames of spacing ``interval``: ``k * interval``.

    A structure seen in ``k`` frames lived between ``(k - 1)`` and ``(k + 1)`` intervals; ``k``
    intervals is the middle of that bracket (and is > 0 for a structure seen once).
    """
    return np.asarray(lifetime_frames, dtype=float) * float(interval)


def compare_lifetimes(
    a: np.ndarray, a_censored: np.ndarray, b: np.ndarray, b_censored: np.ndarray
) -> dict[str, float]:
    """Log-rank test that tracks ``a`` outlive tracks ``b`` (:func:`scipy.stats.logrank`).

    Parameters
    ----------
    a, b : numpy.ndarray
        Lifetimes of the two kinds of tracks.
    a_censored, b_censored : numpy.ndarray of bool
        Right-censored (still alive at the end).

    Returns
    -------
    dict
        ``n_a``, ``n_b``, ``median_a``, ``median_b`` (Kaplan-Meier medians, NaN if the curve
        never falls to 1/2), ``mean_a``, ``mean_b`` (plain means, censored ones included),
        ``z`` and ``p`` (one-sided: survival of ``a`` favoured; NaN when a sample is empty).
    """
    from scipy.stats import CensoredData, logrank

    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    ac, bc = np.asarray(a_censored, dtype=bool), np.asarray(b_censored, dtype=bool)
    out = {
        "n_a": int(len(a)),
        "n_b": int(len(b)),
        "median_a": median_survival(a, ac) if len(a) else float("nan"),
        "median_b": median_survival(b, bc) if len(b) else float("nan"),
        "mean_a": float(a.mean()) if len(a) else float("nan"),
        "mean_b": float(b.mean()) if len(b) else float("nan"),
        "z": float("nan"),
        "p": float("nan"),
    }
    if len(a) and len(b) and (np.any(~ac) or np.any(~bc)):
        t = logrank(
            CensoredData.right_censored(a, ac),
            CensoredData.right_censored(b, bc),
            alternative="less",
        )
        out["z"], out["p"] = float(t.statistic), float(t.pvalue)
    return out


# ----------------------------------------------------------------------------- new high forces


def nearest_distances(points: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Distance from every point to the nearest reference point (inf without references)."""
    from scipy.spatial import cKDTree

    points = np.asarray(points, dtype=float).reshape(-1, 2)
    ref = np.asarray(ref, dtype=float).reshape(-1, 2)
    if not len(ref):
        return np.full(len(points), np.inf)
    return cKDTree(ref).query(points)[0] if len(points) else np.zeros(0)


def rise_decay_times(
    t: np.ndarray, y: np.ndarray, lo: float = 0.1, hi: float = 0.9
) -> dict[str, float]:
    """Rise and decay times of the peak of a series (a force against time).

    The amplitude is ``A = peak - base`` with ``base`` the smallest value before the peak.  The
    *rise time* is the time from the last crossing of ``base + lo A`` before the peak to the
    first crossing of ``base + hi A``; the *decay time* the time from the last ``base + hi A``
    after the peak to the first ``base + lo A`` after it.  Crossings are interpolated linearly
    between samples.  A series that does not fall back to ``base + lo A`` by its end has a
    censored decay time: ``decay`` is then the lower bound ``t_end - t(hi crossing)``.

    Returns
    -------
    dict
        ``t_peak``, ``amplitude``, ``rise``, ``decay``, ``decay_censored`` (1.0 / 0.0); rise
        NaN when the peak is the first sample (no rise seen).
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    k = int(np.argmax(y))
    base = float(np.min(y[: k + 1]))
    amp = float(y[k]) - base
    out = {
        "t_peak": float(t[k]),
        "amplitude": amp,
        "rise": float("nan"),
        "decay": float("nan"),
        "decay_censored": 1.0,
    }
    if not amp > 0:
        return out
    y_lo, y_hi = base + lo * amp, base + hi * amp

    def cross(i0: int, i1: int, level: float) -> float:  # level between y[i0] and y[i1]
        f = (level - y[i0]) / (y[i1] - y[i0]) if y[i1] != y[i0] else 0.0
        return float(t[i0] + f * (t[i1] - t[i0]))

    if k > 0:
        below = np.flatnonzero(y[:k] <= y_lo)
        i = int(below[-1])  # exists: base <= y_lo
        above = i + int(np.argmax(y[i : k + 1] >= y_hi))
        out["rise"] = cross(above - 1, above, y_hi) - cross(i, i + 1, y_lo)
    fall = np.flatnonzero(y[k:] < y_hi)  # the first sample below base + hi A after the peak
    if not len(fall):
        out["decay"] = float(t[-1] - t[k])
        return out
    j = k + int(fall[0])
    t_hi = cross(j - 1, j, y_hi)
    low = np.flatnonzero(y[j:] <= y_lo)
    if not len(low):
        out["decay"] = float(t[-1] - t_hi)
        return out
    m = j + int(low[0])
    out["decay"] = cross(m - 1, m, y_lo) - t_hi
    out["decay_censored"] = 0.0
    return out
