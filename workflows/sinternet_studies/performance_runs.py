"""Sections (b)-(d) of study ``performance``: runs, packing and analysis.

(b) steps/s of the default run on 1 and 2 ranks and the parallel speed-up (``bench_run.json``);
(c) the packing time (``bench_packing.json``);
(d) analysis throughput and peak memory (``bench_analysis.json``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from sinternet_studies.common import count_cell, fmt, md_table, rate_cell
from sinternet_studies.results import BenchmarkLayoutError, need, positive


def run_rows(data: Mapping[str, Any], where: str = "bench_run.json") -> list[dict[str, Any]]:
    """Steps/s of the default run on each rank count and the speed-up over the fewest ranks.

    Parameters
    ----------
    data : mapping
        The parsed ``bench_run.json`` (``{"cases": [{"ranks", "steps", "wall_time_loop",
        "wall_time_command", "atoms"}, ...]}``).
    where : str
        Name of the file in error messages.

    Returns
    -------
    list of dict
        ``ranks``, ``atoms``, ``steps``, ``loop_s``, ``command_s``, ``steps_per_s`` (steps over
        the loop wall time), ``ns`` (wall ns per particle-step) and ``speedup`` (steps/s over
        those of the fewest-rank case), sorted by ranks.

    Raises
    ------
    BenchmarkLayoutError
        When a field is missing or not a positive number.
    """
    cases = need(data, "cases", where)
    if not isinstance(cases, list) or not cases:
        raise BenchmarkLayoutError(f"{where}: 'cases' is not a non-empty list")
    rows = []
    for k, c in enumerate(cases):
        w = f"{where} cases[{k}]"
        steps, loop = positive(c, "steps", w), positive(c, "wall_time_loop", w)
        atoms = positive(c, "atoms", w)
        rows.append(
            {
                "ranks": int(positive(c, "ranks", w)),
                "atoms": int(atoms),
                "steps": int(steps),
                "loop_s": loop,
                "command_s": positive(c, "wall_time_command", w),
                "steps_per_s": steps / loop,
                "ns": loop / (steps * atoms) * 1e9,
            }
        )
    rows.sort(key=lambda r: r["ranks"])
    for r in rows:
        r["speedup"] = r["steps_per_s"] / rows[0]["steps_per_s"]
    return rows


def section_run(data: Mapping[str, Any], rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The Markdown of section (b) from :func:`run_rows`."""
    ctx = [f"{k} {data[k]}" for k in ("preset", "data", "cpus", "date") if data.get(k)]
    load = data.get("load_average_after")
    if isinstance(load, list) and load:
        ctx.append("load average after the runs " + ", ".join(fmt(float(v), 2) for v in load))
    L = [
        "`sinternet run` of the same data file on each rank count (`mpiexec -n NP`); steps/s of "
        "the run loop, and the wall time of the whole command (start-up and set-up included). "
        + (f"Recorded: {'; '.join(ctx)}." if ctx else ""),
        "",
        md_table(
            [
                "ranks",
                "discs",
                "steps",
                "loop wall (s)",
                "steps/s",
                "ns / particle-step",
                "whole command (s)",
                f"speed-up over {rows[0]['ranks']} rank",
            ],
            [
                [
                    str(r["ranks"]),
                    str(r["atoms"]),
                    str(r["steps"]),
                    fmt(r["loop_s"]),
                    rate_cell(r["steps_per_s"]),
                    fmt(r["ns"]),
                    fmt(r["command_s"]),
                    fmt(r["speedup"]),
                ]
                for r in rows
            ],
        ),
        "",
    ]
    if len(rows) > 1:
        last = rows[-1]
        eff = last["speedup"] * rows[0]["ranks"] / last["ranks"]
        L += [
            f"- Parallel efficiency on {last['ranks']} ranks: {eff:.0%} ({last['atoms']} discs).",
            "",
        ]
    return L


def packing_rows(
    data: Mapping[str, Any], where: str = "bench_packing.json"
) -> list[dict[str, Any]]:
    """Wall time and figures of each packing case of ``bench_packing.json``.

    Parameters
    ----------
    data : mapping
        The parsed file (``{"cases": [{"n", "wall_seconds", ...}, ...]}``).
    where : str
        Name of the file in error messages.

    Returns
    -------
    list of dict
        ``n``, ``wall_s``, ``us_per_disc`` and, when recorded, ``jam_s``, ``neck_s``,
        ``area_fraction``, ``contacts``, ``coordination``, ``largest_cluster``, ``overlap_min``,
        ``overlap_max`` (in h0); sorted by n.

    Raises
    ------
    BenchmarkLayoutError
        When ``cases``, ``n`` or ``wall_seconds`` is missing.
    """
    cases = need(data, "cases", where)
    if not isinstance(cases, list) or not cases:
        raise BenchmarkLayoutError(f"{where}: 'cases' is not a non-empty list")
    rows = []
    for k, c in enumerate(cases):
        w = f"{where} cases[{k}]"
        n, wall = int(positive(c, "n", w)), positive(c, "wall_seconds", w)
        ov = c.get("overlap_over_h0") or {}
        rows.append(
            {
                "n": n,
                "wall_s": wall,
                "us_per_disc": wall / n * 1e6,
                "jam_s": c.get("jam_seconds"),
                "neck_s": c.get("neck_seconds"),
                "area_fraction": c.get("area_fraction"),
                "contacts": c.get("contacts"),
                "coordination": c.get("mean_coordination"),
                "largest_cluster": c.get("largest_cluster_fraction"),
                "overlap_min": ov.get("min"),
                "overlap_max": ov.get("max"),
            }
        )
    return sorted(rows, key=lambda r: r["n"])


