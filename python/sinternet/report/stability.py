"""Study ``stability``: stable / unstable / inertia-dominated map of explicit DEM over (dt, m).

Each grid point is one explicit run classified against the overdamped reference; the map is
drawn with the predicted bound ``dt = 2 m / (z c)`` for the necks at t = 0 and at the end.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from sinternet import physics
from sinternet.report.common import (AMIN, INERTIA_TOL, SimResult, Snapshot, benchmark_packing,
                                     fit_slope, fmt, frame_errors, initial_necks, md_table,
                                     neck_scale, reference_run, simulate, write_csv, write_json)
from sinternet.report.index import write_index


def classify(res: SimResult, ref: Snapshot, x0: np.ndarray, radius: float,
             tol: float = INERTIA_TOL) -> tuple[str, float]:
    """``("unstable"|"inertia"|"stable", error)`` of an explicit run against the reference."""
    if not res.ok:
        return "unstable", float("nan")
    err = frame_errors(res.snapshots[-1], ref, x0, radius)["pos_rms_rel"]
    return ("inertia" if err > tol else "stable"), err


def _stability_case(name: str, T: float, dts: Sequence[float], n_mass: int, fast: bool,
                    out: Path, log: Callable[[str], None]) -> dict[str, Any]:
    from sinternet import plots

    pk = benchmark_packing(name)
    x, r = pk.positions, pk.radii
    R = float(r.mean())
    c0, z0 = initial_necks(x, r)
    t_track = [T * f for f in (0.01, 0.1, 1.0)]
    ref = reference_run(x, r, t_track, 2e-3 if fast else 1e-3)
    if not ref.ok:
        raise RuntimeError(f"{name}: reference failed: {ref.message}")
    cT, zT = neck_scale(ref.at(T), R)
    m_lo = 0.03 * z0 * c0 * min(dts) / 2
    m_hi = 30.0 * zT * cT * max(dts) / 2
    masses = np.logspace(np.log10(m_lo), np.log10(m_hi), n_mass)
    rows = []
    for dt in dts:
        for mass in masses:
            res = simulate(x, r, mass=float(mass), dt=dt, times=[T], amin=AMIN, checks=10)
            cls, err = classify(res, ref.at(T), x, R)
            rows.append({"case": name, "integrator": "explicit", "dt": dt, "mass": float(mass),
                         "class": cls, "error": err, "status": res.status, "message": res.message,
                         "wall": res.wall, "steps": res.steps,
                         "bound_dt_t0": physics.explicit_stable_dt(float(mass), c0, z0),
                         "bound_dt_tend": physics.explicit_stable_dt(float(mass), cT, zT)})
    for dt in dts:
        res = simulate(x, r, mass=1.0, dt=dt, times=[T], integrator="overdamped",
                       od={"tol": 1e-8}, amin=AMIN, checks=1)
        cls, err = classify(res, ref.at(T), x, R)
        rows.append({"case": name, "integrator": "overdamped", "dt": dt, "mass": float("nan"),
                     "class": cls, "error": err, "status": res.status, "message": res.message,
                     "wall": res.wall, "steps": res.steps})
    log(f"stability {name}: {len(rows)} runs")
    ex = [q for q in rows if q["integrator"] == "explicit"]
    fig, ax = plots.plt.subplots(figsize=(5.5, 4.5))
    bx = np.logspace(np.log10(min(dts)) - 0.3, np.log10(max(dts)) + 0.3, 20)
    plots.stability_map(ax, [q["dt"] for q in ex], [q["mass"] for q in ex],
                        [q["class"] for q in ex],
                        {f"bound dt = 2m/(z c), necks at t = 0 (z={z0:g})": (bx, z0 * c0 * bx / 2),
                         f"bound, necks at t = {T:g} s (z={zT:g})": (bx, zT * cT * bx / 2)},
                        title=f"{name}: explicit DEM to t = {T:g} s")
    fig_map = plots.save(fig, out / f"{name}_stability_map.png")
    # how the bound moves as necks grow: closed form (c ∝ a^4 ∝ h^2) and measured c_max(t)
    ts = np.logspace(0, np.log10(max(T, 1e5)), 60)
    h0 = pk.h0_over_R * R
    c_cf = np.array([physics.normal_viscosity(float(physics.two_particle_overlap(t, h0, R)), R)
                     for t in ts])
    fig, ax = plots.plt.subplots(figsize=(5, 4))
    ax.loglog(ts, c0 / c_cf, "-", label="closed form: c(h0)/c(h(t)), h^3 = h0^3 + k t")
    meas = [(s.time, c0 / neck_scale(s, R)[0] * z0 / neck_scale(s, R)[1]) for s in ref.snapshots]
    ax.loglog([m_[0] for m_ in meas], [m_[1] for m_ in meas], "o",
              label="measured z c_max of the reference")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("dt bound(t) / dt bound(0) at fixed mass")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f"{name}: the stable step shrinks as necks grow", fontsize=9)
    fig_bound = plots.save(fig, out / f"{name}_bound_vs_time.png")
    late = c0 / c_cf[-1]
    return {"case": name, "T": T, "rows": rows, "c0": c0, "z0": z0, "cT": cT, "zT": zT,
            "bound_factor_T": (z0 * c0) / (zT * cT), "bound_factor_1e5_closed_form": float(late),
            "slope_bound_late": fit_slope(ts[-20:], c0 / c_cf[-20:]),
            "figures": [fig_map.name, fig_bound.name]}


def study_stability(output: str | Path = "report", fast: bool = False,
                    log: Callable[[str], None] = print) -> dict[str, Any]:
    """Study 2: stable / unstable / inertia-dominated map of explicit DEM over (dt, mass).

    Every grid point is one explicit run from rest to time T, classified as *unstable* (NaN,
    kinetic-energy blow-up, a particle moving > 0.1 R per step, the layer flying apart, half the
    contacts lost or LAMMPS "Lost atoms"), *inertia-dominated* (stable, but RMS position error
    over the RMS displacement of the overdamped reference above 10 %) or *stable*.

    Parameters
    ----------
    output : path
        Report folder (writes ``<output>/stability/``).
    fast : bool
        random50 only, T = 98 s, a 3 x 5 grid.
    log : callable
        Progress messages.

    Returns
    -------
    dict
        Per case: the grid rows, the neck scales and the bound factors.
    """
    out = Path(output) / "stability"
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    if fast:
        cases = [("random50", 98.0, (0.1, 1.0, 10.0), 5)]
    else:
        cases = [("random50", 1e3, (0.01, 0.1, 1.0, 10.0), 8), ("paper500", 98.0,
                                                                (0.1, 1.0, 10.0), 5)]
    results, failed = [], []
    for n, T, dts, nm in cases:
        try:
            results.append(_stability_case(n, T, dts, nm, fast, out, log))
        except Exception as exc:  # noqa: BLE001 - one failed case (e.g. no packing) is reported
            failed.append({"case": n, "error": f"{type(exc).__name__}: {exc}"[:300]})
            log(f"stability {n}: failed: {exc}")
    rows = [q for res in results for q in res["rows"]]
    write_csv(out / "stability.csv", rows)
    summary = {"cases": [{k: v for k, v in res.items() if k != "rows"} for res in results],
               "fast": fast, "seconds": time.perf_counter() - t0, "failed": failed}
    for res, s in zip(results, summary["cases"]):
        ex = [q for q in res["rows"] if q["integrator"] == "explicit"]
        s["counts"] = {c: sum(q["class"] == c for q in ex) for c in ("stable", "inertia", "unstable")}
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
        text += "\nCases that could not be run: " + "; ".join(
            f"{q['case']} ({q['error']})" for q in failed) + ".\n"
    (out / "section.md").write_text(text)
    write_index(output)
    return summary


def _section_stability(results: Sequence[Mapping], summary: Mapping, fast: bool) -> str:
    L = ["## Stability map of explicit DEM", ""]
    if fast:
        L += ["*Fast mode: a 3 x 5 grid on random50; rerun without --fast for the full map and "
              "the 500-particle layer.*", ""]
    L += ["Each point is one explicit run (fix nve/sphere) from rest to time T with every particle "
          "of mass m. Unstable: NaN, kinetic energy above 1e6 x the quasi-static scale, a particle "
          "moving > 0.1 R in a step, radius of gyration doubled, half the contacts lost, or LAMMPS "
          "'Lost atoms'. Inertia-dominated: stable but the RMS position error exceeds "
          f"{INERTIA_TOL:.0%} of the RMS displacement of the converged overdamped reference. "
          "Lines: the predicted bound dt = 2 m / (z c_max) with the necks at t = 0 and at T "
          "(`physics.explicit_stable_dt`).", ""]
    for res, s in zip(results, summary["cases"]):
        name = res["case"]
        L += [f"### {name}, T = {res['T']:g} s", "",
              f"![{name} map](stability/{name}_stability_map.png)",
              f"![{name} bound](stability/{name}_bound_vs_time.png)", "",
              f"- Counts: {s['counts']['stable']} stable, {s['counts']['inertia']} "
              f"inertia-dominated, {s['counts']['unstable']} unstable.",
              f"- Points with dt < 0.25 x bound (necks at T): {s['n_below']}, all stable: "
              f"**{fmt(s['well_below_all_stable'])}**; points with dt > 4 x bound (necks at 0): "
              f"{s['n_above']}, all unstable: **{fmt(s['well_above_all_unstable'])}**.",
              "- Measured edge (dt / bound at T of the lightest stable mass, per dt): " +
              (", ".join(f"{e:.2g}" for e in s["edge_dt_over_bound"]) or "-") + ".",
              f"- The bound moves with the necks: at fixed mass it shrinks to "
              f"{s['bound_factor_T']:.3g} of its initial value by T (measured z c_max of the "
              f"reference); by the closed form c ∝ a^4 ∝ h^2 the bound at fixed mass falls "
              f"to {s['bound_factor_1e5_closed_form']:.3g} of its initial value by 1e5 s "
              f"(late slope {s['slope_bound_late']:.2f}, -2/3 expected).", ""]
        od = [q for q in res["rows"] if q["integrator"] == "overdamped"]
        L += ["Overdamped integrator on the same steps (no mass):", "",
              md_table(["dt (s)", "class", "RMS error rel.", "wall (s)", "status"],
                       [[fmt(q["dt"]), q["class"], fmt(q["error"]), fmt(q["wall"]), q["status"]]
                        for q in od]), ""]
    return "\n".join(L) + "\n"
