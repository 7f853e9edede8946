"""The 50-particle part of study ``work_precision``: the random and regular benchmarks.

Explicit DEM (stability-rule and fixed masses) and the overdamped integrator (fixed steps, step
controls, tolerances) against a converged adaptive overdamped reference.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sinternet import physics
from sinternet_studies.common import (
    AMIN,
    SimResult,
    benchmark_packing,
    fmt,
    frame_errors,
    md_table,
    neck_scale,
    rule_mass,
    simulate,
    write_csv,
)
from sinternet_studies.work_precision_two import DTS, wp_figure


def _benchmark_runs(
    name: str, times: Sequence[float], fast: bool, log: Callable[[str], None], max_steps: float
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Every run of benchmark ``name`` against its reference: rows, and the reference's info."""
    pk = benchmark_packing(name)
    x, r = pk.positions, pk.radii
    R = float(r.mean())
    # adaptive overdamped reference: the step resolves every contact event (a fixed step does
    # not: gaps of the packing close within the first seconds, and a new contact formed a
    # step late moves its particles by ~1e-2 R -- measured: fixed dt 0.02 vs 0.01 s differ by
    # 0.3 of the RMS displacement at 98 s, adaptive 0.004 vs 0.002 by 3e-4)
    a_ref = 0.0005 if fast else 0.00025
    dt_ref = float("nan")
    ref, half = (
        simulate(
            x,
            r,
            mass=1.0,
            dt=1e-3,
            times=list(times),
            integrator="overdamped",
            od={"tol": 1e-10, "adaptive": a, "hfloor": 1e-3},
            amin=AMIN,
            checks=1,
        )
        for a in (2 * a_ref, a_ref)
    )
    if not (ref.ok and half.ok):
        raise RuntimeError(
            f"{name}: the overdamped reference failed: {ref.message or half.message}"
        )
    conv = {T: frame_errors(half.at(T), ref.at(T), x, R) for T in times}
    rows: list[dict[str, Any]] = []

    def record(series: str, res: SimResult, **kw: Any) -> None:
        for s in res.snapshots:
            T = min(times, key=lambda t: abs(t - s.time))
            rows.append(
                {
                    "benchmark": name,
                    "series": series,
                    **kw,
                    "time": T,
                    "status": "ok",
                    "wall": s.wall,
                    "steps": s.step,
                    **frame_errors(s, half.at(T), x, R),
                }
            )
        if not res.ok:
            rows.append(
                {
                    "benchmark": name,
                    "series": series,
                    **kw,
                    "time": max(times),
                    "status": res.status,
                    "wall": res.wall,
                    "steps": res.steps,
                    "message": res.message,
                }
            )

    c_end, z_end = neck_scale(half.at(max(times)), R)
    m_fixed = rule_mass(max(DTS), c_end, z_end)
    for T in times:
        c, z = neck_scale(half.at(T), R)
        for dt in DTS:
            if T / dt > max_steps:
                continue
            mass = rule_mass(dt, c, z)
            record(
                "explicit, stability-rule mass",
                simulate(x, r, mass=mass, dt=dt, times=[T], amin=AMIN, checks=5),
                dt=dt,
                mass=mass,
            )
    for dt in DTS:
        if max(times) / dt > max_steps:
            continue
        record(
            f"explicit, fixed m = {m_fixed:.2g} kg",
            simulate(x, r, mass=m_fixed, dt=dt, times=list(times), amin=AMIN, checks=5),
            dt=dt,
            mass=m_fixed,
        )
    log(f"{name}: explicit runs done")
    _overdamped_runs(record, x, r, times)
    log(f"{name}: overdamped runs done")
    info = {
        "reference_dt": dt_ref,
        "reference_adaptive": a_ref,
        "reference_wall": half.wall,
        "convergence": {str(T): conv[T] for T in times},
        "fixed_mass": m_fixed,
        "c_max_end": c_end,
        "z_max_end": z_end,
        "ref_meanN_Fs": {
            str(T): float(np.mean(np.abs(half.at(T).N_s))) / physics.sintering_force(R)
            for T in times
        },
    }
    return rows, info


def _overdamped_runs(record: Callable[..., None], x, r, times: Sequence[float]) -> None:
    """The overdamped runs of a benchmark, each passed to ``record``: fixed steps, step
    controls and CG tolerances."""
    for dt in DTS[1:]:
        record(
            "overdamped, fixed dt",
            simulate(
                x,
                r,
                mass=1.0,
                dt=dt,
                times=list(times),
                integrator="overdamped",
                od={"tol": 1e-8},
                amin=AMIN,
                checks=1,
            ),
            dt=dt,
            adaptive=0.0,
            tol=1e-8,
        )
    for A in (0.1, 0.03, 0.01):
        record(
            "overdamped, adaptive",
            simulate(
                x,
                r,
                mass=1.0,
                dt=1e-3,
                times=list(times),
                integrator="overdamped",
                od={"tol": 1e-8, "adaptive": A},
                amin=AMIN,
                checks=1,
            ),
            dt=float("nan"),
            adaptive=A,
            tol=1e-8,
        )
    for tol in (1e-3, 1e-5):
        record(
            "overdamped, tolerance",
            simulate(
                x,
                r,
                mass=1.0,
                dt=1.0,
                times=list(times),
                integrator="overdamped",
                od={"tol": tol},
                amin=AMIN,
                checks=1,
            ),
            dt=1.0,
            adaptive=0.0,
            tol=tol,
        )


