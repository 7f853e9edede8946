"""The robustness study over the seeds (:mod:`sinternet_studies.robustness`): per claim, neck
state and integrator, in how many seeds the claim holds, the spread of its measure, and whether
the verdict depends on the necks or only on the seed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from sinternet_studies.claims import FAILS, HOLDS, NOT_TESTED

if TYPE_CHECKING:
    from sinternet_studies.robustness import Settings

#: The integrators, in the order of the table's columns.
INTEGRATORS = ("explicit", "overdamped")


def spread(values: Sequence[float]) -> dict[str, float]:
    """Median, quartiles and range of the finite values (NaN when there is none).

    Returns
    -------
    dict
        ``n_finite``, ``median``, ``q25``, ``q75``, ``min``, ``max``.
    """
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if not len(v):
        return {"n_finite": 0, **{k: math.nan for k in ("median", "q25", "q75", "min", "max")}}
    q25, med, q75 = np.percentile(v, [25, 50, 75])
    return {
        "n_finite": int(len(v)),
        "median": float(med),
        "q25": float(q25),
        "q75": float(q75),
        "min": float(v.min()),
        "max": float(v.max()),
    }


def aggregate(records: Sequence[Mapping[str, Any]], st: Settings) -> list[dict[str, Any]]:
    """Per claim, neck state and integrator: in how many seeds the claim holds, and the spread.

    Parameters
    ----------
    records : sequence of dict
        The per-seed records of :func:`run_case`.
    st : Settings
        The study's settings (which seeds belong to which integrator, the neck states).

    Returns
    -------
    list of dict
        ``key``, ``claim``, ``figure``, ``measure_name``, ``threshold``, ``necks``,
        ``integrator``, ``n`` (seeds run), ``holds``, ``fails``, ``not_tested`` (counts,
        failed runs count as not tested), ``seeds_holding``, ``verdict`` ("holds in k of n
        seeds") and the :func:`spread` of the measure.
    """
    keys: dict[str, Mapping[str, Any]] = {}
    for r in records:
        for c in r.get("claims", []):
            keys.setdefault(c["key"], c)
    rows = []
    for key, proto in keys.items():
        for necks in st.necks:
            for integ in INTEGRATORS:
                sel = [
                    r
                    for r in records
                    if r["necks"] == necks.name
                    and r["integrator"] == integ
                    and r["seed"] in st.seeds.get(integ, ())
                ]
                if not sel:
                    continue
                got = [
                    (r["seed"], next((c for c in r.get("claims", []) if c["key"] == key), None))
                    for r in sel
                ]
                cls = [c["class"] if c else NOT_TESTED for _, c in got]
                k = cls.count(HOLDS)
                rows.append(
                    {
                        "key": key,
                        "claim": proto["claim"],
                        "figure": proto["figure"],
                        "measure_name": proto["measure_name"],
                        "threshold": proto["threshold"],
                        "necks": necks.name,
                        "integrator": integ,
                        "n": len(sel),
                        "holds": k,
                        "fails": cls.count(FAILS),
                        "not_tested": cls.count(NOT_TESTED),
                        "seeds_holding": [s for (s, _), q in zip(got, cls) if q == HOLDS],
                        "verdict": f"holds in {k} of {len(sel)} seeds",
                        **spread([c["measure"] for _, c in got if c]),
                    }
                )
    return rows


def across_necks(rows: Sequence[Mapping[str, Any]]) -> dict[tuple[str, str], str]:
    """Whether each claim's verdict depends on the neck state or only on the seed.

    Returns
    -------
    dict
        (claim key, integrator) -> ``"holds in every seed and neck state"``, ``"not tested in
        any seed"``, ``"holds in no seed"``, ``"depends on the necks: holds with <names>
        only"`` (each neck state unanimous, but not the same), or ``"depends on the seed"``
        (some neck state split).
    """
    out: dict[tuple[str, str], str] = {}
    groups: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["key"], r["integrator"]), []).append(r)
    for g, rs in groups.items():
        if all(r["holds"] == r["n"] for r in rs):
            out[g] = "holds in every seed and neck state"
        elif all(r["not_tested"] == r["n"] for r in rs):
            out[g] = "not tested in any seed"
        elif all(r["holds"] == 0 for r in rs):
            out[g] = "holds in no seed"
        elif all(r["holds"] in (0, r["n"]) for r in rs):
            out[g] = (
                "depends on the necks: holds with "
                + ", ".join(r["necks"] for r in rs if r["holds"] == r["n"])
                + " only"
            )
        else:
            out[g] = "depends on the seed"
    return out
