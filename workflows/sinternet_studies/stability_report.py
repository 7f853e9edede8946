"""The figures and the report section of study ``stability`` (the runs are in
:mod:`sinternet_studies.stability_runs`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sinternet import physics
from sinternet_studies.common import INERTIA_TOL, SimResult, fmt, md_table, neck_scale
from sinternet_studies.stability_runs import COARSE_HFLOOR, OD_TOL, STRIPS, method_of


def map_figure(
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


def bound_figure(
    name: str,
    ts: np.ndarray,
    c0: float,
    z0: float,
    c_cf: np.ndarray,
    ref: SimResult,
    R: float,
    path: Path,
) -> Path:
    """How the stable step of a case shrinks as the necks grow: the closed form
    ``c(h0) / c(h(t))`` and the measured ``z c_max`` of the reference's snapshots."""
    from sinternet import plots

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
    return plots.save(fig, path)


def _dt_list(ts: Sequence[float]) -> str:
    return ", ".join(fmt(t) for t in ts) or "no dt of the grid"


def section_stability(results: Sequence[Mapping], summary: Mapping, fast: bool) -> str:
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
        L += _case_section(res, s)
        L += _method_lines(res["limits"])
        L.append("")
    return "\n".join(L) + "\n"


def _case_section(res: Mapping, s: Mapping) -> list[str]:
    """The lines of one case: its figures, the reference, the map counts, the runs of the
    strips and the largest stable and accurate dt of each method."""
    L = []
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
    return L


def _method_lines(lim: Sequence[Mapping]) -> list[str]:
    """One line per kind of method: where it is stable and where accurate."""
    L = []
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
                f"m = {fmt(d['mass'], 3)} kg up to dt = {fmt(d['largest_accurate'])} s" for d in acc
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
    return L
