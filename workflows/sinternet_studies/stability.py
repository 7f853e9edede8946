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

import math
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sinternet import physics
from sinternet_studies.common import (
    AMIN,
    DENSITY,
    INERTIA_TOL,
    SimResult,
    Snapshot,
    benchmark_packing,
    fit_slope,
    fmt,
    frame_errors,
    initial_necks,
    md_table,
    neck_scale,
    simulate,
    write_csv,
    write_json,
)
from sinternet_studies.index import write_index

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


def _stability_case(
    name: str,
    T: float,
    dts: Sequence[float],
    n_mass: int,
    fast: bool,
    out: Path,
    log: Callable[[str], None],
) -> dict[str, Any]:
    from sinternet import plots

    pk = benchmark_packing(name)
    x, r = pk.positions, pk.radii
    R = float(r.mean())
    c0, z0 = initial_necks(x, r)
    t_track = [T * f for f in (0.01, 0.1, 1.0)]
    a_ref = REFERENCE_ADAPTIVE[fast]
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
    ref_check = frame_errors(ref.at(T), check.at(T), x, R)
    cT, zT = neck_scale(ref.at(T), R)
    m_lo = 0.03 * z0 * c0 * min(dts) / 2
    m_hi = 30.0 * zT * cT * max(dts) / 2
    masses = np.logspace(np.log10(m_lo), np.log10(m_hi), n_mass)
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
                    ref.at(T),
                    x,
                    R,
                    bound_dt_t0=physics.explicit_stable_dt(float(mass), c0, z0),
                    bound_dt_tend=physics.explicit_stable_dt(float(mass), cT, zT),
                )
            )
    m_real = real_mass(R)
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
                ref.at(T),
                x,
                R,
                bound_dt_t0=physics.explicit_stable_dt(m_real, c0, z0),
                bound_dt_tend=physics.explicit_stable_dt(m_real, cT, zT),
            )
        )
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
                ref.at(T),
                x,
                R,
                tol=OD_TOL,
                adaptive=0.0,
            )
        )
    from sinternet.config import RunConfig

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
                    ref.at(T),
                    x,
                    R,
                    tol=OD_TOL,
                    adaptive=A,
                    hfloor=hfloor,
                )
            )
    log(f"stability {name}: {len(rows)} runs")
    fig_map = _map_figure(name, T, rows, c0, z0, cT, zT, m_real, out / f"{name}_stability_map.png")
    # how the bound moves as necks grow: closed form (c ∝ a^4 ∝ h^2) and measured c_max(t)
    ts = np.logspace(0, np.log10(max(T, 1e5)), 60)
    h0 = pk.h0_over_R * R
    c_cf = np.array(
        [physics.normal_viscosity(float(physics.two_particle_overlap(t, h0, R)), R) for t in ts]
    )
    fig, ax = plots.plt.subplots(figsize=(5, 4))
    ax.loglog(ts, c0 / c_cf, "-", label="closed form: c(h0)/c(h(t)), h^3 = h0^3 + k t")
    meas = [(s.time, c0 / neck_scale(s, R)[0] * z0 / neck_scale(s, R)[1]) for s in ref.snapshots]
    ax.loglog(
        [m_[0] for m_ in meas],
        [m_[1] for m_ in meas],
        "o",
        label="measured z c_max of the reference",
    )
    ax.set_xlabel("time (s)")
    ax.set_ylabel("dt bound(t) / dt bound(0) at fixed mass")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f"{name}: the stable step shrinks as necks grow", fontsize=9)
    fig_bound = plots.save(fig, out / f"{name}_bound_vs_time.png")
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


