"""Study ``features``: cost and effect of the tangential term, of rotations and of 3D."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from sinternet.physics import COPPER
from sinternet_studies.common import (
    AMIN,
    benchmark_packing,
    fmt,
    frame_errors,
    md_table,
    neck_scale,
    reference_run,
    rule_mass,
    simulate,
    write_csv,
    write_json,
)
from sinternet_studies.index import write_index


def study_features(
    output: str | Path = "report", fast: bool = False, log: Callable[[str], None] = print
) -> dict[str, Any]:
    """Study 4: cost and effect of the tangential term, of rotations and of 3D.

    The random 50-particle benchmark, explicit DEM at dt = 0.1 s with the stability-rule mass,
    to T (98 s fast, 1e3 s full). The baseline (eta = 0.001, rotations, 2D) is compared with
    eta = 0, with ``fix nve`` (no rotations), and with the same spheres in 3D; also the
    overdamped integrator with eta = 0.001 vs 0.

    Returns
    -------
    dict
        Rows with wall time and differences from the baseline.
    """
    out = Path(output) / "features"
    out.mkdir(parents=True, exist_ok=True)
    T = 98.0 if fast else 1e3
    dt = 0.1
    pk = benchmark_packing("random50")
    x, r = pk.positions, pk.radii
    R = float(r.mean())
    ref = reference_run(x, r, [T], 2e-3)
    c, z = neck_scale(ref.at(T), R)
    mass = rule_mass(dt, c, z)
    variants = [
        ("baseline: eta 0.001, rotations, 2D", {}),
        ("eta = 0", {"eta": 0.0}),
        ("no rotations (fix nve)", {"rotations": False}),
        ("3D (same spheres, no enforce2d)", {"dim": 3}),
    ]
    rows = []
    base = None
    for name, kw in variants:
        reps = []
        for _ in range(1 if fast else 3):
            reps.append(simulate(x, r, mass=mass, dt=dt, times=[T], amin=AMIN, checks=2, **kw))
        res = min(reps, key=lambda q: q.wall)
        if not res.ok:
            rows.append(
                {
                    "variant": name,
                    "integrator": "explicit",
                    "status": res.status,
                    "message": res.message,
                }
            )
            continue
        s = res.at(T)
        base = base or s
        e = frame_errors(s, base, x, R)
        rows.append(
            {
                "variant": name,
                "integrator": "explicit",
                "status": "ok",
                "wall": res.wall,
                "wall_rel": res.wall / rows[0]["wall"] if rows else 1.0,
                "pos_max_vs_base": e["pos_max"],
                "pos_rms_rel_vs_base": e["pos_rms_rel"],
                "N_l2_vs_base": e["N_l2"],
                "contacts_differ": e["contacts_differ"],
            }
        )
    rows += _overdamped_rows(x, r, R, T, dt)
    write_csv(out / "features.csv", rows)
    summary = {"T": T, "mass": mass, "rows": rows, "fast": fast}
    write_json(out / "summary.json", summary)
    (out / "section.md").write_text(_section_features(rows, dt, mass, T, fast))
    write_index(output)
    log("features done")
    return summary


def _overdamped_rows(x, r, R: float, T: float, dt: float) -> list[dict[str, Any]]:
    """The overdamped integrator with eta = 0.001 (its baseline) and eta = 0."""
    rows = []
    od_base = None
    for name, eta in (("overdamped, eta 0.001", COPPER.eta), ("overdamped, eta = 0", 0.0)):
        res = simulate(
            x,
            r,
            mass=1.0,
            dt=dt,
            times=[T],
            integrator="overdamped",
            od={"tol": 1e-8},
            amin=AMIN,
            eta=eta,
            checks=1,
        )
        if not res.ok:
            rows.append(
                {
                    "variant": name,
                    "integrator": "overdamped",
                    "status": res.status,
                    "message": res.message,
                }
            )
            continue
        s = res.at(T)
        od_base = od_base or (s, res.wall)
        e = frame_errors(s, od_base[0], x, R)
        rows.append(
            {
                "variant": name,
                "integrator": "overdamped",
                "status": "ok",
                "wall": res.wall,
                "wall_rel": res.wall / od_base[1],
                "pos_max_vs_base": e["pos_max"],
                "pos_rms_rel_vs_base": e["pos_rms_rel"],
                "N_rms_Fs_vs_base": e["N_rms_Fs"],
                "contacts_differ": e["contacts_differ"],
            }
        )
    return rows


def _section_features(
    rows: list[dict[str, Any]], dt: float, mass: float, T: float, fast: bool
) -> str:
    """The report section of the study: the table of the variants."""
    L = [
        "## Model features: what the scene needs",
        "",
        f"random50, explicit DEM and overdamped, dt = {dt:g} s, m = {fmt(mass, 2)} kg (stability rule, necks at T), "
        f"to T = {T:g} s; wall time of the `run` commands ({'1 repeat' if fast else 'best of 3'}"
        "); differences from the baseline run of the same integrator.",
        "",
        md_table(
            [
                "variant",
                "integrator",
                "wall (s)",
                "cost vs baseline",
                "max |dx|/R",
                "RMS |dx| rel.",
                "N_s rel. L2",
                "contacts differ",
                "status",
            ],
            [
                [
                    q["variant"],
                    q["integrator"],
                    fmt(q.get("wall")),
                    fmt(q.get("wall_rel")),
                    fmt(q.get("pos_max_vs_base")),
                    fmt(q.get("pos_rms_rel_vs_base")),
                    fmt(q.get("N_l2_vs_base")),
                    fmt(q.get("contacts_differ")),
                    q["status"],
                ]
                for q in rows
            ],
        ),
        "",
        "A feature whose removal changes positions by much less than the explicit-vs-"
        "overdamped difference (work-precision section) is not needed by this scene.",
        "",
    ]
    return "\n".join(L) + "\n"
