"""The measures behind the claims table, from an analysed run (no figures).

:func:`run_measures` reads the analysis HDF5 of a run (``network.h5``) and, when the run was
refined, its dense event windows (``events/index.json`` and ``events/*/network.h5``), and
returns plain numbers for every claim of Fig. 3-9 (:mod:`sinternet_studies.claims` turns them
into verdicts).  Definitions:

Fig. 3
    Every closed polygon of >= 4 sides of the first frame, its fate at the last frame
    (:func:`sinternet.network.fates.pore_fates`) and a Mann-Whitney U test of the initial pore
    area between the fates (:func:`~sinternet.network.fates.fate_rank_test`).
Fig. 4
    Attractive fraction at the frames nearest 5000 s and 25000 s; the coefficient of variation
    of ``|N_s|`` per frame (:func:`~sinternet.network.forces.coefficient_of_variation`) in the
    early window 5000-25000 s against the last :data:`LATE_FRACTION` of the frames
    (medians, Mann-Whitney U one-sided: late > early).
Fig. 5/6
    Ring sizes (particles on the boundary + inside; the smallest of all, and the median over
    the frames of each frame's largest ring), ``F_in/F_on``, and |ln F_in/F_on| of the
    smallest rings (the smallest size with >= 3 rings; the paper's is 7 particles) against the
    larger ones (Mann-Whitney U, one-sided: smaller).
Per high-force threshold (:data:`~sinternet.network.forces.HIGH_FACTORS`), recomputed from the
stored ``N_s`` of every frame:
    * chains (connected high-force sets of >= 3 particles), tracked by shared particles
      (:class:`~sinternet.network.events.OverlapTracker`); lifetimes ``frames seen x frame
      interval`` with censoring, against the ring tracks (log-rank test and Kaplan-Meier
      medians, :func:`~sinternet.network.events.compare_lifetimes`);
    * new contacts (absent in the previous frame) and those with a high force, split by sign
      when they are first seen and one frame later (the same contacts);
    * new high-force contacts (high now, not high in the previous frame): the distance from
      their midpoint to the nearest contact that was high in the previous frame, against the
      same distance for every contact that was not high in the previous frame (a contact
      chosen at random); Mann-Whitney U, one-sided: new ones farther;
    * decayed chains (the track ends before the run does and at most half of its contacts
      are still high in the next frame): whether a high-force contact of the opposite sign
      joins two of its particles within :data:`OPPOSITE_WINDOW` frames, and whether one of
      the chain's own sign does.
Refined windows (Fig. 7/8; :func:`refined_measures`)
    ``new_high`` events: the rise and decay times of the contact's ``|N_s|``
    (:func:`~sinternet.network.events.rise_decay_times`); ``chain_decay`` events: the 90 -> 10 %
    fall time of the chain's mean ``|N_s|``, in dense frame intervals; and ring and chain
    lifetimes inside the windows (tracks born inside a window; censored at its end).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sinternet.network.events import (
    OverlapTracker,
    compare_lifetimes,
    nearest_distances,
    rise_decay_times,
    track_durations,
)
from sinternet.network.fates import fate_rank_test, pore_fates
from sinternet.network.forces import (
    HIGH_FACTORS,
    coefficient_of_variation,
    force_chains,
    high_force_mask,
)

#: Version of the measures (cached ``claim_measures.json`` of another version are redone).
MEASURES_VERSION = 3
#: Coarse frames after a chain's death in which an opposite-sign high force is looked for.
OPPOSITE_WINDOW = 5
#: The late window of the uniformity comparison: the last 10 % of the frames.
LATE_FRACTION = 0.1
#: The early window of the uniformity comparison (s): Fig. 4's 5000 and 25000 steps.
EARLY_WINDOW = (5000.0, 25000.0)
#: Chains need at least this many particles.
MIN_CHAIN = 3


class _Run:
    """The arrays of an analysis file that the measures need, read once."""

    def __init__(self, h5: Path) -> None:
        import h5py

        with h5py.File(h5, "r") as f:
            self.time = f["series/time"][()]
            self.step = f["series/step"][()]
            self.frac_attractive = f["series/frac_attractive"][()]
            self.ids = f["atoms/id"][()]
            self.pos = f["atoms/position"][()]
            self.R = float(np.mean(f["atoms/radius"][0]))
            c = f["contacts"]
            self.off = c["offsets"][()]
            self.id1, self.id2, self.N_s = c["id1"][()], c["id2"][()], c["N_s"][()]
            self.groups = {
                g: {k: f[f"{g}/{k}"][()] for k in f[g]}
                for g in ("tracking", "rings", "ring_tracks")
                if g in f
            }
            self.attrs = dict(f.attrs)
        self.n = len(self.time)
        self.base = int(self.ids.max()) + 1
        self.row = np.full(self.base, -1, dtype=np.int64)
        self.row[self.ids] = np.arange(len(self.ids))
        self.interval = float(np.median(np.diff(self.time))) if self.n > 1 else math.nan

    def frame(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Rows i, j, keys and N_s of the contacts of frame k (sorted by key)."""
        sl = slice(int(self.off[k]), int(self.off[k + 1]))
        a, b = self.id1[sl], self.id2[sl]
        return self.row[a], self.row[b], a.astype(np.int64) * self.base + b, self.N_s[sl]


