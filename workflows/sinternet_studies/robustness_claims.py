"""The claims of one analysed run, for the robustness study (:mod:`sinternet_studies.robustness`).

:func:`claim_rows` is a thin adapter of :func:`sinternet_studies.claims.evaluate_claims`: the
rows one run can decide, each with the number its verdict compares with a threshold;
:func:`force_measures` and :func:`force_row` add the size of the force network.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sinternet_studies import claims as claims_mod
from sinternet_studies.common import fmt

HOLDS, FAILS, NOT_TESTED = claims_mod.HOLDS, claims_mod.FAILS, claims_mod.NOT_TESTED


def force_measures(h5: str | Path, times: Sequence[float], gamma: float) -> dict[str, float]:
    """The size of the force network at given times, in units of the sintering force.

    Parameters
    ----------
    h5 : path
        An analysis file of :func:`sinternet.analyze.analyze_run`.
    times : sequence of float
        Times in s; each is read from the analysed frame nearest to it (NaN when that frame is
        further from it than half the frame interval, e.g. after the end of the run).
    gamma : float
        Surface energy (J/m^2) of the run: F_s = 9/8 pi R_p gamma per contact.

    Returns
    -------
    dict
        ``mean_absN_Fs@T`` (<|N_s|/F_s> over the contacts), ``max_absN_Fs@T`` and
        ``frac_attractive@T`` (N_s < 0) for each time T (formatted with ``%g``).
    """
    from sinternet import store

    t = np.asarray(store.read_series(h5)["time"], dtype=float)
    half = 0.5 * float(np.median(np.diff(t))) if len(t) > 1 else math.inf
    out: dict[str, float] = {}
    for T in times:
        k = int(np.argmin(np.abs(t - T)))
        vals = (math.nan, math.nan, math.nan)
        if abs(t[k] - T) <= half * (1 + 1e-9):
            fr = store.read_frame(h5, k)
            row = {int(v): q for q, v in enumerate(np.asarray(fr["ids"]))}
            c, rad = fr["contacts"], np.asarray(fr["radius"], dtype=float)
            ri = rad[[row[int(v)] for v in c["id1"]]]
            rj = rad[[row[int(v)] for v in c["id2"]]]
            f_s = 9.0 / 8.0 * math.pi * gamma * 2 * ri * rj / (ri + rj)
            n = np.asarray(c["N_s"], dtype=float)
            if len(n):
                vals = (
                    float(np.mean(np.abs(n) / f_s)),
                    float(np.max(np.abs(n) / f_s)),
                    float(np.mean(n < 0)),
                )
        for name, v in zip(("mean_absN_Fs", "max_absN_Fs", "frac_attractive"), vals):
            out[f"{name}@{T:g}"] = v
    return out


# ------------------------------------------------------------- the claims of one run


def _div(a: Any, b: Any) -> float:
    try:
        a, b = float(a), float(b)
    except (TypeError, ValueError):
        return math.nan
    return a / b if (math.isfinite(a) and math.isfinite(b) and b > 0) else math.nan


def _get(m: Mapping[str, Any], *path: str) -> float:
    for p in path:
        if not isinstance(m, Mapping) or p not in m:
            return math.nan
        m = m[p]
    try:
        return float(m)
    except (TypeError, ValueError):
        return math.nan


def _share(t: Mapping[str, Any], a: str, b: str) -> float:
    """t[a] / (t[a] + t[b])."""
    return _div(_get(t, a), _get(t, a) + _get(t, b))


#: Rows of the claims table not stated per run here: the 50-particle benchmarks (Fig. 1, 2 and
#: the threshold match) and those of the refined windows (``sinternet refine``: Fig. 6 dense,
#: 7 and 8), which the study does not run.
EXCLUDED = ("fig1", "fig2", "threshold", "fig6dense", "fig7", "fig8")


def _measure(key: str, m: Mapping[str, Any]) -> tuple[str, float, float, bool]:
    """The number a claim row's verdict compares with its threshold: (what, threshold, value,
    log scale); NaN for rows without one."""
    from sinternet_studies import claim_rows as cr

    base, _, f = key.partition("@")
    t = (m.get("thresholds") or {}).get(f, {}) if f else {}
    f4, rg = m.get("fig4") or {}, m.get("rings") or {}
    t1 = (m.get("thresholds") or {}).get("1", {})
    table: dict[str, tuple[str, float, Callable[[], float], bool]] = {
        "fig3": (
            "Mann-Whitney p (kept pores larger)",
            cr.ALPHA,
            lambda: _get(m, "fig3", "p"),
            True,
        ),
        "fig4": (
            "attractive fraction near 5000 s minus near 25000 s",
            cr.SHIFT_DROP,
            lambda: _get(f4, "frac_attractive_5000") - _get(f4, "frac_attractive_25000"),
            False,
        ),
        "fig4cv": (
            "CV of |N_s| late / early",
            cr.CV_RATIO,
            lambda: _div(f4.get("cv_late"), f4.get("cv_early")),
            False,
        ),
        "fig5": (
            "median of a frame's largest ring (particles)",
            cr.LARGEST_RING[0],
            lambda: _get(rg, "largest_per_frame_median"),
            False,
        ),
        "fig6": ("median F_in/F_on", 1.0, lambda: _get(rg, "ratio_median"), False),
        "fig6small": (
            "Mann-Whitney p (smallest rings closer to 1)",
            cr.ALPHA,
            lambda: _get(rg, "dev_p"),
            True,
        ),
        "fig6life": (
            "log-rank p (rings outlive chains)",
            cr.ALPHA,
            lambda: _get(t, "lifetimes", "p"),
            True,
        ),
        "fig7far": (
            "Mann-Whitney p (new high forces farther)",
            cr.ALPHA,
            lambda: _get(t, "distance_p"),
            True,
        ),
        "fig8opp": (
            "fraction of decayed chains with an opposite-sign high force",
            cr.MOST,
            lambda: _div(t.get("decayed_opposite"), t.get("decayed_chains")),
            False,
        ),
        "fig9": (
            "fraction of the new contacts with a high force",
            cr.NEW_HIGH,
            lambda: _div(t.get("new_high"), t.get("new_contacts")),
            False,
        ),
        "fig9split": (
            "repulsive share of the new high forces",
            cr.REPULSIVE_MAJORITY,
            lambda: _share(t, "new_high_repulsive", "new_high_attractive"),
            False,
        ),
        "fig9age": (
            "change of the repulsive share one frame later",
            cr.AGE_SHIFT,
            lambda: abs(
                _share(t1, "next_frame_repulsive", "next_frame_attractive")
                - _share(t1, "new_high_repulsive", "new_high_attractive")
            ),
            False,
        ),
    }
    if base not in table:
        return "-", math.nan, math.nan, False
    name, thr, fn, log = table[base]
    return name, float(thr), fn(), log


def claim_rows(measures: Mapping[str, Any], integrator: str) -> list[dict[str, Any]]:
    """The claims of Fig. 3-9 for one analysed run: verdict and the measure behind it.

    A thin adapter of :func:`sinternet_studies.claims.evaluate_claims`: every row that one
    500-particle run can decide (not :data:`EXCLUDED`) for this run alone, with the number
    its verdict compares with a threshold (:func:`_measure`).

    Parameters
    ----------
    measures : mapping
        :func:`sinternet_studies.claim_measures.run_measures` of the run.
    integrator : str
        ``explicit`` or ``overdamped``.

    Returns
    -------
    list of dict
        ``key``, ``claim``, ``figure``, ``measured`` (the measure and the criterion),
        ``measure_name``, ``threshold``, ``measure`` (float, NaN when undefined), ``log``,
        ``value`` (text), ``verdict`` (text) and ``class`` (:data:`HOLDS`, :data:`FAILS` or
        :data:`NOT_TESTED`).
    """
    out = []
    for row in claims_mod.evaluate_claims(**{integrator: measures}):
        if row["key"].partition("@")[0] in EXCLUDED:
            continue
        verdict = row[f"{integrator}_verdict"]
        name, thr, value, log = _measure(row["key"], measures)
        out.append(
            {
                "key": row["key"],
                "claim": row["claim"],
                "figure": row["figure"],
                "measured": f"{row['measured']} (holds: {row['criterion']})",
                "measure_name": name,
                "threshold": thr,
                "measure": value,
                "log": log,
                "value": row[f"{integrator}_value"],
                "verdict": verdict,
                "class": claims_mod.verdict_class(verdict),
            }
        )
    return out


def force_row(force: Mapping[str, float], t: float) -> dict[str, Any]:
    """The force-network premise of Fig. 2 and 4-9 as a claim row: <|N_s|>/F_s at time t.

    Holds when <|N_s|>/F_s >= :data:`sinternet_studies.claims.FORCE_FLOOR` (below it the
    contacts are balanced to solver noise: no force network).
    """
    m = float(force.get(f"mean_absN_Fs@{t:g}", math.nan))
    floor = claims_mod.FORCE_FLOOR
    if not math.isfinite(m):
        cls, verdict = NOT_TESTED, f"{NOT_TESTED}: no frame at {t:g} s"
    else:
        cls = HOLDS if m >= floor else FAILS
        verdict = cls
    return {
        "key": f"force@{t:g}",
        "claim": f"A force network exists at t = {t:g} s",
        "figure": "Fig. 2, 4-9",
        "measured": f"<|N_s|>/F_s over the contacts at the frame "
        f"nearest {t:g} s (holds: >= {floor:g})",
        "measure_name": f"<|N_s|>/F_s at {t:g} s",
        "threshold": floor,
        "measure": m,
        "log": True,
        "value": f"<|N_s|>/F_s = {fmt(m)}, max "
        f"{fmt(force.get(f'max_absN_Fs@{t:g}'))}, attractive "
        f"{fmt(force.get(f'frac_attractive@{t:g}'))}",
        "verdict": verdict,
        "class": cls,
    }
