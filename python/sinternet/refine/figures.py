"""Fig. 7 and Fig. 8 of the refined events: the numbers, and the figures through :mod:`sinternet.plots`."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sinternet.errors import UserError
from sinternet.refine.common import EVENTS_DIR, FIGURE_OF, INDEX_NAME, find_analysis, json_ready
from sinternet.refine.events import CoarseAnalysis, Event, sorted_lookup


def _dense_series(h5: Path, ev: Event) -> dict[str, np.ndarray]:
    """Per dense (or coarse) frame of ``h5``: time, the event contacts' forces, thresholds."""
    with CoarseAnalysis(h5) as a:
        keys = np.array([x * a.base + y for x, y in ev.contacts], dtype=np.int64)
        n = a.n
        absn = np.full((n, len(keys)), np.nan)
        sign = np.zeros((n, len(keys)))
        high = np.zeros((n, len(keys)), dtype=bool)
        for k in range(n):
            c = a.contacts(k, ("id1", "id2", "N_s", "N_norm", "high"))
            where, present = sorted_lookup(keys, c["key"])
            absn[k, present] = np.abs(c["N_s"][where[present]])
            sign[k, present] = np.sign(c["N_s"][where[present]])
            high[k, present] = c["high"][where[present]]
        return {
            "time": a.time.copy(),
            "step": a.step.copy(),
            "mean_abs": a.mean_abs.copy(),
            "high_factor": a.high_factor,
            "abs_N": absn,
            "sign": sign,
            "high": high,
        }


def _bracket(
    times: np.ndarray, state: np.ndarray, lo: int, hi: int, frm: bool, last: bool
) -> tuple[float, float]:
    """Dense times ``(t_k-1, t_k)`` of a change of ``state`` from ``frm`` to ``not frm`` with
    ``lo < k <= hi``: the last such change (``last``) or the first one; NaN without one."""
    found = [
        k
        for k in range(max(lo, 0) + 1, min(hi, len(state) - 1) + 1)
        if state[k - 1] == frm and state[k] != frm
    ]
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


