"""Section (e) of study ``performance``: overdamped against explicit DEM.

From ``bench_overdamped*.json``: time to solution and error of every case, as ratios to the
explicit case of the same benchmark run, and whether the integrator meets its goal
(:data:`GOAL_ERROR` in :data:`GOAL_WALL`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from sinternet_studies.common import count_cell, fmt, md_table
from sinternet_studies.results import BenchmarkLayoutError, need, positive

#: The goal of the overdamped integrator: RMS error <= this fraction of the RMS displacement ...
GOAL_ERROR = 0.01
#: ... in <= this fraction of the explicit wall time.
GOAL_WALL = 0.1


def _kind(case: str) -> int:
    """Sort key of a case of bench_overdamped: explicit, overdamped, then the references."""
    if case.startswith("explicit"):
        return 0
    if case.startswith("reference"):
        return 2
    return 1


def overdamped_rows(
    data: Mapping[str, Any], where: str = "bench_overdamped.json"
) -> list[dict[str, Any]]:
    """Time-to-solution and error of every case of each run, as ratios to its explicit case.

    Parameters
    ----------
    data : mapping
        The parsed ``bench_overdamped*.json``: ``{"runs": [{"tend_s", "ranks", "explicit":
        {...}, "<case>": {"integrator", "loop_seconds", "steps", "error": {...}}, ...}]}``;
        a case is any entry with a ``loop_seconds``.
    where : str
        Name of the file in error messages.

    Returns
    -------
    list of dict
        Per case: ``tend_s``, ``ranks``, ``case``, ``integrator``, ``wall_s``, ``wall_ratio``
        (wall time over that of the ``explicit`` case of the same run), ``steps``,
        ``cg_iterations``, ``err_rms`` (RMS |dx| over the RMS displacement against the
        reference; for the reference its own estimated error), ``err_median``, ``err_max``
        (|dx|/R), ``err_ratio`` (RMS error over that of the explicit case) and ``goal`` (True
        when an overdamped case has ``err_rms <= GOAL_ERROR`` and ``wall_ratio <= GOAL_WALL``;
        None for the other cases).

    Raises
    ------
    BenchmarkLayoutError
        When a run has no ``explicit`` case or a case lacks its wall time.
    """
    runs = need(data, "runs", where)
    if not isinstance(runs, list) or not runs:
        raise BenchmarkLayoutError(f"{where}: 'runs' is not a non-empty list")
    rows = []
    for k, run in enumerate(runs):
        w = f"{where} runs[{k}]"
        ex = need(run, "explicit", w)
        ex_wall = positive(ex, "loop_seconds", f"{w}.explicit")
        ex_err = (ex.get("error") or {}).get("rms_dx_over_rms_displacement")
        cases = [c for c, v in run.items() if isinstance(v, Mapping) and "loop_seconds" in v]
        for c in sorted(cases, key=lambda c: (_kind(c), run[c]["loop_seconds"])):
            v = run[c]
            wall = positive(v, "loop_seconds", f"{w}.{c}")
            err = v.get("error") or {}
            rms = err.get("rms_dx_over_rms_displacement", v.get("estimated_error_rms"))
            ratio = wall / ex_wall
            rows.append(
                {
                    "tend_s": run.get("tend_s"),
                    "ranks": run.get("ranks"),
                    "case": c,
                    "integrator": str(v.get("integrator", c)),
                    "wall_s": wall,
                    "wall_ratio": ratio,
                    "timings": len(v.get("loop_seconds_all") or [wall]),
                    "steps": v.get("steps"),
                    "cg_iterations": v.get("cg_iterations"),
                    "err_rms": rms,
                    "err_is_estimate": "error" not in v and rms is not None,
                    "err_median": err.get("median_dx_over_R"),
                    "err_max": err.get("max_dx_over_R"),
                    "err_ratio": rms / ex_err if rms is not None and ex_err else None,
                    "goal": (rms is not None and rms <= GOAL_ERROR and ratio <= GOAL_WALL)
                    if _kind(c) == 1
                    else None,
                }
            )
    return rows


def section_overdamped(
    name: str, data: Mapping[str, Any], rows: Sequence[Mapping[str, Any]]
) -> list[str]:
    """The Markdown of section (e) for one result file from :func:`overdamped_rows`."""
    pk = data.get("packing") or {}
    L = [
        f"From `{name}`"
        + (f" ({pk['n']} discs, {pk.get('method', '')})" if pk.get("n") else "")
        + (
            f"; explicit DEM at dt = {fmt(data['explicit_dt_s'])} s with m = "
            f"{fmt(data['explicit_mass_kg'], 2)} kg per disc"
            if data.get("explicit_dt_s")
            else ""
        )
        + ". Every case is a fresh LAMMPS process of the same benchmark run; wall time: LAMMPS "
        "loop time (the fastest of the timings recorded); ratios to the explicit case of the "
        "same run. Error: RMS |dx| over the RMS displacement against the converged "
        "overdamped reference (for the reference itself, its estimated own error), and "
        f"median / max |dx|/R. Goal of the integrator: <= {GOAL_ERROR:.0%} error in <= "
        f"{GOAL_WALL:g} of the explicit wall time.",
        "",
    ]
    for tend, ranks in dict.fromkeys((r["tend_s"], r["ranks"]) for r in rows):
        sel = [r for r in rows if r["tend_s"] == tend and r["ranks"] == ranks]
        L += [
            f"t = {fmt(tend)} s on {ranks} rank(s):",
            "",
            md_table(
                [
                    "case",
                    "integrator",
                    "wall (s)",
                    "wall : explicit",
                    "steps",
                    "CG iterations",
                    "RMS error",
                    "RMS error : explicit",
                    "median / max \\|dx\\|/R",
                    "goal met",
                ],
                [
                    [
                        r["case"],
                        r["integrator"],
                        fmt(r["wall_s"]),
                        fmt(r["wall_ratio"]),
                        count_cell(r["steps"]),
                        count_cell(r["cg_iterations"]),
                        fmt(r["err_rms"]) + (" (own, estimated)" if r["err_is_estimate"] else ""),
                        fmt(r["err_ratio"]),
                        f"{fmt(r['err_median'])} / {fmt(r['err_max'])}",
                        "-" if r["goal"] is None else fmt(bool(r["goal"])),
                    ]
                    for r in sel
                ],
            ),
            "",
        ]
        ex = next(r for r in sel if r["case"] == "explicit")
        od = [r for r in sel if _kind(r["case"]) == 1 and r["err_rms"] is not None]
        ok = [r for r in od if r["err_rms"] <= GOAL_ERROR]
        if ok:
            best = min(ok, key=lambda r: r["wall_s"])
            L.append(
                f"- Fastest overdamped case within {GOAL_ERROR:.0%} error: `{best['case']}` "
                f"in {fmt(best['wall_ratio'])} of the explicit wall time with "
                f"{fmt(best['err_rms'])} RMS error, against {fmt(ex['err_rms'])} for "
                f"explicit DEM ({fmt(1 / best['err_ratio']) if best['err_ratio'] else '-'}x "
                "smaller)."
            )
        met = [r["case"] for r in od if r["goal"]]
        L += [f"- Goal met by: {', '.join(met) if met else 'no case'}.", ""]
    return L
