"""The two-particle part of study ``work_precision``: free sintering against the closed form.

Two equal discs at rest overlapping by h0 sinter freely; the error of h is measured against
``h^3 = h0^3 + 27 gamma Delta_b t / (4 R_p)`` for explicit DEM (stability-rule and fixed masses,
a mass sweep) and the overdamped integrator (fixed steps, step controls, tolerances).
:func:`wp_figure` and :func:`point_label` draw the work-precision charts of the 50-particle
part too.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sinternet import physics
from sinternet.physics import COPPER, Material
from sinternet_studies.common import (
    SimResult,
    fit_slope,
    fmt,
    md_table,
    rule_mass,
    simulate,
    write_csv,
)

#: The two-particle problem: the paper's copper discs (R = 127 um) with h0 = 1e-3 R.
TWO_RADIUS = 127e-6
TWO_H0_OVER_R = 1e-3
#: The issue's time steps (s) and comparison times (s).
DTS = (0.01, 0.1, 1.0, 10.0)
TIMES_FULL = (98.0, 1e3, 1e4, 1e5)
TIMES_FAST = (98.0, 1e3)
#: The project's fixed mass scaling (``inputs/in.sinter`` default) and a light one.
FIXED_MASSES = (2e10, 1e6)


def two_particles(
    radius: float = TWO_RADIUS, h0_over_R: float = TWO_H0_OVER_R
) -> tuple[np.ndarray, np.ndarray, float]:
    """Two equal discs at rest overlapping by ``h0``: (centres, radii, h0)."""
    h0 = h0_over_R * radius
    x = np.array([[-(radius - h0 / 2), 0.0], [radius - h0 / 2, 0.0]])
    return x, np.array([radius, radius]), h0


def two_particle_lag(
    t: float,
    mass: float,
    radius: float = TWO_RADIUS,
    h0_over_R: float = TWO_H0_OVER_R,
    m: Material = COPPER,
) -> float:
    """Predicted relative inertial lag of h at time t: ``(m/2) dh/dt / (c h)``.

    The pair's relative coordinate has reduced mass m/2 and damping c = pi a^4/(8 Delta_b); in
    the quasi-static regime (m/(2c) << t) its velocity trails the inertia-free one by
    ``tau * d2h/dt2`` and h by ``tau * dh/dt`` with ``tau = m/(2c)``: the error is ∝ m.
    """
    h = float(physics.two_particle_overlap(t, h0_over_R * radius, radius, m))
    c = physics.normal_viscosity(h, radius, m)
    hdot = physics.sintering_force(radius, m) / c
    return (mass / 2.0) * hdot / (c * h)


def _two_particle_runs(
    times: Sequence[float], fast: bool, log: Callable[[str], None]
) -> list[dict[str, Any]]:
    """Every two-particle run of the study, one row per snapshot (and one per failed run)."""
    x, r, h0 = two_particles()
    R = TWO_RADIUS
    rows: list[dict[str, Any]] = []

    def record(method: str, series: str, res: SimResult, **kw: Any) -> None:
        for s in res.snapshots:
            hcf = float(physics.two_particle_overlap(s.time, h0, R))
            rows.append(
                {
                    "method": method,
                    "series": series,
                    **kw,
                    "time": s.time,
                    "status": res.status,
                    "wall": s.wall,
                    "steps": s.step,
                    "h": float(s.h[0]) if len(s.h) else float("nan"),
                    "h_exact": hcf,
                    "error": abs(float(s.h[0]) - hcf) / hcf if len(s.h) else float("nan"),
                    "N_s": float(s.N_s[0]) if len(s.N_s) else float("nan"),
                }
            )
        if not res.ok:
            rows.append(
                {
                    "method": method,
                    "series": series,
                    **kw,
                    "time": max(times),
                    "status": res.status,
                    "wall": res.wall,
                    "steps": res.steps,
                    "error": float("nan"),
                    "message": res.message,
                }
            )

    # explicit, mass by the stability rule for the necks at the comparison time
    for T in times:
        c = physics.normal_viscosity(float(physics.two_particle_overlap(T, h0, R)), R)
        for dt in DTS:
            mass = rule_mass(dt, c, 2.0)
            res = simulate(x, r, mass=mass, dt=dt, times=[T], checks=4)
            record(
                "explicit",
                "explicit, stability-rule mass",
                res,
                dt=dt,
                mass=mass,
                lag_predicted=two_particle_lag(T, mass),
            )
    log("two particles: explicit with rule masses done")
    # explicit, fixed masses, one run each with snapshots at every comparison time
    for mass in FIXED_MASSES:
        for dt in DTS:
            res = simulate(x, r, mass=mass, dt=dt, times=list(times), checks=4)
            record(
                "explicit",
                f"explicit, fixed m = {mass:.0e} kg",
                res,
                dt=dt,
                mass=mass,
                lag_predicted=float("nan"),
            )
    log("two particles: explicit with fixed masses done")
    # explicit, mass sweep at the smallest step (the inertia order)
    dt = DTS[0]
    T = times[0]
    c = physics.normal_viscosity(float(physics.two_particle_overlap(T, h0, R)), R)
    m_lo = rule_mass(dt, c, 2.0)
    for mass in m_lo * np.logspace(0.5, 2.5, 5):
        res = simulate(x, r, mass=float(mass), dt=dt, times=[T], checks=4)
        record(
            "explicit",
            "explicit, mass sweep",
            res,
            dt=dt,
            mass=float(mass),
            lag_predicted=two_particle_lag(T, float(mass)),
        )
    _overdamped_runs(record, x, r, times, fast)
    log("two particles: overdamped done")
    return rows


def _overdamped_runs(record: Callable[..., None], x, r, times: Sequence[float], fast: bool) -> None:
    """The overdamped two-particle runs, each passed to ``record``."""
    # overdamped: fixed steps, adaptive step controls, tolerances
    for dt in DTS:
        res = simulate(
            x,
            r,
            mass=1.0,
            dt=dt,
            times=list(times),
            integrator="overdamped",
            od={"tol": 1e-8},
            checks=2,
        )
        record("overdamped", "overdamped, fixed dt", res, dt=dt, tol=1e-8, adaptive=0.0)
    for A in (0.1, 0.03, 0.01, 0.003) + (() if fast else (0.001,)):
        res = simulate(
            x,
            r,
            mass=1.0,
            dt=0.01,
            times=list(times),
            integrator="overdamped",
            od={"tol": 1e-8, "adaptive": A},
            checks=1,
        )
        record("overdamped", "overdamped, adaptive", res, dt=float("nan"), tol=1e-8, adaptive=A)
    for tol in (1e-4, 1e-12):
        res = simulate(
            x,
            r,
            mass=1.0,
            dt=1.0,
            times=list(times),
            integrator="overdamped",
            od={"tol": tol},
            checks=2,
        )
        record("overdamped", "overdamped, tolerance", res, dt=1.0, tol=tol, adaptive=0.0)


def point_label(row: Mapping[str, Any]) -> str:
    """The label of a work-precision point: its step control, tolerance, mass or step."""
    if row.get("adaptive", 0) and float(row["adaptive"]) > 0:
        return f"A={row['adaptive']:g}"
    if "tol" in row and row["series"].endswith("tolerance"):
        return f"tol={row['tol']:g}"
    if row["series"].endswith("mass sweep"):
        return f"m={row['mass']:.0e}"
    return f"dt={row['dt']:g}"


def wp_figure(
    rows: list[dict[str, Any]],
    times: Sequence[float],
    err_key: str,
    path: Path,
    title: str,
    ylabel: str,
    skip_series: Sequence[str] = (),
) -> Path:
    """One work-precision panel per time: ``err_key`` against wall time, one curve per series.

    Parameters
    ----------
    rows : list of dict
        Rows with ``series``, ``status``, ``time``, ``wall`` and ``err_key``.
    times : sequence of float
        The comparison times (one panel each).
    err_key : str
        The error column plotted.
    path : Path
        The PNG written.
    title, ylabel : str
        Panel title (the time is appended) and y label.
    skip_series : sequence of str
        Series left out.

    Returns
    -------
    Path
    """
    from sinternet import plots

    fig, axes = plots.plt.subplots(1, len(times), figsize=(4.2 * len(times), 4.0), squeeze=False)
    for ax, T in zip(axes[0], times):
        groups: dict[str, tuple] = {}
        for name in dict.fromkeys(r["series"] for r in rows):
            if name in skip_series:
                continue
            sel = [
                r
                for r in rows
                if r["series"] == name and r.get("status") == "ok" and abs(r["time"] - T) < 1e-6 * T
            ]
            if sel:
                groups[name] = (
                    [r["wall"] for r in sel],
                    [r[err_key] for r in sel],
                    [point_label(r) for r in sel],
                )
        plots.work_precision(ax, groups, title=f"{title}, t = {T:g} s", ylabel=ylabel)
    return plots.save(fig, path)


def work_precision_two(out: Path, fast: bool, log: Callable[[str], None]) -> dict[str, Any]:
    """Run the two-particle part, write its CSV and figures; returns its summary with ``rows``."""
    from sinternet import plots

    times = TIMES_FAST if fast else TIMES_FULL
    rows = _two_particle_runs(times, fast, log)
    write_csv(out / "two_particles.csv", rows)
    fig1 = wp_figure(
        rows,
        times,
        "error",
        out / "two_particles_work_precision.png",
        "two particles",
        "relative error of h vs closed form",
        skip_series=("explicit, mass sweep",),
    )
    sweep = [r for r in rows if r["series"] == "explicit, mass sweep" and r["status"] == "ok"]
    slope_m = fit_slope([r["mass"] for r in sweep], [r["error"] for r in sweep])
    ratio = [r["error"] / r["lag_predicted"] for r in sweep]
    rule = [
        r for r in rows if r["series"] == "explicit, stability-rule mass" and r["status"] == "ok"
    ]
    slope_dt = {
        T: fit_slope(
            [r["dt"] for r in rule if r["time"] == T], [r["error"] for r in rule if r["time"] == T]
        )
        for T in times
    }
    odf = [r for r in rows if r["series"] == "overdamped, fixed dt" and r["status"] == "ok"]
    slope_od = {
        T: fit_slope(
            [r["dt"] for r in odf if abs(r["time"] - T) < 1e-6 * T],
            [r["error"] for r in odf if abs(r["time"] - T) < 1e-6 * T],
        )
        for T in times
    }
    fig, ax = plots.plt.subplots(figsize=(4.5, 4))
    ms = np.array([r["mass"] for r in sweep])
    ax.loglog(ms, [r["error"] for r in sweep], "o", label="measured")
    ax.loglog(ms, [r["lag_predicted"] for r in sweep], "--", label="predicted lag m h'/(2 c h)")
    ax.set_xlabel("mass m (kg)")
    ax.set_ylabel(f"relative error of h at t = {times[0]:g} s")
    ax.set_title(f"explicit, dt = {DTS[0]:g} s: slope {slope_m:.3f}", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig2 = plots.save(fig, out / "two_particles_mass_order.png")
    unstable = [r for r in rows if r["status"] != "ok"]
    return {
        "rows": rows,
        "times": list(times),
        "slope_mass": slope_m,
        "lag_ratio_min": float(np.min(ratio)) if ratio else float("nan"),
        "lag_ratio_max": float(np.max(ratio)) if ratio else float("nan"),
        "slope_dt_rule": slope_dt,
        "slope_dt_overdamped": slope_od,
        "unstable_runs": [
            {k: r.get(k) for k in ("series", "dt", "mass", "status", "message")} for r in unstable
        ],
        "figures": [fig1.name, fig2.name],
    }


def err_cell(row: Mapping[str, Any]) -> str:
    """An explicit two-particle error, flagged when dt is past the stability bound at that time
    (the necks have grown: the run has gone unstable even if it has not blown up yet)."""
    txt = fmt(row["error"])
    if str(row.get("method")) == "explicit" and math.isfinite(float(row.get("dt", math.nan))):
        h = float(physics.two_particle_overlap(row["time"], TWO_H0_OVER_R * TWO_RADIUS, TWO_RADIUS))
        bound = physics.explicit_stable_dt(
            float(row["mass"]), physics.normal_viscosity(h, TWO_RADIUS), 2.0
        )
        if float(row["dt"]) > bound:
            txt += " (dt past bound)"
    return txt


def section_two(two: Mapping[str, Any], fast: bool) -> list[str]:
    """The section's title and its two-particle part (Markdown lines).

    Parameters
    ----------
    two : mapping
        :func:`work_precision_two` (or the same rebuilt from its CSV/JSON).
    fast : bool
        The study ran in fast mode (a note says so).

    Returns
    -------
    list of str
    """
    rows = two["rows"]
    times = two["times"]
    L = ["## Work-precision: explicit DEM against the overdamped integrator", ""]
    if fast:
        L += [
            "*Fast mode (tiny sizes): rerun `sinternet report work_precision` for the full study.*",
            "",
        ]
    L += [
        "Two equal copper discs (R = 127 um, h0 = 1e-3 R) sinter freely from rest; the error is "
        "|h - h_exact| / h_exact against the closed form h^3 = h0^3 + 27 gamma Delta_b t/(4 R_p). "
        "Each point is one run; wall time is the time spent in LAMMPS `run`. "
        "Stability-rule mass: m = z c_n dt / (2 x 0.5) with c_n of the neck at the comparison "
        "time (`physics.mass_for_dt`, z = 2).",
        "",
        "![two particles](work_precision/two_particles_work_precision.png)",
        "",
        "![mass order](work_precision/two_particles_mass_order.png)",
        "",
        f"- Error against mass at dt = {DTS[0]:g} s, t = {times[0]:g} s: log-log slope "
        f"**{two['slope_mass']:.3f}** (inertial lag ∝ m); measured / predicted lag "
        f"m h'/(2 c h) = {two['lag_ratio_min']:.2f} ... {two['lag_ratio_max']:.2f}.",
        "- Explicit with the stability-rule mass: error ∝ dt^p, p = "
        + ", ".join(f"{v:.2f} (t = {T:g} s)" for T, v in two["slope_dt_rule"].items())
        + " - the mass, not the step, sets the error.",
        "- Overdamped with fixed dt: p = "
        + ", ".join(f"{v:.2f} (t = {T:g} s)" for T, v in two["slope_dt_overdamped"].items())
        + ".",
        "",
    ]
    hdr = (
        ["series", "dt (s)", "mass (kg)", "A / tol"]
        + [f"error t={T:g}" for T in times]
        + ["wall (s) at last t", "status"]
    )
    keyset: dict[tuple, dict] = {}
    for r in rows:
        if r["series"] == "explicit, mass sweep":
            continue
        key = (
            r["series"],
            r.get("dt"),
            r.get("mass") if r["series"].startswith("explicit, fixed") else None,
            r.get("adaptive"),
            r.get("tol"),
        )
        keyset.setdefault(key, {})[r["time"]] = r
    table = []
    for (series, dt, _mass, A, tol), by_t in keyset.items():
        last = by_t[max(by_t)]
        am = "-" if series.startswith("explicit") else (f"A={A:g}" if A else f"tol={tol:g}")
        masses = sorted({r.get("mass") for r in by_t.values() if r.get("mass") is not None})
        mtxt = (
            "by rule: " + ", ".join(fmt(m, 2) for m in masses)
            if "rule" in series
            else (fmt(masses[0], 2) if masses else "-")
        )
        table.append(
            [series, fmt(dt), mtxt, am]
            + [err_cell(by_t[T]) if T in by_t and by_t[T]["status"] == "ok" else "-" for T in times]
            + [fmt(last["wall"]), last["status"]]
        )
    L += [md_table(hdr, table), ""]
    if two["unstable_runs"]:
        L += [
            "Unstable runs (not plotted): "
            + "; ".join(
                f"{u['series']} dt={u['dt']:g}: {u['status']} ({u['message']})"
                for u in two["unstable_runs"]
            )
            + ".",
            "",
        ]
    return L
