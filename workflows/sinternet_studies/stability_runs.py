"""The runs of study ``stability``: explicit DEM over a (dt, m) grid, the methods without a
mass to scale, and the overdamped reference they are classified against.

:mod:`sinternet_studies.stability` is the study (it runs each case with these and writes the
report); :mod:`sinternet_studies.stability_report` draws the figures and writes the section.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from sinternet import physics
from sinternet_studies.common import (
    AMIN,
    DENSITY,
    INERTIA_TOL,
    SimResult,
    Snapshot,
    frame_errors,
    simulate,
)

#: The overdamped reference of the map: tolerance, step control (full, fast) and hfloor; its
#: check halves the step control.  hfloor is set here rather than left to the fix's default so
#: that the reference resolves contact events whatever that default is.
REFERENCE_TOL = 1e-10
REFERENCE_ADAPTIVE = {False: 1e-3, True: 2e-3}
REFERENCE_HFLOOR = 1e-3
#: The overdamped runs of the strips: CG tolerance, and the step controls of the adaptive ones.
OD_TOL = 1e-8
OD_ADAPTIVE = {False: (0.1, 0.03, 0.01), True: (0.1, 0.03)}
#: The series of the strips under the map, top to bottom.  The adaptive runs are made twice:
#: with the driver's hfloor (``sinternet run`` / ``in.sinter``, read from
#: :class:`sinternet.config.RunConfig`) and with a coarse hfloor (COARSE_HFLOOR) that
#: under-resolves new necks.
STRIPS = (
    "explicit, real mass",
    "overdamped, fixed dt",
    "overdamped, adaptive",
    "overdamped, adaptive, coarse hfloor",
)
COARSE_HFLOOR = 1e-2
#: The overdamped fix's error for a fixed step that cannot be accurate.
REFUSAL = "cannot be accurate"


def classify(
    res: SimResult, ref: Snapshot, x0: np.ndarray, radius: float, tol: float = INERTIA_TOL
) -> tuple[str, float]:
    """``("unstable"|"refused"|"inertia"|"stable", error)`` of a run against the reference.

    Unstable: the run did not finish (:class:`SimResult` status not ok); refused: the
    overdamped fix stopped before its first step because the fixed step cannot be accurate
    (its error names the safe step and the keyword ``adaptive``: no wrong answer, no blow-up);
    inertia(-dominated): the RMS position error over the RMS displacement of the reference
    exceeds ``tol``.  The same rule classifies explicit and overdamped runs.
    """
    if not res.ok:
        refused = res.status == "error" and REFUSAL in (res.message or "")
        return ("refused" if refused else "unstable"), float("nan")
    err = frame_errors(res.snapshots[-1], ref, x0, radius)["pos_rms_rel"]
    return ("inertia" if err > tol else "stable"), err


def real_mass(radius: float, density: float = DENSITY) -> float:
    """Mass (kg) of a copper sphere of ``radius``: the paper's particle, no mass scaling."""
    return 4.0 / 3.0 * math.pi * radius**3 * density


def _row(
    name: str,
    integrator: str,
    series: str,
    dt: float,
    mass: float,
    res: SimResult,
    ref: Snapshot,
    x: np.ndarray,
    R: float,
    **kw: Any,
) -> dict[str, Any]:
    cls, err = classify(res, ref, x, R)
    e = frame_errors(res.snapshots[-1], ref, x, R) if res.ok else {}
    return {
        "case": name,
        "integrator": integrator,
        "series": series,
        "dt": dt,
        "mass": mass,
        "class": cls,
        "error": err,
        "contacts_differ": e.get("contacts_differ", math.nan),
        "status": res.status,
        "message": res.message,
        "wall": res.wall,
        "steps": res.steps,
        **kw,
    }


def _reference(name: str, x: np.ndarray, r: np.ndarray, T: float, a_ref: float):
    """The overdamped reference of a case and its check (half the step control), tracked at
    1 %, 10 % and 100 % of T."""
    t_track = [T * f for f in (0.01, 0.1, 1.0)]
    ref, check = (
        simulate(
            x,
            r,
            mass=1.0,
            dt=1e-3,
            times=t_track,
            integrator="overdamped",
            od={"tol": REFERENCE_TOL, "adaptive": a, "hfloor": REFERENCE_HFLOOR},
            amin=AMIN,
            checks=1,
        )
        for a in (a_ref, a_ref / 2)
    )
    if not (ref.ok and check.ok):
        raise RuntimeError(f"{name}: reference failed: {ref.message or check.message}")
    return ref, check


def _explicit_rows(
    name: str,
    x: np.ndarray,
    r: np.ndarray,
    R: float,
    T: float,
    dts: Sequence[float],
    masses: np.ndarray,
    m_real: float,
    ref_T: Snapshot,
    necks: tuple[float, float, float, float],
) -> list[dict[str, Any]]:
    """The explicit runs of a case: the (dt, mass) grid, then the real mass at every dt."""
    c0, z0, cT, zT = necks
    rows = []
    for dt in dts:
        for mass in masses:
            res = simulate(x, r, mass=float(mass), dt=dt, times=[T], amin=AMIN, checks=10)
            rows.append(
                _row(
                    name,
                    "explicit",
                    "explicit, scaled mass",
                    dt,
                    float(mass),
                    res,
                    ref_T,
                    x,
                    R,
                    bound_dt_t0=physics.explicit_stable_dt(float(mass), c0, z0),
                    bound_dt_tend=physics.explicit_stable_dt(float(mass), cT, zT),
                )
            )
    for dt in dts:
        res = simulate(x, r, mass=m_real, dt=dt, times=[T], amin=AMIN, checks=10)
        rows.append(
            _row(
                name,
                "explicit",
                "explicit, real mass",
                dt,
                m_real,
                res,
                ref_T,
                x,
                R,
                bound_dt_t0=physics.explicit_stable_dt(m_real, c0, z0),
                bound_dt_tend=physics.explicit_stable_dt(m_real, cT, zT),
            )
        )
    return rows


