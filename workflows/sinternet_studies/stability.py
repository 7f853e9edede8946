"""Study ``stability``: stable / unstable / inertia-dominated map of explicit DEM over (dt, m).

Each grid point is one explicit run classified against the overdamped reference; the map is
drawn with the predicted bound ``dt = 2 m / (z c)`` for the necks at t = 0 and at the end.
Under it, on the same dt axis, one strip per method without a mass to scale: explicit DEM with
the real copper mass (the paper's particles, no mass scaling), the overdamped integrator at
fixed steps over the same dt range, and with adaptive steps (drawn at their mean step T /
steps), classified the same way; a table gives the largest stable and the largest accurate dt
of each method (:func:`largest_dts`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sinternet import physics
from sinternet_studies.common import (
    benchmark_packing,
    fit_slope,
    frame_errors,
    initial_necks,
    neck_scale,
    write_csv,
    write_json,
)
from sinternet_studies.index import write_index
from sinternet_studies.stability_report import bound_figure, map_figure, section_stability
from sinternet_studies.stability_runs import (  # noqa: F401  (re-exported)
    COARSE_HFLOOR,
    OD_ADAPTIVE,
    OD_TOL,
    REFERENCE_ADAPTIVE,
    REFERENCE_HFLOOR,
    REFERENCE_TOL,
    REFUSAL,
    STRIPS,
    _explicit_rows,
    _overdamped_rows,
    _reference,
    classify,
    largest_dts,
    method_of,
    real_mass,
)


def _stability_case(
    name: str,
    T: float,
    dts: Sequence[float],
    n_mass: int,
    fast: bool,
    out: Path,
    log: Callable[[str], None],
) -> dict[str, Any]:
    pk = benchmark_packing(name)
    x, r = pk.positions, pk.radii
    R = float(r.mean())
    c0, z0 = initial_necks(x, r)
    a_ref = REFERENCE_ADAPTIVE[fast]
    ref, check = _reference(name, x, r, T, a_ref)
    ref_check = frame_errors(ref.at(T), check.at(T), x, R)
    cT, zT = neck_scale(ref.at(T), R)
    m_lo = 0.03 * z0 * c0 * min(dts) / 2
    m_hi = 30.0 * zT * cT * max(dts) / 2
    masses = np.logspace(np.log10(m_lo), np.log10(m_hi), n_mass)
    m_real = real_mass(R)
    rows = _explicit_rows(name, x, r, R, T, dts, masses, m_real, ref.at(T), (c0, z0, cT, zT))
    rows += _overdamped_rows(name, x, r, R, T, dts, fast, ref.at(T))
    log(f"stability {name}: {len(rows)} runs")
    fig_map = map_figure(name, T, rows, c0, z0, cT, zT, m_real, out / f"{name}_stability_map.png")
    # how the bound moves as necks grow: closed form (c ∝ a^4 ∝ h^2) and measured c_max(t)
    ts = np.logspace(0, np.log10(max(T, 1e5)), 60)
    h0 = pk.h0_over_R * R
    c_cf = np.array(
        [physics.normal_viscosity(float(physics.two_particle_overlap(t, h0, R)), R) for t in ts]
    )
    fig_bound = bound_figure(name, ts, c0, z0, c_cf, ref, R, out / f"{name}_bound_vs_time.png")
    late = c0 / c_cf[-1]
    return {
        "case": name,
        "T": T,
        "rows": rows,
        "c0": c0,
        "z0": z0,
        "cT": cT,
        "zT": zT,
        "bound_factor_T": (z0 * c0) / (zT * cT),
        "bound_factor_1e5_closed_form": float(late),
        "slope_bound_late": fit_slope(ts[-20:], c0 / c_cf[-20:]),
        "real_mass": m_real,
        "reference": {
            "tol": REFERENCE_TOL,
            "adaptive": a_ref,
            "hfloor": REFERENCE_HFLOOR,
            "steps": ref.steps,
            "wall": ref.wall,
        },
        "reference_check": ref_check,
        "limits": largest_dts(rows),
        "figures": [fig_map.name, fig_bound.name],
    }


def study_stability(
    output: str | Path = "report", fast: bool = False, log: Callable[[str], None] = print
) -> dict[str, Any]:
    """Study 2: stable / unstable / inertia-dominated map of explicit DEM over (dt, mass).

    Every grid point is one explicit run from rest to time T, classified as *unstable* (NaN,
    kinetic-energy blow-up, a particle moving > 0.1 R per step, the layer flying apart, half the
    contacts lost or LAMMPS "Lost atoms"), *inertia-dominated* (stable, but RMS position error
    over the RMS displacement of the overdamped reference above 10 %) or *stable*.  The same
    classification is applied to explicit DEM with the real copper mass and to the overdamped
    integrator at fixed steps over the same dt and with adaptive steps.

    Parameters
    ----------
    output : path
        Report folder (writes ``<output>/stability/``).
    fast : bool
        random50 only, T = 98 s, a 3 x 5 grid, two adaptive step controls.
    log : callable
        Progress messages.

    Returns
    -------
    dict
        Per case: the neck scales and the bound factors, the reference and its check,
        ``limits`` (:func:`largest_dts`), the class counts of the map; the rows of every run
        are in ``stability.csv``.
    """
    out = Path(output) / "stability"
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    if fast:
        cases = [("random50", 98.0, (0.1, 1.0, 10.0), 5)]
    else:
        cases = [
            ("random50", 1e3, (0.01, 0.1, 1.0, 10.0), 8),
            ("paper500", 98.0, (0.1, 1.0, 10.0), 5),
        ]
    results, failed = [], []
    for n, T, dts, nm in cases:
        try:
            results.append(_stability_case(n, T, dts, nm, fast, out, log))
        except Exception as exc:  # noqa: BLE001 - one failed case (e.g. no packing) is reported
            failed.append({"case": n, "error": f"{type(exc).__name__}: {exc}"[:300]})
            log(f"stability {n}: failed: {exc}")
    rows = [q for res in results for q in res["rows"]]
    write_csv(out / "stability.csv", rows)
    summary = {
        "cases": [{k: v for k, v in res.items() if k != "rows"} for res in results],
        "fast": fast,
        "seconds": time.perf_counter() - t0,
        "failed": failed,
    }
    for res, s in zip(results, summary["cases"]):
        ex = [q for q in res["rows"] if q["series"] == "explicit, scaled mass"]
        s["counts"] = {
            c: sum(q["class"] == c for q in ex) for c in ("stable", "inertia", "unstable")
        }
        below = [q for q in ex if q["dt"] < 0.25 * q["bound_dt_tend"]]
        above = [q for q in ex if q["dt"] > 4.0 * q["bound_dt_t0"]]
        s["well_below_all_stable"] = all(q["class"] != "unstable" for q in below)
        s["well_above_all_unstable"] = all(q["class"] == "unstable" for q in above)
        s["n_below"], s["n_above"] = len(below), len(above)
        # the measured edge: ratio dt / bound(t_end) at the first unstable mass for each dt
        edges = []
        for dt in sorted({q["dt"] for q in ex}):
            col = sorted([q for q in ex if q["dt"] == dt], key=lambda q: q["mass"])
            st = [q for q in col if q["class"] != "unstable"]
            un = [q for q in col if q["class"] == "unstable"]
            if st and un:
                edges.append(dt / st[0]["bound_dt_tend"])
        s["edge_dt_over_bound"] = edges
    write_json(out / "summary.json", summary)
    text = section_stability(results, summary, fast)
    if failed:
        text += (
            "\nCases that could not be run: "
            + "; ".join(f"{q['case']} ({q['error']})" for q in failed)
            + ".\n"
        )
    (out / "section.md").write_text(text)
    write_index(output)
    return summary