def section_packing(data: Mapping[str, Any], rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The Markdown of section (c) from :func:`packing_rows`."""
    L = [
        "`sinternet.packing.random_packing` (the paper's layer scaled up at its area fraction, "
        "seed as recorded): wall time of jamming (FIRE) and of setting the necks.",
        "",
        md_table(
            [
                "discs",
                "wall (s)",
                "us per disc",
                "jamming (s)",
                "necks (s)",
                "area fraction",
                "contacts",
                "mean coordination",
                "largest cluster",
                "overlap / h0 (min - max)",
            ],
            [
                [
                    str(r["n"]),
                    fmt(r["wall_s"]),
                    rate_cell(r["us_per_disc"]),
                    fmt(r["jam_s"]),
                    fmt(r["neck_s"]),
                    fmt(r["area_fraction"]),
                    count_cell(r["contacts"]),
                    fmt(r["coordination"]),
                    fmt(r["largest_cluster"]),
                    f"{fmt(r['overlap_min'])} - {fmt(r['overlap_max'])}",
                ]
                for r in rows
            ],
        ),
        "",
    ]
    if len(rows) > 1 and rows[-1]["n"] > rows[0]["n"]:
        a, b = rows[0], rows[-1]
        p = math.log(b["wall_s"] / a["wall_s"]) / math.log(b["n"] / a["n"])
        L += [f"- From {a['n']} to {b['n']} discs the wall time grows as N^{p:.2f}.", ""]
    return L


def analysis_rows(
    data: Mapping[str, Any], where: str = "bench_analysis.json"
) -> list[dict[str, Any]]:
    """Frames/s and peak memory of each case of ``bench_analysis.json``.

    Parameters
    ----------
    data : mapping
        The parsed file (``{"results": [{"case", "frames", "particles", "seconds",
        "peak_rss_kb", "import_rss_kb", ...}, ...]}``).
    where : str
        Name of the file in error messages.

    Returns
    -------
    list of dict
        ``case``, ``frames``, ``particles``, ``contacts`` (mean per frame), ``seconds``,
        ``frames_per_s`` (frames over the wall time), ``particle_frames_per_s``,
        ``peak_mb``, ``import_mb`` (resident size after the imports), ``dump_mb``, ``h5_mb``,
        in file order.

    Raises
    ------
    BenchmarkLayoutError
        When a timing, a count or the memory is missing.
    """
    results = need(data, "results", where)
    if not isinstance(results, list) or not results:
        raise BenchmarkLayoutError(f"{where}: 'results' is not a non-empty list")
    rows = []
    for k, c in enumerate(results):
        w = f"{where} results[{k}]"
        frames, parts, sec = (
            positive(c, "frames", w),
            positive(c, "particles", w),
            positive(c, "seconds", w),
        )
        rows.append(
            {
                "case": str(c.get("case", k)),
                "frames": int(frames),
                "particles": int(parts),
                "contacts": c.get("mean_contacts"),
                "seconds": sec,
                "frames_per_s": frames / sec,
                "particle_frames_per_s": frames * parts / sec,
                "peak_mb": positive(c, "peak_rss_kb", w) / 1024,
                "import_mb": positive(c, "import_rss_kb", w) / 1024,
                "dump_mb": c["dump_bytes"] / 1e6 if c.get("dump_bytes") else None,
                "h5_mb": c["h5_bytes"] / 1e6 if c.get("h5_bytes") else None,
            }
        )
    return rows


def section_analysis(data: Mapping[str, Any], rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The Markdown of section (d) from :func:`analysis_rows`."""
    L = [
        "`sinternet analyze` of synthetic dumps in the format of `inputs/in.sinter`, each case "
        "in a fresh process: wall time, frames/s, peak resident memory (and the part that is "
        "the imports alone), sizes of the dump and of the HDF5 written.",
        "",
        md_table(
            [
                "case",
                "frames x discs",
                "contacts / frame",
                "wall (s)",
                "frames/s",
                "disc-frames/s",
                "peak memory (MB)",
                "of which imports (MB)",
                "dump (MB)",
                "HDF5 (MB)",
            ],
            [
                [
                    r["case"],
                    f"{r['frames']} x {r['particles']}",
                    rate_cell(r["contacts"]),
                    fmt(r["seconds"]),
                    fmt(r["frames_per_s"]),
                    rate_cell(r["particle_frames_per_s"]),
                    fmt(r["peak_mb"]),
                    fmt(r["import_mb"]),
                    fmt(r["dump_mb"]),
                    fmt(r["h5_mb"]),
                ]
                for r in rows
            ],
        ),
        "",
    ]
    for n in sorted({r["particles"] for r in rows}):
        same = sorted((r for r in rows if r["particles"] == n), key=lambda r: r["frames"])
        if len(same) > 1 and same[-1]["frames"] > same[0]["frames"]:
            a, b = same[0], same[-1]
            L.append(
                f"- {n} discs: memory above the imports {fmt(a['peak_mb'] - a['import_mb'])} "
                f"MB for {a['frames']} frames, {fmt(b['peak_mb'] - b['import_mb'])} MB for "
                f"{b['frames']} frames."
            )
    return L + [""]
