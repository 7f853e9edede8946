"""Study ``work_precision``: error against wall time of explicit DEM and the overdamped solver.

Two free particles against the closed form ``h^3 = h0^3 + 27 gamma Delta_b t / (4 R_p)``, and
the 50-particle random and regular benchmarks against a converged overdamped reference.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from sinternet import physics
from sinternet.physics import COPPER, Material
from sinternet.report.common import (AMIN, SimResult, benchmark_packing, fit_slope, fmt,
                                     frame_errors, md_table, neck_scale, read_csv, rule_mass,
                                     simulate, write_csv, write_json)
from sinternet.report.index import write_index
from sinternet.report.results import BenchmarkLayoutError, need, positive, results_dir

#: The two-particle problem: the paper's copper discs (R = 127 um) with h0 = 1e-3 R.
TWO_RADIUS = 127e-6
TWO_H0_OVER_R = 1e-3
#: The issue's time steps (s) and comparison times (s).
DTS = (0.01, 0.1, 1.0, 10.0)
TIMES_FULL = (98.0, 1e3, 1e4, 1e5)
TIMES_FAST = (98.0, 1e3)
#: The project's fixed mass scaling (``inputs/in.sinter`` default) and a light one.
FIXED_MASSES = (2e10, 1e6)
#: The paper's 500-particle layer: the result file of its benchmark and the command writing it.
LAYER500_FILE = "bench_overdamped.json"
LAYER500_COMMAND = "python workflows/bench_overdamped.py"


def two_particles(radius: float = TWO_RADIUS, h0_over_R: float = TWO_H0_OVER_R
                  ) -> tuple[np.ndarray, np.ndarray, float]:
    """Two equal discs at rest overlapping by ``h0``: (centres, radii, h0)."""
    h0 = h0_over_R * radius
    x = np.array([[-(radius - h0 / 2), 0.0], [radius - h0 / 2, 0.0]])
    return x, np.array([radius, radius]), h0


def two_particle_lag(t: float, mass: float, radius: float = TWO_RADIUS,
                     h0_over_R: float = TWO_H0_OVER_R, m: Material = COPPER) -> float:
    """Predicted relative inertial lag of h at time t: ``(m/2) dh/dt / (c h)``.

    The pair's relative coordinate has reduced mass m/2 and damping c = pi a^4/(8 Delta_b); in
    the quasi-static regime (m/(2c) << t) its velocity trails the inertia-free one by
    ``tau * d2h/dt2`` and h by ``tau * dh/dt`` with ``tau = m/(2c)``: the error is ∝ m.
    """
    h = float(physics.two_particle_overlap(t, h0_over_R * radius, radius, m))
    c = physics.normal_viscosity(h, radius, m)
    hdot = physics.sintering_force(radius, m) / c
    return (mass / 2.0) * hdot / (c * h)


def _two_particle_runs(times: Sequence[float], fast: bool, log: Callable[[str], None]
                       ) -> list[dict[str, Any]]:
    x, r, h0 = two_particles()
    R = TWO_RADIUS
    rows: list[dict[str, Any]] = []

    def record(method: str, series: str, res: SimResult, **kw: Any) -> None:
        for s in res.snapshots:
            hcf = float(physics.two_particle_overlap(s.time, h0, R))
            rows.append({"method": method, "series": series, **kw, "time": s.time,
                         "status": res.status, "wall": s.wall, "steps": s.step,
                         "h": float(s.h[0]) if len(s.h) else float("nan"), "h_exact": hcf,
                         "error": abs(float(s.h[0]) - hcf) / hcf if len(s.h) else float("nan"),
                         "N_s": float(s.N_s[0]) if len(s.N_s) else float("nan")})
        if not res.ok:
            rows.append({"method": method, "series": series, **kw, "time": max(times),
                         "status": res.status, "wall": res.wall, "steps": res.steps,
                         "error": float("nan"), "message": res.message})

    tmax = max(times)
    # explicit, mass by the stability rule for the necks at the comparison time
    for T in times:
        c = physics.normal_viscosity(float(physics.two_particle_overlap(T, h0, R)), R)
        for dt in DTS:
            mass = rule_mass(dt, c, 2.0)
            res = simulate(x, r, mass=mass, dt=dt, times=[T], checks=4)
            record("explicit", "explicit, stability-rule mass", res, dt=dt, mass=mass,
                   lag_predicted=two_particle_lag(T, mass))
    log("two particles: explicit with rule masses done")
    # explicit, fixed masses, one run each with snapshots at every comparison time
    for mass in FIXED_MASSES:
        for dt in DTS:
            res = simulate(x, r, mass=mass, dt=dt, times=list(times), checks=4)
            record("explicit", f"explicit, fixed m = {mass:.0e} kg", res, dt=dt, mass=mass,
                   lag_predicted=float("nan"))
    log("two particles: explicit with fixed masses done")
    # explicit, mass sweep at the smallest step (the inertia order)
    dt = DTS[0]
    T = times[0]
    c = physics.normal_viscosity(float(physics.two_particle_overlap(T, h0, R)), R)
    m_lo = rule_mass(dt, c, 2.0)
    for mass in m_lo * np.logspace(0.5, 2.5, 5):
        res = simulate(x, r, mass=float(mass), dt=dt, times=[T], checks=4)
        record("explicit", "explicit, mass sweep", res, dt=dt, mass=float(mass),
               lag_predicted=two_particle_lag(T, float(mass)))
    # overdamped: fixed steps, adaptive step controls, tolerances
    for dt in DTS:
        res = simulate(x, r, mass=1.0, dt=dt, times=list(times), integrator="overdamped",
                       od={"tol": 1e-8}, checks=2)
        record("overdamped", "overdamped, fixed dt", res, dt=dt, tol=1e-8, adaptive=0.0)
    for A in (0.1, 0.03, 0.01, 0.003) + (() if fast else (0.001,)):
        res = simulate(x, r, mass=1.0, dt=0.01, times=list(times), integrator="overdamped",
                       od={"tol": 1e-8, "adaptive": A}, checks=1)
        record("overdamped", "overdamped, adaptive", res, dt=float("nan"), tol=1e-8, adaptive=A)
    for tol in (1e-4, 1e-12):
        res = simulate(x, r, mass=1.0, dt=1.0, times=list(times), integrator="overdamped",
                       od={"tol": tol}, checks=2)
        record("overdamped", "overdamped, tolerance", res, dt=1.0, tol=tol, adaptive=0.0)
    log("two particles: overdamped done")
    return rows


def _label(row: Mapping[str, Any]) -> str:
    if row.get("adaptive", 0) and float(row["adaptive"]) > 0:
        return f"A={row['adaptive']:g}"
    if "tol" in row and row["series"].endswith("tolerance"):
        return f"tol={row['tol']:g}"
    if row["series"].endswith("mass sweep"):
        return f"m={row['mass']:.0e}"
    return f"dt={row['dt']:g}"


def _wp_figure(rows: list[dict[str, Any]], times: Sequence[float], err_key: str, path: Path,
               title: str, ylabel: str, skip_series: Sequence[str] = ()) -> Path:
    from sinternet import plots

    fig, axes = plots.plt.subplots(1, len(times), figsize=(4.2 * len(times), 4.0), squeeze=False)
    for ax, T in zip(axes[0], times):
        groups: dict[str, tuple] = {}
        for name in dict.fromkeys(r["series"] for r in rows):
            if name in skip_series:
                continue
            sel = [r for r in rows if r["series"] == name and r.get("status") == "ok"
                   and abs(r["time"] - T) < 1e-6 * T]
            if sel:
                groups[name] = ([r["wall"] for r in sel], [r[err_key] for r in sel],
                                [_label(r) for r in sel])
        plots.work_precision(ax, groups, title=f"{title}, t = {T:g} s", ylabel=ylabel)
    return plots.save(fig, path)


def _work_precision_two(out: Path, fast: bool, log: Callable[[str], None]) -> dict[str, Any]:
    from sinternet import plots

    times = TIMES_FAST if fast else TIMES_FULL
    rows = _two_particle_runs(times, fast, log)
    write_csv(out / "two_particles.csv", rows)
    fig1 = _wp_figure(rows, times, "error", out / "two_particles_work_precision.png",
                      "two particles", "relative error of h vs closed form",
                      skip_series=("explicit, mass sweep",))
    sweep = [r for r in rows if r["series"] == "explicit, mass sweep" and r["status"] == "ok"]
    slope_m = fit_slope([r["mass"] for r in sweep], [r["error"] for r in sweep])
    ratio = [r["error"] / r["lag_predicted"] for r in sweep]
    rule = [r for r in rows if r["series"] == "explicit, stability-rule mass" and r["status"] == "ok"]
    slope_dt = {T: fit_slope([r["dt"] for r in rule if r["time"] == T],
                             [r["error"] for r in rule if r["time"] == T]) for T in times}
    odf = [r for r in rows if r["series"] == "overdamped, fixed dt" and r["status"] == "ok"]
    slope_od = {T: fit_slope([r["dt"] for r in odf if abs(r["time"] - T) < 1e-6 * T],
                             [r["error"] for r in odf if abs(r["time"] - T) < 1e-6 * T])
                for T in times}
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
    return {"rows": rows, "times": list(times), "slope_mass": slope_m,
            "lag_ratio_min": float(np.min(ratio)) if ratio else float("nan"),
            "lag_ratio_max": float(np.max(ratio)) if ratio else float("nan"),
            "slope_dt_rule": slope_dt, "slope_dt_overdamped": slope_od,
            "unstable_runs": [{k: r.get(k) for k in ("series", "dt", "mass", "status", "message")}
                              for r in unstable],
            "figures": [fig1.name, fig2.name]}


def _benchmark_runs(name: str, times: Sequence[float], fast: bool, log: Callable[[str], None],
                    max_steps: float) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    pk = benchmark_packing(name)
    x, r = pk.positions, pk.radii
    R = float(r.mean())
    # adaptive overdamped reference: the step resolves every contact event (a fixed step does
    # not: gaps of the packing close within the first seconds, and a new contact formed a
    # step late moves its particles by ~1e-2 R -- measured: fixed dt 0.02 vs 0.01 s differ by
    # 0.3 of the RMS displacement at 98 s, adaptive 0.004 vs 0.002 by 3e-4)
    a_ref = 0.002 if fast else 0.001
    dt_ref = float("nan")
    ref, half = (simulate(x, r, mass=1.0, dt=1e-3, times=list(times), integrator="overdamped",
                          od={"tol": 1e-10, "adaptive": a, "hfloor": 1e-3}, amin=AMIN, checks=1)
                 for a in (2 * a_ref, a_ref))
    if not (ref.ok and half.ok):
        raise RuntimeError(f"{name}: the overdamped reference failed: {ref.message or half.message}")
    conv = {T: frame_errors(half.at(T), ref.at(T), x, R) for T in times}
    rows: list[dict[str, Any]] = []

    def record(series: str, res: SimResult, **kw: Any) -> None:
        for s in res.snapshots:
            T = min(times, key=lambda t: abs(t - s.time))
            rows.append({"benchmark": name, "series": series, **kw, "time": T, "status": "ok",
                         "wall": s.wall, "steps": s.step,
                         **frame_errors(s, half.at(T), x, R)})
        if not res.ok:
            rows.append({"benchmark": name, "series": series, **kw, "time": max(times),
                         "status": res.status, "wall": res.wall, "steps": res.steps,
                         "message": res.message})

    c_end, z_end = neck_scale(half.at(max(times)), R)
    m_fixed = rule_mass(max(DTS), c_end, z_end)
    for T in times:
        c, z = neck_scale(half.at(T), R)
        for dt in DTS:
            if T / dt > max_steps:
                continue
            mass = rule_mass(dt, c, z)
            record("explicit, stability-rule mass",
                   simulate(x, r, mass=mass, dt=dt, times=[T], amin=AMIN, checks=5),
                   dt=dt, mass=mass)
    for dt in DTS:
        if max(times) / dt > max_steps:
            continue
        record(f"explicit, fixed m = {m_fixed:.2g} kg",
               simulate(x, r, mass=m_fixed, dt=dt, times=list(times), amin=AMIN, checks=5),
               dt=dt, mass=m_fixed)
    log(f"{name}: explicit runs done")
    for dt in DTS[1:]:
        record("overdamped, fixed dt",
               simulate(x, r, mass=1.0, dt=dt, times=list(times), integrator="overdamped",
                        od={"tol": 1e-8}, amin=AMIN, checks=1), dt=dt, adaptive=0.0, tol=1e-8)
    for A in (0.1, 0.03, 0.01):
        record("overdamped, adaptive",
               simulate(x, r, mass=1.0, dt=1e-3, times=list(times), integrator="overdamped",
                        od={"tol": 1e-8, "adaptive": A}, amin=AMIN, checks=1),
               dt=float("nan"), adaptive=A, tol=1e-8)
    for tol in (1e-3, 1e-5):
        record("overdamped, tolerance",
               simulate(x, r, mass=1.0, dt=1.0, times=list(times), integrator="overdamped",
                        od={"tol": tol}, amin=AMIN, checks=1), dt=1.0, adaptive=0.0, tol=tol)
    log(f"{name}: overdamped runs done")
    info = {"reference_dt": dt_ref, "reference_adaptive": a_ref, "reference_wall": half.wall,
            "convergence": {str(T): conv[T] for T in times}, "fixed_mass": m_fixed,
            "c_max_end": c_end, "z_max_end": z_end,
            "ref_meanN_Fs": {str(T): float(np.mean(np.abs(half.at(T).N_s)))
                             / physics.sintering_force(R) for T in times}}
    return rows, info


def _work_precision_benchmarks(out: Path, fast: bool, log: Callable[[str], None]
                               ) -> dict[str, Any]:
    times = (98.0,) if fast else (98.0, 1e3, 1e4)
    names = ("random50",) if fast else ("random50", "regular50")
    max_steps = 2e4 if fast else 1.1e6
    all_rows, infos, figs = [], {}, []
    for name in names:
        rows, info = _benchmark_runs(name, times, fast, log, max_steps)
        all_rows += rows
        infos[name] = info
        for key, lab in (("pos_rms_rel", "RMS |dx| / RMS displacement"),
                         ("N_rms_Fs", "RMS dN_s / sintering force")):
            figs.append(_wp_figure(rows, times, key, out / f"{name}_work_precision_{key}.png",
                                   name, lab).name)
    write_csv(out / "benchmarks50.csv", all_rows)
    return {"rows": all_rows, "times": list(times), "info": infos, "figures": figs}


def _family(case: str) -> str:
    """``explicit``, ``reference`` or ``overdamped``: the series of a bench_overdamped case."""
    if case.startswith("explicit"):
        return "explicit"
    if case.startswith("reference"):
        return "reference"
    return "overdamped"


def _case_label(family: str, integrator: str, data: Mapping[str, Any]) -> str:
    """A readable label of a case from its integrator string (``explicit [mass M dt D]`` or
    the keywords of ``fix sinter/overdamped``)."""
    if family == "explicit":
        words = integrator.split()
        opts = dict(zip(words[1::2], words[2::2]))
        mass = float(opts.get("mass", data.get("explicit_mass_kg", math.nan)))
        dt = float(opts.get("dt", data.get("explicit_dt_s", math.nan)))
        return f"explicit, m = {mass:.3g} kg, dt = {dt:g} s"
    kw = integrator.strip()
    if "hfloor" not in kw:
        kw += " (hfloor: the fix's default)"
    return f"{family}, {kw}"


def layer500_rows(data: Mapping[str, Any], where: str = LAYER500_FILE) -> list[dict[str, Any]]:
    """Work-precision points of the 500-particle benchmark, one per case of each run.

    Parameters
    ----------
    data : mapping
        The parsed ``bench_overdamped.json``: ``{"runs": [{"tend_s", "ranks", "explicit":
        {...}, "<case>": {"integrator", "loop_seconds", "steps", "error": {...}}, ...}]}``
        (``explicit_mass_kg``/``explicit_dt_s`` at the top name the explicit case's settings).
    where : str
        Name of the file in error messages.

    Returns
    -------
    list of dict
        Per case: ``tend_s``, ``ranks``, ``case``, ``family`` (explicit / overdamped /
        reference), ``label``, ``integrator``, ``wall_s`` (LAMMPS loop time), ``process_s``,
        ``steps``, ``cg_iterations``, ``median``, ``p90``, ``max`` (|dx|/R against the
        reference), ``rms`` (RMS |dx| over the RMS displacement; for the reference its own
        estimated error, ``rms_is_estimate``), ``wall_ratio`` (wall time over that of the
        ``explicit`` case of the same run: explicit DEM at the benchmark's dt, 1 s) and
        ``rms_ratio`` (RMS error over that of the same explicit case).

    Raises
    ------
    BenchmarkLayoutError
        When ``runs`` is missing or empty, a run has no ``explicit`` case, or a case lacks its
        wall time.
    """
    runs = need(data, "runs", where)
    if not isinstance(runs, list) or not runs:
        raise BenchmarkLayoutError(f"{where}: 'runs' is not a non-empty list")
    rows: list[dict[str, Any]] = []
    for k, run in enumerate(runs):
        w = f"{where} runs[{k}]"
        ex = need(run, "explicit", w)
        ex_wall = positive(ex, "loop_seconds", f"{w}.explicit")
        ex_rms = (ex.get("error") or {}).get("rms_dx_over_rms_displacement")
        for case, v in run.items():
            if not (isinstance(v, Mapping) and "loop_seconds" in v):
                continue
            wall = positive(v, "loop_seconds", f"{w}.{case}")
            err = v.get("error") or {}
            rms = err.get("rms_dx_over_rms_displacement", v.get("estimated_error_rms"))
            fam = _family(case)
            integ = str(v.get("integrator", case))
            rows.append({"tend_s": run.get("tend_s"), "ranks": run.get("ranks"), "case": case,
                         "family": fam, "label": _case_label(fam, integ, data),
                         "integrator": integ, "wall_s": wall,
                         "process_s": v.get("process_seconds"), "steps": v.get("steps"),
                         "cg_iterations": v.get("cg_iterations"),
                         "median": err.get("median_dx_over_R"), "p90": err.get("p90_dx_over_R"),
                         "max": err.get("max_dx_over_R"), "rms": rms,
                         "rms_is_estimate": "error" not in v and rms is not None,
                         "wall_ratio": wall / ex_wall,
                         "rms_ratio": rms / ex_rms if rms is not None and ex_rms else None})
    order = {"explicit": 0, "overdamped": 1, "reference": 2}
    rows.sort(key=lambda r: (r["tend_s"] or 0, r["ranks"] or 0, order[r["family"]], r["wall_s"]))
    return rows


def layer500_figure(rows: Sequence[Mapping[str, Any]], path: Path, title: str) -> Path:
    """Log-log error against wall time of one run of the 500-particle benchmark: RMS error over
    the RMS displacement (left) and max |dx|/R (right), explicit and overdamped series."""
    from sinternet import plots

    fig, axes = plots.plt.subplots(1, 2, figsize=(10, 4.2))
    style = {"explicit": ("s", "black", "-"), "overdamped": ("o", "tab:red", "none"),
             "reference": ("D", "tab:blue", "none")}
    for ax, key, ylabel in ((axes[0], "rms", "RMS |dx| / RMS displacement"),
                            (axes[1], "max", "max |dx| / R")):
        for fam, (mk, col, ls) in style.items():
            pts = sorted([r for r in rows if r["family"] == fam and r.get(key) is not None
                          and float(r[key]) > 0], key=lambda r: r["wall_s"])
            if not pts:
                continue
            name = {"reference": "reference runs (the check against the reference; the "
                                 "reference: its own error, estimated)"}.get(fam, fam)
            ax.plot([r["wall_s"] for r in pts], [r[key] for r in pts], marker=mk, color=col,
                    ls=ls, lw=0.9, mfc="none" if fam == "reference" else col, label=name)
            for r in pts:
                ax.annotate(r["label"].split(", ", 1)[1], (r["wall_s"], r[key]), fontsize=5,
                            xytext=(3, 3), textcoords="offset points")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("wall time (s, LAMMPS loop)")
        ax.set_ylabel(ylabel)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
        ax.set_title(title, fontsize=9)
    return plots.save(fig, path)


def layer500_part(results: str | Path | None, out: Path) -> dict[str, Any]:
    """The 500-particle part of the study, built from the benchmark's result file.

    Parameters
    ----------
    results : path, optional
        The result file or the folder holding :data:`LAYER500_FILE` (default:
        ``workflows/results`` of the source tree, found from the current directory upwards).
    out : path
        The study's folder (``layer500.csv`` and one chart per run of the file go there).

    Returns
    -------
    dict
        ``status`` (``ok``, ``missing`` or ``unreadable``), ``file``, ``message`` (why not
        ok), ``rows`` (:func:`layer500_rows`), ``runs`` (per run: ``tend_s``, ``ranks``,
        ``rms_displacement_over_R``, ``figure``, ``process_s`` summed over its cases),
        ``fast`` (the file is a ``--fast`` benchmark result), ``packing``.
    """
    if results is not None and Path(results).suffix == ".json":
        path: Path | None = Path(results)
    else:
        folder = Path(results) if results is not None else results_dir()
        path = folder / LAYER500_FILE if folder is not None else None
    info: dict[str, Any] = {"status": "missing", "file": str(path) if path else LAYER500_FILE,
                            "message": "", "rows": [], "runs": [], "fast": False, "packing": {}}
    if path is None or not path.exists():
        info["message"] = "no result file"
        return info
    try:
        data = json.loads(path.read_text())
        rows = layer500_rows(data, path.name)
    except (ValueError, BenchmarkLayoutError) as exc:
        info.update(status="unreadable", message=str(exc))
        return info
    info.update(status="ok", rows=rows, fast=bool(data.get("fast")),
                packing=dict(data.get("packing") or {}),
                explicit_dt_s=data.get("explicit_dt_s"),
                explicit_mass_kg=data.get("explicit_mass_kg"))
    for run in data["runs"]:
        sel = [r for r in rows if r["tend_s"] == run.get("tend_s")
               and r["ranks"] == run.get("ranks")]
        name = f"layer500_work_precision_{float(run.get('tend_s') or 0):g}s.png"
        title = (f"paper's layer ({info['packing'].get('n', '?')} discs), t = "
                 f"{fmt(run.get('tend_s'))} s, {run.get('ranks')} ranks")
        layer500_figure(sel, out / name, title)
        info["runs"].append({"tend_s": run.get("tend_s"), "ranks": run.get("ranks"),
                             "rms_displacement_over_R": run.get("rms_displacement_over_R"),
                             "figure": name,
                             "process_s": sum(float(r["process_s"] or 0) for r in sel)})
    write_csv(out / "layer500.csv", rows)
    return info


def _section_layer500(info: Mapping[str, Any]) -> list[str]:
    L = ["### The paper's 500-particle layer (from the overdamped benchmark)", ""]
    how = (f"`{LAYER500_COMMAND}` (the paper's layer, explicit DEM at several mass/dt and the "
           "overdamped integrator at several settings against a converged overdamped "
           f"reference; it writes `workflows/results/{LAYER500_FILE}`), then `sinternet report "
           "work_precision`")
    if info["status"] == "missing":
        return L + [f"No result file `{info['file']}`: run {how}. The test suite does not run "
                    "this benchmark.", ""]
    if info["status"] == "unreadable":
        return L + [f"`{info['file']}` could not be used ({info['message']}): rerun {how}.", ""]
    pk = info["packing"]
    ex_name = (f"explicit dt={fmt(info.get('explicit_dt_s'))} s" if info.get("explicit_dt_s")
               else "explicit")
    L += [f"Read from `{info['file']}`" + (f" ({pk['n']} discs, {pk.get('method', '')})"
                                            if pk.get("n") else "") + "; reproduce with " + how
          + ". Each case is a fresh `lmp` process of one benchmark run; wall time: LAMMPS loop "
          "time; errors against the benchmark's reference (|dx|/R over particles, and RMS |dx| "
          "over the RMS displacement); ratios to the case `explicit` of the same run (" +
          (f"explicit DEM at dt = {fmt(info['explicit_dt_s'])} s, m = "
           f"{fmt(info.get('explicit_mass_kg'), 2)} kg" if info.get("explicit_dt_s") else
           "explicit DEM") + ").", ""]
    if info["fast"]:
        L += ["*This is a `--fast` benchmark result (short run, no work-precision series): "
              f"rerun `{LAYER500_COMMAND}` without `--fast` for the chart.*", ""]
    for run in info["runs"]:
        sel = [r for r in info["rows"] if r["tend_s"] == run["tend_s"]
               and r["ranks"] == run["ranks"]]
        L += [f"t = {fmt(run['tend_s'])} s on {run['ranks']} rank(s); RMS displacement "
              f"{fmt(run['rms_displacement_over_R'])} R; the cases of this run took "
              f"{fmt(run['process_s'])} s of process time in all.", "",
              f"![500-particle work-precision](work_precision/{run['figure']})", "",
              md_table(["case", "settings", "wall (s)", f"wall : {ex_name}", "steps",
                        "median \\|dx\\|/R", "p90", "max", "RMS error", f"RMS : {ex_name}"],
                       [[r["case"], r["label"], fmt(r["wall_s"]), fmt(r["wall_ratio"]),
                         "-" if r["steps"] is None else str(int(r["steps"])), fmt(r["median"]),
                         fmt(r["p90"]), fmt(r["max"]),
                         fmt(r["rms"]) + (" (own, estimated)" if r["rms_is_estimate"] else ""),
                         fmt(r["rms_ratio"])] for r in sel]), ""]
        od = [r for r in sel if r["family"] == "overdamped" and r["rms"] is not None]
        ex = [r for r in sel if r["family"] == "explicit" and r["rms"] is not None]
        if od and ex:
            quick = min(od, key=lambda r: r["wall_s"])
            L.append(f"- Fastest overdamped case: {quick['label']}, in "
                     f"{fmt(quick['wall_ratio'])} x the wall time of {ex_name} with RMS error "
                     f"{fmt(quick['rms'])}" + (f" ({fmt(1 / quick['rms_ratio'])} x smaller)"
                                               if quick["rms_ratio"] else "") + ".")
            best_ex = min(ex, key=lambda r: r["rms"])
            fast_od = [r for r in od if r["wall_s"] <= best_ex["wall_s"]]
            L.append(f"- The most accurate explicit case ({best_ex['label']}) has RMS error "
                     f"{fmt(best_ex['rms'])} in {fmt(best_ex['wall_ratio'])} x the wall time of "
                     f"{ex_name}; " + (
                         f"{len(fast_od)} of {len(od)} overdamped cases are faster, with RMS "
                         f"errors {fmt(min(r['rms'] for r in fast_od))} to "
                         f"{fmt(max(r['rms'] for r in fast_od))}." if fast_od else
                         "no overdamped case is faster."))
            L.append("")
    return L


def study_work_precision(output: str | Path = "report", fast: bool = False,
                         log: Callable[[str], None] = print,
                         results: str | Path | None = None) -> dict[str, Any]:
    """Study 1: error against wall time (two particles; 50-particle benchmarks).

    Parameters
    ----------
    output : path
        Report folder; the study writes into ``<output>/work_precision/``.
    fast : bool
        Tiny version (seconds): t <= 1e3 s for two particles, random50 at 98 s only.
    log : callable
        Progress messages.
    results : path, optional
        ``bench_overdamped.json`` or its folder, for the 500-particle part (default: the source
        tree's ``workflows/results``); the benchmark itself is never run here.

    Returns
    -------
    dict
        The summary also written to ``summary.json`` (slopes, ratios, convergence checks;
        ``layer500``: :func:`layer500_part`).
    """
    out = Path(output) / "work_precision"
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    two = _work_precision_two(out, fast, log)
    bench = _work_precision_benchmarks(out, fast, log)
    layer = layer500_part(results, out)
    log(f"work_precision: 500-particle layer: {layer['status']} ({layer['file']})")
    summary = {k: v for k, v in two.items() if k != "rows"}
    summary["benchmarks"] = {k: v for k, v in bench.items() if k != "rows"}
    summary["layer500"] = layer
    summary["fast"] = fast
    summary["seconds"] = time.perf_counter() - t0
    write_json(out / "summary.json", summary)
    (out / "section.md").write_text(_section_work_precision(two, bench, fast, layer))
    write_index(output)
    return summary


def _best(rows: Sequence[Mapping[str, Any]], series: str, T: float, key: str
          ) -> Mapping[str, Any] | None:
    sel = [r for r in rows if r["series"] == series and r["status"] == "ok" and r["time"] == T
           and isinstance(r.get(key), float) and math.isfinite(r[key])]
    return min(sel, key=lambda r: r["wall"]) if sel else None


def _err_cell(row: Mapping[str, Any]) -> str:
    """An explicit two-particle error, flagged when dt is past the stability bound at that time
    (the necks have grown: the run has gone unstable even if it has not blown up yet)."""
    txt = fmt(row["error"])
    if str(row.get("method")) == "explicit" and math.isfinite(float(row.get("dt", math.nan))):
        h = float(physics.two_particle_overlap(row["time"], TWO_H0_OVER_R * TWO_RADIUS,
                                               TWO_RADIUS))
        bound = physics.explicit_stable_dt(float(row["mass"]),
                                           physics.normal_viscosity(h, TWO_RADIUS), 2.0)
        if float(row["dt"]) > bound:
            txt += " (dt past bound)"
    return txt


def rewrite_work_precision_section(output: str | Path = "report") -> Path:
    """Rebuild ``work_precision/section.md`` from its CSV/JSON (no runs)."""
    out = Path(output) / "work_precision"
    summ = json.loads((out / "summary.json").read_text())
    two = dict(summ)
    two["rows"] = read_csv(out / "two_particles.csv")
    for key in ("slope_dt_rule", "slope_dt_overdamped"):
        two[key] = {float(k): v for k, v in summ[key].items()}
    bench = dict(summ["benchmarks"])
    bench["rows"] = read_csv(out / "benchmarks50.csv")
    (out / "section.md").write_text(_section_work_precision(two, bench, bool(summ["fast"]),
                                                            summ.get("layer500")))
    write_index(output)
    return out / "section.md"


def _section_work_precision(two: Mapping[str, Any], bench: Mapping[str, Any], fast: bool,
                            layer: Mapping[str, Any] | None = None) -> str:
    rows = two["rows"]
    times = two["times"]
    L = ["## Work-precision: explicit DEM against the overdamped integrator", ""]
    if fast:
        L += ["*Fast mode (tiny sizes): rerun `sinternet report work_precision` for the full "
              "study.*", ""]
    L += ["Two equal copper discs (R = 127 um, h0 = 1e-3 R) sinter freely from rest; the error is "
          "|h - h_exact| / h_exact against the closed form h^3 = h0^3 + 27 gamma Delta_b t/(4 R_p). "
          "Each point is one run; wall time is the time spent in LAMMPS `run`. "
          "Stability-rule mass: m = z c_n dt / (2 x 0.5) with c_n of the neck at the comparison "
          "time (`physics.mass_for_dt`, z = 2).", "",
          "![two particles](work_precision/two_particles_work_precision.png)", "",
          f"![mass order](work_precision/two_particles_mass_order.png)", "",
          f"- Error against mass at dt = {DTS[0]:g} s, t = {times[0]:g} s: log-log slope "
          f"**{two['slope_mass']:.3f}** (inertial lag ∝ m); measured / predicted lag "
          f"m h'/(2 c h) = {two['lag_ratio_min']:.2f} ... {two['lag_ratio_max']:.2f}.",
          "- Explicit with the stability-rule mass: error ∝ dt^p, p = " +
          ", ".join(f"{v:.2f} (t = {T:g} s)" for T, v in two["slope_dt_rule"].items()) +
          " - the mass, not the step, sets the error.",
          "- Overdamped with fixed dt: p = " +
          ", ".join(f"{v:.2f} (t = {T:g} s)" for T, v in two["slope_dt_overdamped"].items()) + ".",
          ""]
    hdr = ["series", "dt (s)", "mass (kg)", "A / tol"] + [f"error t={T:g}" for T in times] + \
        ["wall (s) at last t", "status"]
    keyset: dict[tuple, dict] = {}
    for r in rows:
        if r["series"] == "explicit, mass sweep":
            continue
        key = (r["series"], r.get("dt"), r.get("mass") if r["series"].startswith("explicit, fixed")
               else None, r.get("adaptive"), r.get("tol"))
        keyset.setdefault(key, {})[r["time"]] = r
    table = []
    for (series, dt, mass, A, tol), by_t in keyset.items():
        last = by_t[max(by_t)]
        am = "-" if series.startswith("explicit") else (f"A={A:g}" if A else f"tol={tol:g}")
        masses = sorted({r.get("mass") for r in by_t.values() if r.get("mass") is not None})
        mtxt = "by rule: " + ", ".join(fmt(m, 2) for m in masses) if "rule" in series else \
            (fmt(masses[0], 2) if masses else "-")
        table.append([series, fmt(dt), mtxt, am] +
                     [_err_cell(by_t[T]) if T in by_t and by_t[T]["status"] == "ok" else "-"
                      for T in times] + [fmt(last["wall"]), last["status"]])
    L += [md_table(hdr, table), ""]
    if two["unstable_runs"]:
        L += ["Unstable runs (not plotted): " + "; ".join(
            f"{u['series']} dt={u['dt']:g}: {u['status']} ({u['message']})"
            for u in two["unstable_runs"]) + ".", ""]
    L += ["### 50-particle benchmarks against a converged overdamped reference", "",
          "Reference: `fix sinter/overdamped` with a fixed small step (tol 1e-10); converged "
          "means halving its step changes it less than the smallest error plotted. "
          f"amin = {AMIN} in every run (new contacts). Errors: position |dx|/R (median, "
          "90th percentile, max over particles), RMS |dx| relative to the RMS displacement, the "
          "fraction of contacts present in only one of the two runs, the relative L2 norm of "
          "N_s on common contacts, the RMS difference of N_s over the sintering force F_s = 9/8 pi R "
          "gamma, and the relative error of the shrinkage 1 - Rg/Rg0. With the packings' equal "
          "initial necks the inertia-free contact forces nearly vanish (uniform contraction "
          "balances every neck: reference <|N_s|>/F_s is listed below), so the relative L2 of "
          "N_s is huge for any inertial run; RMS dN_s/F_s is the meaningful force error.", ""]
    brows = bench["rows"]
    for name, info in bench["info"].items():
        L += [f"**{name}** - reference <|N_s|>/F_s = "
              + ", ".join(f"{fmt(v)} (t = {float(T):g} s)" for T, v in info["ref_meanN_Fs"].items())
              + f"; reference: adaptive steps, A = {info.get('reference_adaptive', float('nan')):g} "
              f"({fmt(info['reference_wall'])} s wall); fixed mass {fmt(info['fixed_mass'], 2)} kg "
              f"(the stability rule for dt = {max(DTS):g} s at the last time)."]
        conv_rows = [[f"{float(T):g}", fmt(c["pos_rms_rel"]), fmt(c["pos_max"]),
                      fmt(c["N_rms_Fs"]), fmt(c["contacts_differ"])]
                     for T, c in info["convergence"].items()]
        L += ["", "Convergence check (reference A vs 2 A):", "",
              md_table(["t (s)", "RMS rel", "max |dx|/R", "RMS dN_s/F_s", "contacts differ"],
                       conv_rows),
              ""]
        for key in ("pos_rms_rel", "N_rms_Fs"):
            L += [f"![{name} {key}](work_precision/{name}_work_precision_{key}.png)", ""]
        hdr = ["series", "dt", "A / tol", "t (s)", "median |dx|/R", "p90", "max", "RMS rel",
               "contacts differ", "N_s L2", "RMS dN_s/F_s", "shrinkage err", "wall (s)"]
        tab = []
        for r in brows:
            if r["benchmark"] != name or r["status"] != "ok":
                continue
            am = "-" if r["series"].startswith("explicit") else (
                f"A={r['adaptive']:g}" if r.get("adaptive") else f"tol={r['tol']:g}")
            tab.append([r["series"], fmt(r.get("dt")), am, f"{r['time']:g}", fmt(r["pos_median"]),
                        fmt(r["pos_p90"]), fmt(r["pos_max"]), fmt(r["pos_rms_rel"]),
                        fmt(r["contacts_differ"]), fmt(r["N_l2"]), fmt(r["N_rms_Fs"]),
                        fmt(r["shrinkage_err"]),
                        fmt(r["wall"])])
        L += [md_table(hdr, tab), ""]
        bad = [r for r in brows if r["benchmark"] == name and r["status"] != "ok"]
        if bad:
            L += ["Failed runs: " + "; ".join(f"{r['series']} dt={fmt(r.get('dt'))}: "
                                             f"{r['status']} ({r.get('message', '')})"
                                             for r in bad) + ".", ""]
    if layer is not None:
        L += _section_layer500(layer)
    return "\n".join(L) + "\n"