def _lookup(keys: np.ndarray, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index of each key in the sorted ``ref`` and whether it is there."""
    pos = np.clip(np.searchsorted(ref, keys), 0, max(len(ref) - 1, 0))
    found = (ref[pos] == keys) if len(ref) else np.zeros(len(keys), dtype=bool)
    return pos, found


def _fig3(run: _Run) -> dict[str, Any]:
    tr = run.groups.get("tracking", {})
    if not len(tr.get("sides", [])):
        return {"polygons": 0}
    fates = pore_fates(
        tr["n_inside"][-1], tr["max_sides"][-1], tr["pore_area"][-1], tr["initial_pore_area"]
    )
    area = np.asarray(tr["initial_pore_area"]) / run.R**2
    test = fate_rank_test(area, fates)
    return {
        "polygons": int(len(fates)),
        "fates": fates.tolist(),
        "initial_pore_area_R2": area.tolist(),
        "sides": np.asarray(tr["sides"]).tolist(),
        **test,
    }


def _fig4(run: _Run, cv: np.ndarray) -> dict[str, Any]:
    from scipy.stats import mannwhitneyu

    t, fa = run.time, run.frac_attractive
    k5, k25 = int(np.argmin(np.abs(t - 5000.0))), int(np.argmin(np.abs(t - 25000.0)))
    early = cv[(t >= EARLY_WINDOW[0]) & (t <= EARLY_WINDOW[1]) & np.isfinite(cv)]
    n_late = max(int(round(LATE_FRACTION * run.n)), 1)
    late = cv[-n_late:][np.isfinite(cv[-n_late:])]
    out = {
        "frac_attractive_5000": float(fa[k5]),
        "frac_attractive_25000": float(fa[k25]),
        "t_frac_5000": float(t[k5]),
        "t_frac_25000": float(t[k25]),
        "frac_attractive_first": float(fa[0]),
        "frac_attractive_last": float(fa[-1]),
        "cv_early": float(np.median(early)) if len(early) else math.nan,
        "cv_late": float(np.median(late)) if len(late) else math.nan,
        "cv_early_frames": int(len(early)),
        "cv_late_frames": int(len(late)),
        "t_late_from": float(t[-n_late]),
        "cv_p": math.nan,
    }
    if len(early) and len(late):
        out["cv_p"] = float(mannwhitneyu(late, early, alternative="greater").pvalue)
    return out


def _rings(run: _Run) -> dict[str, Any]:
    from scipy.stats import mannwhitneyu

    rg = run.groups.get("rings", {})
    size = np.asarray(rg.get("n_boundary", []), dtype=int) + np.asarray(
        rg.get("n_inside", []), dtype=int
    )
    ratio = np.asarray(rg.get("ratio", []), dtype=float)
    out: dict[str, Any] = {
        "rings": int(len(size)),
        "ring_size_min": int(size.min()) if len(size) else 0,
        "ring_size_max": int(size.max()) if len(size) else 0,
        "ring_size_median": float(np.median(size)) if len(size) else math.nan,
    }
    off = np.asarray(rg.get("offsets", np.zeros(1)), dtype=int)
    per = [int(size[a:b].max()) for a, b in zip(off[:-1], off[1:]) if b > a]
    out["frames_with_rings"] = len(per)
    out["largest_per_frame_median"] = float(np.median(per)) if per else math.nan
    ok = np.isfinite(ratio) & (ratio > 0)
    out["ratio_median"] = float(np.median(ratio[ok])) if ok.any() else math.nan
    dev = np.abs(np.log(np.where(ok, ratio, 1.0)))
    # the smallest rings: the smallest size with >= 3 rings (the paper's is 7: 1 inside, 6 on
    # the boundary; a polydisperse amorphous layer may have none of 7)
    sizes, counts = np.unique(size[ok], return_counts=True)
    enough = sizes[counts >= 3]
    out["small_size"] = int(enough[0]) if len(enough) else 0
    small = ok & (size == out["small_size"])
    large = ok & (size > out["small_size"])
    out["n_small"], out["n_large"] = int(small.sum()), int(large.sum())
    out["dev_small"] = float(np.median(dev[small])) if small.any() else math.nan
    out["dev_large"] = float(np.median(dev[large])) if large.any() else math.nan
    out["dev_p"] = (
        float(mannwhitneyu(dev[small], dev[large], alternative="less").pvalue)
        if small.any() and large.any()
        else math.nan
    )
    rt = run.groups.get("ring_tracks", {})
    out["ring_track_frames"] = np.asarray(rt.get("lifetime_frames", []), dtype=int).tolist()
    out["ring_track_censored"] = np.asarray(rt.get("censored", []), dtype=bool).tolist()
    return out


class _Factor:
    """What one threshold's pass over the frames accumulates."""

    def __init__(self, factor: float) -> None:
        self.factor = factor
        self.tracker = OverlapTracker()
        self.new = self.new_high = self.rep0 = self.att0 = self.rep1 = self.att1 = 0
        self.chain_frames = 0
        self.prev_new_high: tuple[np.ndarray, np.ndarray] | None = None
        self.d_new: list[np.ndarray] = []
        self.d_ctrl: list[np.ndarray] = []
        self.pending: list[dict[str, Any]] = []
        self.done: list[tuple[bool, bool]] = []  # (decayed, opposite found)
        self.prev: dict[str, Any] | None = None


def _step_factor(fc: _Factor, run: _Run, k: int, i, j, keys, N, new) -> None:
    """Advance one threshold's pass by frame k."""
    n = len(run.ids)
    high = high_force_mask(N, fc.factor)
    sign = np.sign(N).astype(int)
    ch = force_chains(n, i, j, high, MIN_CHAIN)
    members = [run.ids[m] for m in ch.members]
    tid = fc.tracker.update(k, int(run.step[k]), float(run.time[k]), members)
    fc.chain_frames += int(ch.n > 0)
    nh = new & high
    fc.new += int(new.sum())
    fc.new_high += int(nh.sum())
    fc.rep0 += int((nh & (N > 0)).sum())
    fc.att0 += int((nh & (N < 0)).sum())
    if fc.prev_new_high is not None:  # the new high contacts of the previous frame, now
        pk, _ = fc.prev_new_high
        w, ok = _lookup(pk, keys)
        fc.rep1 += int((N[w[ok]] > 0).sum())
        fc.att1 += int((N[w[ok]] < 0).sum())
    fc.prev_new_high = (keys[nh], sign[nh])
    prev = fc.prev
    if prev is not None and prev["high_keys"].size:
        w, ok = _lookup(keys, prev["high_keys"])
        was_high = ok
        mid = 0.5 * (run.pos[k][i] + run.pos[k][j])
        pw, pok = _lookup(prev["high_keys"], keys)
        ref = mid[pw[pok]]  # previously high contacts that still exist
        d = nearest_distances(mid[~was_high], ref) / run.R
        newly = (high & ~was_high)[~was_high]
        fc.d_new.append(d[newly])
        fc.d_ctrl.append(d)
    # high forces at the places of chains that decayed: of the opposite sign, or the same
    alive, still = set(tid.tolist()), []
    for rec in fc.pending:
        if k == rec["frame"] + 1:  # decided now: did it decay (not merge, not live on)?
            w, ok = _lookup(rec["keys"], keys)
            frac = float(np.mean(ok & np.where(ok, high[w], False)))
            if rec["track"] in alive or frac > 0.5:
                continue
        inm = np.zeros(n, dtype=bool)
        inm[rec["rows"]] = True
        here = high & inm[i] & inm[j]
        rec["opposite"] = rec["opposite"] or bool(np.any(here & (sign == -rec["sign"])))
        rec["same"] = rec["same"] or bool(np.any(here & (sign == rec["sign"])))
        if k >= rec["frame"] + OPPOSITE_WINDOW:
            fc.done.append((rec["opposite"], rec["same"]))
        elif k < run.n - 1:  # a window cut by the end of the run is dropped
            still.append(rec)
    fc.pending = still
    for q, c in enumerate(ch.members):
        cont = ch.contacts[q]
        s = int(np.sign(np.sum(sign[cont]))) or int(np.sign(np.sum(N[cont])))
        fc.pending.append(
            {
                "frame": k,
                "rows": c,
                "sign": s,
                "track": int(tid[q]),
                "opposite": False,
                "same": False,
                "keys": keys[cont],
            }
        )
    fc.prev = {"high_keys": keys[high]}


def _finish_factor(fc: _Factor, run: _Run, rings: dict[str, Any]) -> dict[str, Any]:
    from scipy.stats import mannwhitneyu

    tab = fc.tracker.table(run.n - 1)
    lc = track_durations(tab["lifetime_frames"], run.interval)
    lr = track_durations(rings["ring_track_frames"], run.interval)
    life = compare_lifetimes(lr, rings["ring_track_censored"], lc, tab["censored"])
    d_new = np.concatenate(fc.d_new) if fc.d_new else np.zeros(0)
    d_ctrl = np.concatenate(fc.d_ctrl) if fc.d_ctrl else np.zeros(0)
    d_new, d_ctrl = d_new[np.isfinite(d_new)], d_ctrl[np.isfinite(d_ctrl)]
    opp = [o for o, _ in fc.done]
    same = [x for _, x in fc.done]
    return {
        "factor": fc.factor,
        "chain_frame_fraction": fc.chain_frames / run.n,
        "chain_tracks": int(len(lc)),
        "lifetimes": life,
        "new_contacts": fc.new,
        "new_high": fc.new_high,
        "new_high_repulsive": fc.rep0,
        "new_high_attractive": fc.att0,
        "next_frame_repulsive": fc.rep1,
        "next_frame_attractive": fc.att1,
        "n_new_high_distances": int(len(d_new)),
        "n_control_distances": int(len(d_ctrl)),
        "distance_new_median_R": float(np.median(d_new)) if len(d_new) else math.nan,
        "distance_control_median_R": float(np.median(d_ctrl)) if len(d_ctrl) else math.nan,
        "distance_p": float(mannwhitneyu(d_new, d_ctrl, alternative="greater").pvalue)
        if len(d_new) and len(d_ctrl)
        else math.nan,
        "chain_durations": lc.tolist(),
        "chain_censored": np.asarray(tab["censored"], dtype=bool).tolist(),
        "decayed_chains": len(opp),
        "decayed_opposite": int(sum(opp)),
        "decayed_same": int(sum(same)),
    }


def run_measures(
    h5: str | Path, run_dir: str | Path | None = None, factors: Sequence[float] = HIGH_FACTORS
) -> dict[str, Any]:
    """Every number the Fig. 3-9 claims need, from an analysed (and possibly refined) run.

    Parameters
    ----------
    h5 : path
        Analysis HDF5 of the run (:func:`sinternet.analyze.analyze_run`).
    run_dir : path, optional
        The run folder; its ``events/`` (``sinternet refine``) add the Fig. 7/8 measures.
    factors : sequence of float
        High-force thresholds in units of ``<|N_s|>``.

    Returns
    -------
    dict
        ``frames``, ``t_end``, ``interval``, ``integrator``, ``mass``, ``fig3``, ``fig4``,
        ``rings``, ``thresholds`` (one dict per factor, keyed ``"1"``, ``"1.5"``, ...) and
        ``refined`` (see :func:`refined_measures`; ``None`` without refined events); plain
        JSON-ready types.
    """
    run = _Run(Path(h5))
    summ = json.loads(run.attrs["summary_json"]) if "summary_json" in run.attrs else {}
    cv = np.full(run.n, math.nan)
    fcs = [_Factor(float(f)) for f in factors]
    prev_keys = None
    for k in range(run.n):
        i, j, keys, N = run.frame(k)
        cv[k] = coefficient_of_variation(N)
        new = (
            ~_lookup(keys, prev_keys)[1]
            if prev_keys is not None
            else np.zeros(len(keys), dtype=bool)
        )
        for fc in fcs:
            _step_factor(fc, run, k, i, j, keys, N, new)
        prev_keys = keys
    rings = _rings(run)
    out = {
        "version": MEASURES_VERSION,
        "h5": str(h5),
        "frames": run.n,
        "t_end": float(run.time[-1]),
        "interval": run.interval,
        "R": run.R,
        "integrator": summ.get("integrator", ""),
        "mass": summ.get("mass"),
        "fig3": _fig3(run),
        "fig4": _fig4(run, cv),
        "cv_series": cv.tolist(),
        "rings": {k: v for k, v in rings.items() if not k.startswith("ring_track")},
        "ring_durations": track_durations(rings["ring_track_frames"], run.interval).tolist(),
        "ring_censored": rings["ring_track_censored"],
        "thresholds": {f"{fc.factor:g}": _finish_factor(fc, run, rings) for fc in fcs},
    }
    out["refined"] = refined_measures(run_dir) if run_dir is not None else None
    return out


def _window_series(
    h5: Path, contacts: Sequence[Sequence[int]]
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Mean ``|N_s|`` of the given contacts (0 where absent) per dense frame of a window."""
    import h5py

    with h5py.File(h5, "r") as f:
        t = f["series/time"][()]
        off = f["contacts/offsets"][()]
        id1, id2, N = f["contacts/id1"][()], f["contacts/id2"][()], f["contacts/N_s"][()]
        tracks = {
            g: {k: f[f"{g}/{k}"][()] for k in f[g]}
            for g in ("chain_tracks", "ring_tracks")
            if g in f
        }
    base = int(max(id2.max() if len(id2) else 0, max(max(c) for c in contacts))) + 1
    want = np.array([min(c) * base + max(c) for c in contacts], dtype=np.int64)
    y, mean = np.zeros(len(t)), np.zeros(len(t))
    for k in range(len(t)):
        sl = slice(int(off[k]), int(off[k + 1]))
        keys = id1[sl].astype(np.int64) * base + id2[sl]
        w, ok = _lookup(want, keys)
        y[k] = float(np.sum(np.abs(N[sl][w[ok]]))) / len(want)
        mean[k] = float(np.mean(np.abs(N[sl]))) if sl.stop > sl.start else math.nan
    tracks["mean_abs_N"] = float(np.nanmedian(mean)) if len(t) else math.nan
    return t, y, tracks


def decay_time(t: np.ndarray, y: np.ndarray, lo: float = 0.1, hi: float = 0.9) -> float:
    """Time of the fall from ``floor + hi A`` to ``floor + lo A`` after the peak of ``y``.

    ``A = peak - floor`` with ``floor`` the smallest value after the peak (NaN when the series
    does not fall after its peak).
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    k = int(np.argmax(y))
    if k == len(y) - 1:
        return math.nan
    # the series after the peak, mirrored in time, rises from its floor to the peak
    return rise_decay_times(-t[k:][::-1], y[k:][::-1], lo, hi)["rise"]


def refined_measures(run_dir: str | Path) -> dict[str, Any] | None:
    """Rise/decay of the refined events and lifetimes inside the dense windows.

    Parameters
    ----------
    run_dir : path
        A run folder refined by ``sinternet refine`` (``events/index.json``).

    Returns
    -------
    dict or None
        ``new_high`` (per event: ``name``, ``rise``, ``decay``, ``decay_censored``,
        ``interval``, ``amplitude_rel``: the rise over the window's median ``<|N_s|>``), ``chain_decay`` (per event: ``name``, ``fall``, ``interval``,
        ``fall_intervals``) and ``lifetimes`` (rings against chains born inside the windows,
        :func:`~sinternet.network.events.compare_lifetimes`); None without refined events.
    """
    index = Path(run_dir) / "events" / "index.json"
    if not index.is_file():
        return None
    events = json.loads(index.read_text()).get("events", [])
    out: dict[str, Any] = {"new_high": [], "chain_decay": []}
    life = {"ring": ([], []), "chain": ([], [])}
    for ev in events:
        h5 = Path(run_dir) / "events" / ev["name"] / "network.h5"  # the folder may have moved
        if not h5.is_file() or not ev.get("contacts"):
            continue
        t, y, tracks = _window_series(h5, ev["contacts"])
        dt = float(np.median(np.diff(t))) if len(t) > 1 else math.nan
        if ev["kind"] == "new_high":
            r = rise_decay_times(t, y)
            r["amplitude_rel"] = r["amplitude"] / tracks["mean_abs_N"]
            out["new_high"].append({"name": ev["name"], "interval": dt, **r})
        else:
            fall = decay_time(t, y)
            out["chain_decay"].append(
                {
                    "name": ev["name"],
                    "interval": dt,
                    "fall": fall,
                    "fall_intervals": fall / dt if dt > 0 else math.nan,
                }
            )
        for kind, g in (("ring", "ring_tracks"), ("chain", "chain_tracks")):
            tab = tracks.get(g) or {}
            if not len(tab.get("first_frame", [])):
                continue
            born = np.asarray(tab["first_frame"]) > 0  # born inside the window
            life[kind][0].extend(track_durations(tab["lifetime_frames"][born], dt).tolist())
            life[kind][1].extend(np.asarray(tab["censored"][born], dtype=bool).tolist())
    out["lifetimes"] = compare_lifetimes(
        np.array(life["ring"][0]),
        np.array(life["ring"][1]),
        np.array(life["chain"][0]),
        np.array(life["chain"][1]),
    )
    return out