def event_figures(
    run_dir: str | os.PathLike,
    events: Sequence[dict[str, Any]] | None = None,
    folder: str | os.PathLike | None = None,
    panels: int = 5,
    zoom: float = 6.0,
    analysis: str | os.PathLike | None = None,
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
    from sinternet import plots

    run_dir = Path(run_dir)
    if events is None:
        index = run_dir / EVENTS_DIR / INDEX_NAME
        if not index.is_file():
            raise UserError(
                f"no refined events in {run_dir} ({index}): run 'sinternet refine {run_dir}' first"
            )
        events = json.loads(index.read_text())["events"]
    out = Path(folder) if folder is not None else run_dir / EVENTS_DIR
    out.mkdir(parents=True, exist_ok=True)
    coarse_h5 = None
    figs: dict[str, str] = {}
    numbers: dict[str, dict[str, Any]] = {}
    for rec in events:
        ev = Event.from_dict(rec)
        if coarse_h5 is None:
            coarse_h5 = find_analysis(
                run_dir, analysis if analysis is not None else rec.get("analysis")
            )
        view = event_view(ev, Path(rec["h5"]), coarse_h5, panels)
        if "agreement" in rec:
            view.numbers["agreement"] = {k: rec["agreement"].get(k) for k in ("dx_R", "dN", "dt")}
        fig = plots.event_figure(view, zoom=zoom)
        path = plots.save(fig, out / f"{FIGURE_OF[ev.kind]}_{ev.name}.png")
        figs[ev.name] = str(path)
        numbers[ev.name] = json_ready(view.numbers)
    return {"figures": figs, "events": numbers}


@dataclass
class EventView:
    """What the figure of one refined event shows (drawn by :func:`sinternet.plots.event_figure`).

    Attributes
    ----------
    event : Event
        The event.
    dense_h5 : Path
        The analysis of the dense re-run (its frames are the panels).
    panels : list of int
        Dense frames drawn as force-network panels.
    time, value, threshold : numpy.ndarray
        Per dense frame: time, the plotted force (|N_s| of the contact, or the chain's mean
        |N_s|) and the high-force threshold.
    coarse_time, coarse_value, coarse_threshold : numpy.ndarray
        The same at the coarse frames of the window.
    high_factor : float
        The threshold's factor.
    bracket : tuple of float
        Dense times between which the event happens (NaN: not resolved).
    ylabel : str
        Label of the force axis.
    numbers : dict
        The numbers of :func:`event_figures` (``events``).
    """

    event: Event
    dense_h5: Path
    panels: list[int]
    time: np.ndarray
    value: np.ndarray
    threshold: np.ndarray
    coarse_time: np.ndarray
    coarse_value: np.ndarray
    coarse_threshold: np.ndarray
    high_factor: float
    bracket: tuple[float, float]
    ylabel: str
    numbers: dict[str, Any]


def event_view(ev: Event, dense_h5: Path, coarse_h5: Path, panels: int = 5) -> EventView:
    """The numbers and curves of one event's figure, from its dense and the coarse analysis."""
    dense = _dense_series(dense_h5, ev)
    coarse = _dense_series(coarse_h5, ev)
    cw = slice(ev.window_frames[0], ev.window_frames[1] + 1)
    t = dense["time"]
    hf = dense["high_factor"]
    thr = hf * dense["mean_abs"]
    num: dict[str, Any] = {
        "kind": ev.kind,
        "rank": ev.rank,
        "figure": FIGURE_OF[ev.kind],
        "window": [float(t[0]), float(t[-1])],
        "coarse_time": ev.time,
        "dense_frames": int(len(t)),
        "coarse_interval": float(np.median(np.diff(coarse["time"][cw]))),
        "dense_interval": float(np.median(np.diff(t))),
        "contacts": [list(c) for c in ev.contacts],
    }
    k_event = int(np.argmin(np.abs(t - ev.time)))
    if ev.kind == "new_high":
        y = dense["abs_N"][:, 0]
        yc = coarse["abs_N"][cw, 0]
        state = dense["high"][:, 0]
        # the crossing the coarse frames saw: between the frame before and the event frame
        b = _bracket(t, state, 0, k_event, False, last=True)
        kb = int(np.searchsorted(t, b[1])) if np.isfinite(b[1]) else int(np.argmax(state))
        num.update(
            {
                "bracket": list(b),
                "abs_N_before": float(y[kb - 1]) if kb >= 1 else math.nan,
                "abs_N_after": float(y[kb]),
                "abs_N_max": float(np.nanmax(y)),
                "threshold_after": float(thr[kb]),
                "new_contact": bool(ev.details.get("new_contact")),
            }
        )
        key_frames = [kb - 1, kb, kb + 2, len(t) - 1]
        ylabel = f"|N_s| of contact {ev.contacts[0][0]}-{ev.contacts[0][1]} (N)"
    else:
        y = np.nanmean(dense["abs_N"], axis=1)
        yc = np.nanmean(coarse["abs_N"][cw], axis=1)
        frac = dense["high"].mean(axis=1)
        state = frac > float(ev.details.get("decay_fraction", 0.5))
        # the decay the coarse frames saw: after the chain's last coarse frame
        b = _bracket(t, state, k_event, len(t) - 1, True, last=False)
        kb = int(np.searchsorted(t, b[1])) if np.isfinite(b[1]) else len(t) - 1
        s_end, s_ev = dense["sign"][-1], dense["sign"][k_event]
        ok = (s_end != 0) & (s_ev != 0)
        num.update(
            {
                "bracket": list(b),
                "mean_abs_N_start": float(y[0]),
                "mean_abs_N_event": float(y[k_event]),
                "mean_abs_N_end": float(y[-1]),
                "still_high_end": float(frac[-1]),
                "sign_flipped_end": float(np.mean(s_end[ok] != s_ev[ok])) if ok.any() else math.nan,
                "size": int(ev.details.get("size", len(ev.particles))),
            }
        )
        key_frames = [0, k_event, kb - 1, kb, len(t) - 1]
        ylabel = f"mean |N_s| of the chain's {len(ev.contacts)} contacts (N)"
    picks = _panel_frames(len(t), key_frames, panels)
    num["panel_times"] = [float(t[k]) for k in picks]
    return EventView(
        ev,
        dense_h5,
        picks,
        t,
        y,
        thr,
        coarse["time"][cw],
        yc,
        hf * coarse["mean_abs"][cw],
        hf,
        (float(b[0]), float(b[1])),
        ylabel,
        num,
    )