def _map_figure(
    name: str,
    T: float,
    rows: Sequence[Mapping[str, Any]],
    c0: float,
    z0: float,
    cT: float,
    zT: float,
    m_real: float,
    path: Path,
) -> Path:
    """The (dt, mass) map of explicit DEM and, on the same dt axis, the strips of
    :data:`STRIPS`."""
    from sinternet import plots

    fig = plots.plt.figure(figsize=(7.4, 7.2))
    gs = fig.add_gridspec(
        2, 1, height_ratios=(3.2, 1.6), hspace=0.06, left=0.2, right=0.8, top=0.94, bottom=0.08
    )
    ax = fig.add_subplot(gs[0])
    strip = fig.add_subplot(gs[1], sharex=ax)
    ex = [q for q in rows if q["series"] == "explicit, scaled mass"]
    steps = [float(q["dt"]) for q in rows if math.isfinite(float(q["dt"]))]
    bx = np.logspace(np.log10(min(steps)) - 0.3, np.log10(max(steps)) + 0.3, 20)
    plots.stability_map(
        ax,
        [q["dt"] for q in ex],
        [q["mass"] for q in ex],
        [q["class"] for q in ex],
        {
            f"bound dt = 2m/(z c), necks at t = 0 (z={z0:g})": (bx, z0 * c0 * bx / 2),
            f"bound, necks at t = {T:g} s (z={zT:g})": (bx, zT * cT * bx / 2),
        },
        title=f"{name}: explicit DEM to t = {T:g} s; strips: no mass to scale",
    )
    ax.set_xlabel("")
    plots.plt.setp(ax.get_xticklabels(), visible=False)
    for k, series in enumerate(STRIPS):
        y = len(STRIPS) - 1 - k
        strip.axhline(y, color="grey", lw=0.3)
        sel = sorted(
            (q for q in rows if q["series"] == series and math.isfinite(float(q["dt"]))),
            key=lambda q: float(q["dt"]),
        )
        for j, q in enumerate(sel):
            mk, col = plots.STABILITY_STYLE[q["class"]]
            strip.plot(q["dt"], y, mk, color=col, ms=7, mew=2)
            if series.startswith("overdamped, adaptive"):
                # labels alternate above and below: the mean steps may lie close together
                strip.annotate(
                    f"A={float(q['adaptive']):g}",
                    (q["dt"], y),
                    fontsize=6,
                    xytext=(0, 7 if j % 2 == 0 else -13),
                    textcoords="offset points",
                    ha="center",
                )
    # the real mass's own bound lies far left of the dt axis: printed, not drawn
    b_real = physics.explicit_stable_dt(m_real, cT, zT)
    hf = next((float(q["hfloor"]) for q in rows if q["series"] == "overdamped, adaptive"), math.nan)
    labels = {
        "explicit, real mass": f"explicit, real mass\n(bound at T {b_real:.1e} s)",
        "overdamped, fixed dt": "overdamped,\nfixed dt",
        "overdamped, adaptive": f"overdamped, adaptive,\nhfloor {hf:g} (driver)",
        "overdamped, adaptive, coarse hfloor": f"overdamped, adaptive,\nhfloor {COARSE_HFLOOR:g} (coarse)",
    }
    strip.set_yticks(range(len(STRIPS)))
    strip.set_yticklabels([labels[s] for s in STRIPS][::-1], fontsize=6)
    strip.set_ylim(-0.6, len(STRIPS) - 0.3)
    strip.set_xscale("log")
    strip.set_xlabel("time step dt (s)")
    strip.grid(True, axis="x", which="both", alpha=0.3)
    present = [c for c in plots.STABILITY_STYLE if any(q["class"] == c for q in rows)]
    handles = [
        plots.plt.Line2D(
            [],
            [],
            ls="none",
            marker=plots.STABILITY_STYLE[c][0],
            color=plots.STABILITY_STYLE[c][1],
            ms=7,
            mew=2,
        )
        for c in present
    ]
    names = {
        "inertia": "stable, > 10 % off",
        "stable": "stable, accurate",
        "refused": "refused by the fix\n(cannot be accurate)",
    }
    strip.legend(
        handles,
        [names.get(c, c) for c in present],
        fontsize=6,
        loc="center left",
        bbox_to_anchor=(1.01, 0.5),
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plots.plt.close(fig)
    return path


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
    text = _section_stability(results, summary, fast)
    if failed:
        text += (
            "\nCases that could not be run: "
            + "; ".join(f"{q['case']} ({q['error']})" for q in failed)
            + ".\n"
        )
    (out / "section.md").write_text(text)
    write_index(output)
    return summary


def _dt_list(ts: Sequence[float]) -> str:
    return ", ".join(fmt(t) for t in ts) or "no dt of the grid"


def _section_stability(results: Sequence[Mapping], summary: Mapping, fast: bool) -> str:
    L = ["## Stability map of explicit DEM, and the methods without a mass", ""]
    if fast:
        L += [
            "*Fast mode: a 3 x 5 grid on random50; rerun without --fast for the full map and "
            "the 500-particle layer.*",
            "",
        ]
    L += [
        "Each point is one explicit run (fix nve/sphere) from rest to time T with every particle "
        "of mass m. Unstable: NaN, kinetic energy above 1e6 x the quasi-static scale, a particle "
        "moving > 0.1 R in a step, radius of gyration doubled, half the contacts lost, or LAMMPS "
        "'Lost atoms'. Inertia-dominated: stable but the RMS position error exceeds "
        f"{INERTIA_TOL:.0%} of the RMS displacement of the converged overdamped reference. "
        "Lines: the predicted bound dt = 2 m / (z c_max) with the necks at t = 0 and at T "
        "(`physics.explicit_stable_dt`). Strips under the map, on the same dt axis and "
        "classified the same way: explicit DEM with the real mass of a copper particle (no "
        f"mass scaling, as the paper's particles), the overdamped integrator (tol {OD_TOL:g}) "
        "at fixed steps over the same dt, and with adaptive steps, drawn at their mean step "
        "T / steps (they have no one step), once with the driver's hfloor (`sinternet run`, "
        f"`in.sinter`) and once with a coarse hfloor {COARSE_HFLOOR:g}.",
        "",
    ]
    for res, s in zip(results, summary["cases"]):
        name = res["case"]
        ref, chk = res["reference"], res["reference_check"]
        L += [
            f"### {name}, T = {res['T']:g} s",
            "",
            f"![{name} map](stability/{name}_stability_map.png)",
            f"![{name} bound](stability/{name}_bound_vs_time.png)",
            "",
            f"- Reference: `fix sinter/overdamped` tol {ref['tol']:g}, adaptive "
            f"{ref['adaptive']:g}, hfloor {ref['hfloor']:g} ({ref['steps']} steps); against "
            f"the same at adaptive {ref['adaptive'] / 2:g} it differs by "
            f"{fmt(chk['pos_rms_rel'])} of the RMS displacement (max |dx|/R "
            f"{fmt(chk['pos_max'])}, contacts differing {fmt(chk['contacts_differ'])}).",
            f"- Map counts: {s['counts']['stable']} stable, {s['counts']['inertia']} "
            f"inertia-dominated, {s['counts']['unstable']} unstable.",
            f"- Points with dt < 0.25 x bound (necks at T): {s['n_below']}, all stable: "
            f"**{fmt(s['well_below_all_stable'])}**; points with dt > 4 x bound (necks at 0): "
            f"{s['n_above']}, all unstable: **{fmt(s['well_above_all_unstable'])}**.",
            "- Measured edge (dt / bound at T of the lightest stable mass, per dt): "
            + (", ".join(f"{e:.2g}" for e in s["edge_dt_over_bound"]) or "-")
            + ".",
            f"- The bound moves with the necks: at fixed mass it shrinks to "
            f"{s['bound_factor_T']:.3g} of its initial value by T (measured z c_max of the "
            f"reference); by the closed form c ∝ a^4 ∝ h^2 the bound at fixed mass falls "
            f"to {s['bound_factor_1e5_closed_form']:.3g} of its initial value by 1e5 s "
            f"(late slope {s['slope_bound_late']:.2f}, -2/3 expected).",
            "",
        ]
        strip = [q for q in res["rows"] if q["series"] != "explicit, scaled mass"]
        L += [
            f"Runs of the strips (real copper mass m = {fmt(res['real_mass'], 3)} kg):",
            "",
            md_table(
                [
                    "method",
                    "dt (s)",
                    "class",
                    "RMS error rel.",
                    "contacts differ",
                    "steps",
                    "wall (s)",
                    "status",
                ],
                [
                    [
                        method_of(q),
                        fmt(q["dt"]),
                        q["class"],
                        fmt(q["error"]),
                        fmt(q["contacts_differ"]),
                        fmt(q["steps"]),
                        fmt(q["wall"]),
                        q["status"] + (f" ({q['message']})" if q["message"] else ""),
                    ]
                    for q in strip
                ],
            ),
            "",
        ]
        lim = res["limits"]

        def cell(v: float) -> str:
            return fmt(v) if math.isfinite(v) else "none on the grid"

        L += [
            "Largest stable dt of each method (the run at that dt and the runs at every "
            "smaller dt are not unstable) and largest accurate dt (the same for an error "
            f"within {INERTIA_TOL:.0%}); an adaptive method is its one run, at its mean step:",
            "",
            md_table(
                [
                    "method",
                    "dt run (s)",
                    "largest stable dt (s)",
                    "largest accurate dt (s)",
                    "stable at",
                    "accurate at",
                    "bound 2m/(z c), necks at T (s)",
                ],
                [
                    [
                        d["method"],
                        _dt_list(d["dts"]),
                        cell(d["largest_stable"]),
                        cell(d["largest_accurate"]),
                        _dt_list(d["stable_at"]),
                        _dt_list(d["accurate_at"]),
                        fmt(d["bound_dt_tend"]),
                    ]
                    for d in lim
                ],
            ),
            "",
        ]
        real = next((d for d in lim if d["series"] == "explicit, real mass"), None)
        scaled = [d for d in lim if d["series"] == "explicit, scaled mass"]
        acc = [d for d in scaled if math.isfinite(d["largest_accurate"])]
        fixed = next((d for d in lim if d["series"] == "overdamped, fixed dt"), None)
        adaptive = [d for d in lim if d["series"].startswith("overdamped, adaptive")]
        if real:
            L.append(
                f"- Explicit DEM with the real mass: stable at "
                f"{_dt_list(real['stable_at'])} (dt in s; its bound: "
                f"{fmt(real['bound_dt_tend'])} s)."
            )
        L.append(
            "- Explicit DEM with a scaled mass, accurate: "
            + (
                "; ".join(
                    f"m = {fmt(d['mass'], 3)} kg up to dt = {fmt(d['largest_accurate'])} s"
                    for d in acc
                )
                or "at no (dt, m) of the grid"
            )
            + "."
        )
        if fixed:
            L.append(
                f"- Overdamped, fixed dt (s): stable at {_dt_list(fixed['stable_at'])}, "
                f"accurate at {_dt_list(fixed['accurate_at'])}. A fixed step does "
                "not resolve a closing gap: the first step of a new contact moves its pair "
                "by up to F_s dt / c_n(amin) (see the transient study), so the error "
                "depends on how deep each gap lands (column contacts differ), not "
                "monotonically on dt."
            )
        if adaptive:
            L.append(
                "- Overdamped, adaptive (at the mean step): "
                + "; ".join(
                    f"{d['method'].replace('overdamped, ', '')} ({fmt(d['dts'][0])} s): "
                    f"{'stable' if d['stable_at'] else 'unstable'}, "
                    f"{'accurate' if d['accurate_at'] else 'not accurate'}"
                    for d in adaptive
                )
                + "."
            )
        L.append("")
    return "\n".join(L) + "\n"