def _overdamped_rows(
    name: str,
    x: np.ndarray,
    r: np.ndarray,
    R: float,
    T: float,
    dts: Sequence[float],
    fast: bool,
    ref_T: Snapshot,
) -> list[dict[str, Any]]:
    """The overdamped runs of a case: fixed steps at every dt, then adaptive steps with the
    driver's hfloor and with the coarse one."""
    from sinternet.config import RunConfig

    rows = []
    for dt in dts:
        res = simulate(
            x,
            r,
            mass=1.0,
            dt=dt,
            times=[T],
            integrator="overdamped",
            od={"tol": OD_TOL},
            amin=AMIN,
            checks=1,
        )
        rows.append(
            _row(
                name,
                "overdamped",
                "overdamped, fixed dt",
                dt,
                math.nan,
                res,
                ref_T,
                x,
                R,
                tol=OD_TOL,
                adaptive=0.0,
            )
        )
    for series, hfloor in (
        ("overdamped, adaptive", RunConfig().od_hfloor),
        ("overdamped, adaptive, coarse hfloor", COARSE_HFLOOR),
    ):
        for A in OD_ADAPTIVE[fast]:
            od = {"tol": OD_TOL, "adaptive": A}
            if math.isfinite(hfloor):
                od["hfloor"] = hfloor
            res = simulate(
                x,
                r,
                mass=1.0,
                dt=1e-3,
                times=[T],
                integrator="overdamped",
                od=od,
                amin=AMIN,
                checks=1,
            )
            # an adaptive run has no one step: it is drawn and tabulated at its mean step
            mean_dt = T / res.steps if res.ok and res.steps else math.nan
            rows.append(
                _row(
                    name,
                    "overdamped",
                    series,
                    mean_dt,
                    math.nan,
                    res,
                    ref_T,
                    x,
                    R,
                    tol=OD_TOL,
                    adaptive=A,
                    hfloor=hfloor,
                )
            )
    return rows


def method_of(row: Mapping[str, Any]) -> str:
    """The method a grid row belongs to: one explicit method per mass, the overdamped
    integrator at fixed steps, and one adaptive method per step control."""
    if row["series"] == "explicit, scaled mass":
        return f"explicit, m = {float(row['mass']):.3g} kg"
    if row["series"] == "explicit, real mass":
        return f"explicit, real mass m = {float(row['mass']):.3g} kg"
    if row["series"] == "overdamped, adaptive":
        return f"overdamped, adaptive {float(row['adaptive']):g}, hfloor {float(row['hfloor']):g}"
    if row["series"] == "overdamped, adaptive, coarse hfloor":
        return f"overdamped, adaptive {float(row['adaptive']):g}, hfloor {float(row['hfloor']):g} (coarse)"
    return "overdamped, fixed dt"


def largest_dts(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Largest stable and largest accurate dt of each method of a stability grid.

    Parameters
    ----------
    rows : sequence of mapping
        Grid rows with ``series``, ``integrator``, ``dt``, ``mass``, ``adaptive`` and ``class``
        (``stable`` | ``inertia`` | ``unstable``); rows without a finite dt (an adaptive run
        that failed) are left out.

    Returns
    -------
    list of dict
        Per method (:func:`method_of`, first-seen order): ``method``, ``integrator``,
        ``series``, ``mass``, ``adaptive``, ``dts`` (the dt of its runs: the grid's, or the mean
        step of an adaptive run), ``largest_stable`` (the largest dt such that the runs at that
        dt and at every smaller one are not unstable; NaN when the smallest is), and
        ``largest_accurate`` (the same for class ``stable``: error within the inertia
        tolerance); ``stable_at`` and ``accurate_at`` list every dt at which it is (monotone in
        dt or not); ``bound_dt_tend`` is the predicted bound with the necks at T (explicit).
    """
    methods: dict[str, dict[str, Any]] = {}
    runs: dict[str, list[tuple[float, str]]] = {}
    for q in rows:
        dt = float(q["dt"])
        if not math.isfinite(dt):
            continue
        key = method_of(q)
        methods.setdefault(
            key,
            {
                "method": key,
                "integrator": q["integrator"],
                "series": q["series"],
                "mass": q.get("mass", math.nan),
                "adaptive": q.get("adaptive", math.nan),
                "bound_dt_tend": q.get("bound_dt_tend", math.nan),
            },
        )
        runs.setdefault(key, []).append((dt, str(q["class"])))

    def largest(seq: Sequence[tuple[float, str]], ok: Callable[[str], bool]) -> float:
        best = math.nan
        for dt, cls in seq:
            if not ok(cls):
                break
            best = dt
        return best

    out = []
    for key, d in methods.items():
        seq = sorted(runs[key])
        out.append(
            {
                **d,
                "dts": [t for t, _ in seq],
                "largest_stable": largest(seq, lambda c: c not in ("unstable", "refused")),
                "largest_accurate": largest(seq, lambda c: c == "stable"),
                "stable_at": [t for t, c in seq if c not in ("unstable", "refused")],
                "accurate_at": [t for t, c in seq if c == "stable"],
            }
        )
    return out