def work_precision_benchmarks(out: Path, fast: bool, log: Callable[[str], None]) -> dict[str, Any]:
    """Run the 50-particle part, write its CSV and figures; returns its summary with ``rows``."""
    times = (98.0,) if fast else (98.0, 1e3, 1e4)
    names = ("random50",) if fast else ("random50", "regular50")
    max_steps = 2e4 if fast else 1.1e6
    all_rows, infos, figs = [], {}, []
    for name in names:
        rows, info = _benchmark_runs(name, times, fast, log, max_steps)
        all_rows += rows
        infos[name] = info
        for key, lab in (
            ("pos_rms_rel", "RMS |dx| / RMS displacement"),
            ("N_rms_Fs", "RMS dN_s / sintering force"),
        ):
            figs.append(
                wp_figure(
                    rows, times, key, out / f"{name}_work_precision_{key}.png", name, lab
                ).name
            )
    write_csv(out / "benchmarks50.csv", all_rows)
    return {"rows": all_rows, "times": list(times), "info": infos, "figures": figs}


def section_benchmarks(bench: Mapping[str, Any]) -> list[str]:
    """The 50-particle part of the section (Markdown lines).

    Parameters
    ----------
    bench : mapping
        :func:`work_precision_benchmarks` (or the same rebuilt from its CSV/JSON).

    Returns
    -------
    list of str
    """
    L = [
        "### 50-particle benchmarks against a converged overdamped reference",
        "",
        "Reference: `fix sinter/overdamped` with a fixed small step (tol 1e-10); converged "
        "means halving its step changes it less than the smallest error plotted. "
        f"amin = {AMIN} in every run (new contacts). Errors: position |dx|/R (median, "
        "90th percentile, max over particles), RMS |dx| relative to the RMS displacement, the "
        "fraction of contacts present in only one of the two runs, the relative L2 norm of "
        "N_s on common contacts, the RMS difference of N_s over the sintering force F_s = 9/8 pi R "
        "gamma, and the relative error of the shrinkage 1 - Rg/Rg0. With the packings' equal "
        "initial necks the inertia-free contact forces nearly vanish (uniform contraction "
        "balances every neck: reference <|N_s|>/F_s is listed below), so the relative L2 of "
        "N_s is huge for any inertial run; RMS dN_s/F_s is the meaningful force error.",
        "",
    ]
    brows = bench["rows"]
    for name, info in bench["info"].items():
        L += [
            f"**{name}** - reference <|N_s|>/F_s = "
            + ", ".join(f"{fmt(v)} (t = {float(T):g} s)" for T, v in info["ref_meanN_Fs"].items())
            + f"; reference: adaptive steps, A = {info.get('reference_adaptive', float('nan')):g} "
            f"({fmt(info['reference_wall'])} s wall); fixed mass {fmt(info['fixed_mass'], 2)} kg "
            f"(the stability rule for dt = {max(DTS):g} s at the last time)."
        ]
        conv_rows = [
            [
                f"{float(T):g}",
                fmt(c["pos_rms_rel"]),
                fmt(c["pos_max"]),
                fmt(c["N_rms_Fs"]),
                fmt(c["contacts_differ"]),
            ]
            for T, c in info["convergence"].items()
        ]
        L += [
            "",
            "Convergence check (reference A vs 2 A):",
            "",
            md_table(
                ["t (s)", "RMS rel", "max |dx|/R", "RMS dN_s/F_s", "contacts differ"], conv_rows
            ),
            "",
        ]
        for key in ("pos_rms_rel", "N_rms_Fs"):
            L += [f"![{name} {key}](work_precision/{name}_work_precision_{key}.png)", ""]
        hdr = [
            "series",
            "dt",
            "A / tol",
            "t (s)",
            "median |dx|/R",
            "p90",
            "max",
            "RMS rel",
            "contacts differ",
            "N_s L2",
            "RMS dN_s/F_s",
            "shrinkage err",
            "wall (s)",
        ]
        tab = []
        for r in brows:
            if r["benchmark"] != name or r["status"] != "ok":
                continue
            am = (
                "-"
                if r["series"].startswith("explicit")
                else (f"A={r['adaptive']:g}" if r.get("adaptive") else f"tol={r['tol']:g}")
            )
            tab.append(
                [
                    r["series"],
                    fmt(r.get("dt")),
                    am,
                    f"{r['time']:g}",
                    fmt(r["pos_median"]),
                    fmt(r["pos_p90"]),
                    fmt(r["pos_max"]),
                    fmt(r["pos_rms_rel"]),
                    fmt(r["contacts_differ"]),
                    fmt(r["N_l2"]),
                    fmt(r["N_rms_Fs"]),
                    fmt(r["shrinkage_err"]),
                    fmt(r["wall"]),
                ]
            )
        L += [md_table(hdr, tab), ""]
        bad = [r for r in brows if r["benchmark"] == name and r["status"] != "ok"]
        if bad:
            L += [
                "Failed runs: "
                + "; ".join(
                    f"{r['series']} dt={fmt(r.get('dt'))}: {r['status']} ({r.get('message', '')})"
                    for r in bad
                )
                + ".",
                "",
            ]
    return L
