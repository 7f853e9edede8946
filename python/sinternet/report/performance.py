"""Study ``performance``: the benchmark results (``workflows/results/*.json``) as curated tables.

Every number is computed here from the raw timings the benchmarks recorded (loop times, step and
atom counts, memory), never copied from a derived field or typed in:

(a) pair throughput of ``sinter/coble`` against ``pair_style granular`` (``bench_pair.json``),
    their ratio, the wall time per particle-step as the system grows and the speed-up on more
    ranks, with a figure of the cost per particle-step against N;
(b) steps/s of the default run on 1 and 2 ranks and the parallel speed-up (``bench_run.json``);
(c) the packing time (``bench_packing.json``);
(d) analysis throughput and peak memory (``bench_analysis.json``);
(e) overdamped against explicit DEM, time-to-solution and error, as ratios to the explicit case
    of the same benchmark run (``bench_overdamped*.json``).

A missing result file is reported in its section with the command that writes it; JSON files of
no known benchmark are flattened into an appendix.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from sinternet.report.common import fmt, md_table, write_csv, write_json
from sinternet.report.index import write_index
from sinternet.report.results import BenchmarkLayoutError, need, positive, results_dir

#: The benchmarks tabulated here: name -> (file pattern in the results folder, command).
BENCHMARKS: dict[str, tuple[str, str]] = {
    "bench_pair": ("bench_pair.json", "python workflows/bench_pair.py"),
    "bench_run": ("bench_run.json", "python workflows/bench_run.py"),
    "bench_packing": ("bench_packing.json", "python workflows/bench_packing.py"),
    "bench_analysis": ("bench_analysis.json", "python workflows/bench_analysis.py"),
    "bench_overdamped": ("bench_overdamped*.json", "python workflows/bench_overdamped.py"),
}
#: Labels of the two pair styles of ``bench_pair.json`` (its keys -> the style names).
PAIR_STYLES = {"sinter": "sinter/coble", "granular": "granular"}
#: The goal of the overdamped integrator: RMS error <= this fraction of the RMS displacement ...
GOAL_ERROR = 0.01
#: ... in <= this fraction of the explicit wall time.
GOAL_WALL = 0.1


def _cell(v: Any) -> str:
    """A rate or time for a table cell: 3 significant digits, large values without exponent."""
    if isinstance(v, (int, float)) and math.isfinite(v) and abs(v) >= 1e4:
        return f"{float(f'{v:.3g}'):.0f}"
    return fmt(v)


def _int(v: Any) -> str:
    """A count for a table cell (``-`` when not recorded)."""
    return "-" if v is None else str(int(v))


# ---------------------------------------------------------------------------- (a) pair styles


def pair_rows(data: Mapping[str, Any], where: str = "bench_pair.json") -> list[dict[str, Any]]:
    """One row per (discs, ranks) of ``bench_pair.json``, recomputed from the raw timings.

    Parameters
    ----------
    data : mapping
        The parsed ``bench_pair.json`` (``{"results": [{"atoms", "ranks", "steps", "sinter":
        {...}, "granular": {...}}, ...]}``, each style with ``atoms``, ``steps``, ``loop_s`` and
        ``pair_s``).
    where : str
        Name of the file in error messages.

    Returns
    -------
    list of dict
        Per style ``<style>_Mps`` (Matom-step/s of the whole run loop), ``<style>_pair_Mps``
        (of the Pair section alone), ``<style>_ns`` (wall ns per particle-step), and
        ``ratio`` / ``ratio_pair``: the throughput of sinter/coble over that of granular
        (> 1: sinter/coble is faster); sorted by discs, then ranks.

    Raises
    ------
    BenchmarkLayoutError
        When a field is missing or not a positive number.
    """
    results = need(data, "results", where)
    if not isinstance(results, list) or not results:
        raise BenchmarkLayoutError(f"{where}: 'results' is not a non-empty list")
    rows = []
    for k, res in enumerate(results):
        w = f"{where} results[{k}]"
        row: dict[str, Any] = {"atoms": int(positive(res, "atoms", w)),
                               "ranks": int(positive(res, "ranks", w)),
                               "steps": int(positive(res, "steps", w))}
        for key in PAIR_STYLES:
            st = need(res, key, w)
            particle_steps = positive(st, "atoms", f"{w}.{key}") * positive(st, "steps", f"{w}.{key}")
            loop, pair = positive(st, "loop_s", f"{w}.{key}"), positive(st, "pair_s", f"{w}.{key}")
            row[f"{key}_loop_s"] = loop
            row[f"{key}_pair_s"] = pair
            row[f"{key}_Mps"] = particle_steps / loop / 1e6
            row[f"{key}_pair_Mps"] = particle_steps / pair / 1e6
            row[f"{key}_ns"] = loop / particle_steps * 1e9
        row["ratio"] = row["sinter_Mps"] / row["granular_Mps"]
        row["ratio_pair"] = row["sinter_pair_Mps"] / row["granular_pair_Mps"]
        rows.append(row)
    return sorted(rows, key=lambda r: (r["atoms"], r["ranks"]))


def pair_speedups(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Speed-up of each pair style on more ranks over its 1-rank (fewest-rank) run, per size.

    Parameters
    ----------
    rows : sequence of dict
        Output of :func:`pair_rows`.

    Returns
    -------
    list of dict
        ``atoms``, ``ranks``, ``base_ranks`` and per style ``<style>_speedup`` (throughput on
        ``ranks`` over throughput on ``base_ranks``), for every size with more than one rank
        count.
    """
    out = []
    for n in sorted({r["atoms"] for r in rows}):
        same = sorted((r for r in rows if r["atoms"] == n), key=lambda r: r["ranks"])
        base = same[0]
        for r in same[1:]:
            out.append({"atoms": n, "ranks": r["ranks"], "base_ranks": base["ranks"],
                        **{f"{k}_speedup": r[f"{k}_Mps"] / base[f"{k}_Mps"] for k in PAIR_STYLES}})
    return out


def pair_cost_figure(rows: Sequence[Mapping[str, Any]], path: Path) -> Path:
    """Wall time per particle-step against the number of discs (log x), per style and ranks.

    Parameters
    ----------
    rows : sequence of dict
        Output of :func:`pair_rows`.
    path : Path
        The PNG to write.

    Returns
    -------
    Path
        ``path``.
    """
    from sinternet import plots

    fig, ax = plots.plt.subplots(figsize=(6.0, 4.2))
    ranks = sorted({r["ranks"] for r in rows})
    styles = ("-", "--", ":", "-.")
    for c, (key, label) in enumerate(PAIR_STYLES.items()):
        for q, nr in enumerate(ranks):
            sel = sorted((r for r in rows if r["ranks"] == nr), key=lambda r: r["atoms"])
            ax.plot([r["atoms"] for r in sel], [r[f"{key}_ns"] for r in sel],
                    styles[q % len(styles)], marker="o", color=f"C{c}",
                    label=f"{label}, {nr} rank{'s' if nr > 1 else ''}")
    ax.set_xscale("log")
    ax.set_ylim(bottom=0)
    ax.set_xlabel("discs N")
    ax.set_ylabel("wall time per particle-step (ns)")
    ax.set_title("cost per particle-step as the system grows (bench_pair)", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    return plots.save(fig, path)


def _section_pair(rows: Sequence[Mapping[str, Any]], speedups: Sequence[Mapping[str, Any]],
                  figure: str | None) -> list[str]:
    L = ["Both styles on the same jittered triangular patch of discs in contact, same neighbor "
         "settings, `fix nve/sphere` + `fix enforce2d`, timed alternately in one run of the "
         "benchmark. Throughput: particle-steps per second of the run loop (LAMMPS 'Loop time'); "
         "ratio: throughput of sinter/coble over that of granular (> 1: sinter/coble is faster), "
         "for the whole loop and for the Pair section alone.", "",
         md_table(["discs", "ranks", "steps", "sinter/coble (Matom-step/s)",
                   "granular (Matom-step/s)", "ratio sinter/coble : granular",
                   "ratio, Pair section only", "sinter/coble (ns / particle-step)",
                   "granular (ns / particle-step)"],
                  [[str(r["atoms"]), str(r["ranks"]), str(r["steps"]), fmt(r["sinter_Mps"]),
                    fmt(r["granular_Mps"]), fmt(r["ratio"]), fmt(r["ratio_pair"]),
                    fmt(r["sinter_ns"]), fmt(r["granular_ns"])] for r in rows]), ""]
    ranks = sorted({r["ranks"] for r in rows})
    sizes = sorted({r["atoms"] for r in rows})
    by = {(r["atoms"], r["ranks"]): r for r in rows}
    hdr = ["discs"] + [f"{PAIR_STYLES[k]}, {nr} rank{'s' if nr > 1 else ''} (ns)"
                       for k in PAIR_STYLES for nr in ranks]
    sp = {(s["atoms"], s["ranks"]): s for s in speedups}
    extra = sorted({s["ranks"] for s in speedups})
    hdr += [f"{PAIR_STYLES[k]} speed-up {nr} : {ranks[0]} rank" for k in PAIR_STYLES
            for nr in extra]
    tab = []
    for n in sizes:
        cells = [str(n)] + [fmt(by[(n, nr)][f"{k}_ns"]) if (n, nr) in by else "-"
                            for k in PAIR_STYLES for nr in ranks]
        cells += [fmt(sp[(n, nr)][f"{k}_speedup"]) if (n, nr) in sp else "-"
                  for k in PAIR_STYLES for nr in extra]
        tab.append(cells)
    L += ["Wall time per particle-step as the system grows (lower is better; flat means the "
          "cost is linear in N):", "", md_table(hdr, tab), ""]
    lo, hi = sizes[0], sizes[-1]
    if lo != hi:
        for k, label in PAIR_STYLES.items():
            a, b = by.get((lo, ranks[0])), by.get((hi, ranks[0]))
            if a and b:
                L.append(f"- {label} on {ranks[0]} rank: {fmt(a[f'{k}_ns'])} ns per particle-step "
                         f"at {lo} discs, {fmt(b[f'{k}_ns'])} ns at {hi} "
                         f"({fmt(b[f'{k}_ns'] / a[f'{k}_ns'])}x).")
        L.append("")
    if figure:
        L += [f"![cost per particle-step](performance/{figure})", ""]
    return L


# ---------------------------------------------------------------------------- (b) runs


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
        rows.append({"ranks": int(positive(c, "ranks", w)), "atoms": int(atoms), "steps": int(steps),
                     "loop_s": loop, "command_s": positive(c, "wall_time_command", w),
                     "steps_per_s": steps / loop, "ns": loop / (steps * atoms) * 1e9})
    rows.sort(key=lambda r: r["ranks"])
    for r in rows:
        r["speedup"] = r["steps_per_s"] / rows[0]["steps_per_s"]
    return rows


def _section_run(data: Mapping[str, Any], rows: Sequence[Mapping[str, Any]]) -> list[str]:
    ctx = [f"{k} {data[k]}" for k in ("preset", "data", "cpus", "date") if data.get(k)]
    load = data.get("load_average_after")
    if isinstance(load, list) and load:
        ctx.append("load average after the runs " + ", ".join(fmt(float(v), 2) for v in load))
    L = ["`sinternet run` of the same data file on each rank count (`mpiexec -n NP`); steps/s of "
         "the run loop, and the wall time of the whole command (start-up and set-up included). "
         + (f"Recorded: {'; '.join(ctx)}." if ctx else ""), "",
         md_table(["ranks", "discs", "steps", "loop wall (s)", "steps/s", "ns / particle-step",
                   "whole command (s)", f"speed-up over {rows[0]['ranks']} rank"],
                  [[str(r["ranks"]), str(r["atoms"]), str(r["steps"]), fmt(r["loop_s"]),
                    _cell(r["steps_per_s"]), fmt(r["ns"]), fmt(r["command_s"]), fmt(r["speedup"])]
                   for r in rows]), ""]
    if len(rows) > 1:
        last = rows[-1]
        eff = last["speedup"] * rows[0]["ranks"] / last["ranks"]
        L += [f"- Parallel efficiency on {last['ranks']} ranks: {eff:.0%} "
              f"({last['atoms']} discs).", ""]
    return L


# ---------------------------------------------------------------------------- (c) packing


def packing_rows(data: Mapping[str, Any], where: str = "bench_packing.json"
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
        rows.append({"n": n, "wall_s": wall, "us_per_disc": wall / n * 1e6,
                     "jam_s": c.get("jam_seconds"), "neck_s": c.get("neck_seconds"),
                     "area_fraction": c.get("area_fraction"), "contacts": c.get("contacts"),
                     "coordination": c.get("mean_coordination"),
                     "largest_cluster": c.get("largest_cluster_fraction"),
                     "overlap_min": ov.get("min"), "overlap_max": ov.get("max")})
    return sorted(rows, key=lambda r: r["n"])


def _section_packing(data: Mapping[str, Any], rows: Sequence[Mapping[str, Any]]) -> list[str]:
    L = ["`sinternet.packing.random_packing` (the paper's layer scaled up at its area fraction, "
         "seed as recorded): wall time of jamming (FIRE) and of setting the necks.", "",
         md_table(["discs", "wall (s)", "us per disc", "jamming (s)", "necks (s)",
                   "area fraction", "contacts", "mean coordination", "largest cluster",
                   "overlap / h0 (min - max)"],
                  [[str(r["n"]), fmt(r["wall_s"]), _cell(r["us_per_disc"]), fmt(r["jam_s"]),
                    fmt(r["neck_s"]), fmt(r["area_fraction"]), _int(r["contacts"]),
                    fmt(r["coordination"]), fmt(r["largest_cluster"]),
                    f"{fmt(r['overlap_min'])} - {fmt(r['overlap_max'])}"] for r in rows]), ""]
    if len(rows) > 1 and rows[-1]["n"] > rows[0]["n"]:
        a, b = rows[0], rows[-1]
        p = math.log(b["wall_s"] / a["wall_s"]) / math.log(b["n"] / a["n"])
        L += [f"- From {a['n']} to {b['n']} discs the wall time grows as N^{p:.2f}.", ""]
    return L


# ---------------------------------------------------------------------------- (d) analysis


def analysis_rows(data: Mapping[str, Any], where: str = "bench_analysis.json"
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
        frames, parts, sec = positive(c, "frames", w), positive(c, "particles", w), positive(c, "seconds", w)
        rows.append({"case": str(c.get("case", k)), "frames": int(frames), "particles": int(parts),
                     "contacts": c.get("mean_contacts"), "seconds": sec,
                     "frames_per_s": frames / sec, "particle_frames_per_s": frames * parts / sec,
                     "peak_mb": positive(c, "peak_rss_kb", w) / 1024,
                     "import_mb": positive(c, "import_rss_kb", w) / 1024,
                     "dump_mb": c["dump_bytes"] / 1e6 if c.get("dump_bytes") else None,
                     "h5_mb": c["h5_bytes"] / 1e6 if c.get("h5_bytes") else None})
    return rows


def _section_analysis(data: Mapping[str, Any], rows: Sequence[Mapping[str, Any]]) -> list[str]:
    L = ["`sinternet analyze` of synthetic dumps in the format of `inputs/in.sinter`, each case "
         "in a fresh process: wall time, frames/s, peak resident memory (and the part that is "
         "the imports alone), sizes of the dump and of the HDF5 written.", "",
         md_table(["case", "frames x discs", "contacts / frame", "wall (s)", "frames/s",
                   "disc-frames/s", "peak memory (MB)", "of which imports (MB)", "dump (MB)",
                   "HDF5 (MB)"],
                  [[r["case"], f"{r['frames']} x {r['particles']}", _cell(r["contacts"]),
                    fmt(r["seconds"]), fmt(r["frames_per_s"]), _cell(r["particle_frames_per_s"]),
                    fmt(r["peak_mb"]), fmt(r["import_mb"]), fmt(r["dump_mb"]), fmt(r["h5_mb"])]
                   for r in rows]), ""]
    for n in sorted({r["particles"] for r in rows}):
        same = sorted((r for r in rows if r["particles"] == n), key=lambda r: r["frames"])
        if len(same) > 1 and same[-1]["frames"] > same[0]["frames"]:
            a, b = same[0], same[-1]
            L.append(f"- {n} discs: memory above the imports {fmt(a['peak_mb'] - a['import_mb'])} "
                     f"MB for {a['frames']} frames, {fmt(b['peak_mb'] - b['import_mb'])} MB for "
                     f"{b['frames']} frames.")
    return L + [""]


# ---------------------------------------------------------------------------- (e) overdamped


def _kind(case: str) -> int:
    """Sort key of a case of bench_overdamped: explicit, overdamped, then the references."""
    if case.startswith("explicit"):
        return 0
    if case.startswith("reference"):
        return 2
    return 1


def overdamped_rows(data: Mapping[str, Any], where: str = "bench_overdamped.json"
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
            rows.append({
                "tend_s": run.get("tend_s"), "ranks": run.get("ranks"), "case": c,
                "integrator": str(v.get("integrator", c)), "wall_s": wall, "wall_ratio": ratio,
                "timings": len(v.get("loop_seconds_all") or [wall]), "steps": v.get("steps"),
                "cg_iterations": v.get("cg_iterations"), "err_rms": rms,
                "err_is_estimate": "error" not in v and rms is not None,
                "err_median": err.get("median_dx_over_R"), "err_max": err.get("max_dx_over_R"),
                "err_ratio": rms / ex_err if rms is not None and ex_err else None,
                "goal": (rms is not None and rms <= GOAL_ERROR and ratio <= GOAL_WALL)
                if _kind(c) == 1 else None})
    return rows


def _section_overdamped(name: str, data: Mapping[str, Any], rows: Sequence[Mapping[str, Any]]
                        ) -> list[str]:
    pk = data.get("packing") or {}
    L = [f"From `{name}`" + (f" ({pk['n']} discs, {pk.get('method', '')})" if pk.get("n") else "")
         + (f"; explicit DEM at dt = {fmt(data['explicit_dt_s'])} s with m = "
            f"{fmt(data['explicit_mass_kg'], 2)} kg per disc" if data.get("explicit_dt_s") else "")
         + ". Every case is a fresh LAMMPS process of the same benchmark run; wall time: LAMMPS "
           "loop time (the fastest of the timings recorded); ratios to the explicit case of the "
           "same run. Error: RMS |dx| over the RMS displacement against the converged "
           "overdamped reference (for the reference itself, its estimated own error), and "
           f"median / max |dx|/R. Goal of the integrator: <= {GOAL_ERROR:.0%} error in <= "
           f"{GOAL_WALL:g} of the explicit wall time.", ""]
    for tend, ranks in dict.fromkeys((r["tend_s"], r["ranks"]) for r in rows):
        sel = [r for r in rows if r["tend_s"] == tend and r["ranks"] == ranks]
        L += [f"t = {fmt(tend)} s on {ranks} rank(s):", "",
              md_table(["case", "integrator", "wall (s)", "wall : explicit", "steps",
                        "CG iterations", "RMS error", "RMS error : explicit",
                        "median / max \\|dx\\|/R", "goal met"],
                       [[r["case"], r["integrator"], fmt(r["wall_s"]), fmt(r["wall_ratio"]),
                         _int(r["steps"]), _int(r["cg_iterations"]),
                         fmt(r["err_rms"]) + (" (own, estimated)" if r["err_is_estimate"] else ""),
                         fmt(r["err_ratio"]), f"{fmt(r['err_median'])} / {fmt(r['err_max'])}",
                         "-" if r["goal"] is None else fmt(bool(r["goal"]))] for r in sel]), ""]
        ex = next(r for r in sel if r["case"] == "explicit")
        od = [r for r in sel if _kind(r["case"]) == 1 and r["err_rms"] is not None]
        ok = [r for r in od if r["err_rms"] <= GOAL_ERROR]
        if ok:
            best = min(ok, key=lambda r: r["wall_s"])
            L.append(f"- Fastest overdamped case within {GOAL_ERROR:.0%} error: `{best['case']}` "
                     f"in {fmt(best['wall_ratio'])} of the explicit wall time with "
                     f"{fmt(best['err_rms'])} RMS error, against {fmt(ex['err_rms'])} for "
                     f"explicit DEM ({fmt(1 / best['err_ratio']) if best['err_ratio'] else '-'}x "
                     "smaller).")
        met = [r["case"] for r in od if r["goal"]]
        L += [f"- Goal met by: {', '.join(met) if met else 'no case'}.", ""]
    return L


# ---------------------------------------------------------------------------- the study


def _flatten_records(data: Any) -> list[dict[str, Any]]:
    """Rows of a benchmark JSON: its list of results, nested dicts flattened with dots."""
    def flat(d: Mapping, prefix: str = "") -> dict[str, Any]:
        o: dict[str, Any] = {}
        for k, v in d.items():
            if isinstance(v, Mapping):
                o.update(flat(v, f"{prefix}{k}."))
            elif isinstance(v, (int, float, str, bool)) or v is None:
                o[f"{prefix}{k}"] = v
        return o

    if isinstance(data, list):
        return [flat(d) for d in data if isinstance(d, Mapping)]
    if isinstance(data, Mapping):
        for key in ("results", "runs", "rows", "cases"):
            if isinstance(data.get(key), list):
                return [flat(d) for d in data[key] if isinstance(d, Mapping)]
        return [flat(data)]
    return []


def _appendix(name: str, data: Any) -> list[str]:
    """The old flattened dump of one result file of no known benchmark."""
    L = [f"#### {name}", ""]
    recs = _flatten_records(data)
    if not recs:
        return L + ["(no tabular records)", ""]
    cols: list[str] = []
    for rec in recs:
        cols += [k for k in rec if k not in cols]
    top = {c for c in cols if "." not in c}
    cols = [c for c in cols if c.rsplit(".", 1)[-1] not in top or "." not in c]
    cols = [c for c in cols if not c.endswith(".style")][:16]
    return L + [md_table(cols, [[rec.get(c, "-") if isinstance(rec.get(c), str)
                                 else fmt(rec.get(c)) for c in cols] for rec in recs]), ""]


def _fast_note(data: Any) -> list[str]:
    if isinstance(data, Mapping) and data.get("fast"):
        return ["*These results were written with `--fast` (tiny sizes): rerun the benchmark "
                "without it for representative numbers.*", ""]
    return []


def study_performance(output: str | Path = "report", results: str | Path | None = None,
                      fast: bool = False, log: Callable[[str], None] = print) -> dict[str, Any]:
    """Curated tables (and a figure) from the benchmark results ``workflows/results/*.json``.

    Parameters
    ----------
    output : path
        Report folder (writes ``<output>/performance/``: ``section.md``, ``summary.json``, one
        CSV per table and ``pair_cost_per_particle_step.png``).
    results : path, optional
        Folder of the JSON files (default: ``workflows/results`` of the source tree, found from
        the current directory upwards).
    fast : bool
        Unused (the study only reads files); accepted like every study's.
    log : callable
        Progress messages.

    Returns
    -------
    dict
        ``folder``; ``files`` (every JSON file read); ``missing`` (names of the benchmarks of
        :data:`BENCHMARKS` without a result file); ``unreadable`` (file -> why its table could
        not be built); the rows of each table under ``pair``, ``pair_speedup``, ``run``,
        ``packing``, ``analysis``, ``overdamped``; ``figures``; ``other_files`` (in the appendix).
    """
    out = Path(output) / "performance"
    out.mkdir(parents=True, exist_ok=True)
    folder = Path(results) if results else results_dir()
    files = sorted(folder.glob("*.json")) if folder and folder.exists() else []
    loaded: dict[str, Any] = {}
    unreadable: dict[str, str] = {}
    for p in files:
        try:
            loaded[p.name] = json.loads(p.read_text())
        except ValueError as exc:
            unreadable[p.name] = f"not valid JSON ({exc})"
    summary: dict[str, Any] = {"folder": str(folder) if folder else None,
                               "files": [p.name for p in files], "missing": [],
                               "unreadable": unreadable, "figures": []}
    L = ["## Performance", "",
         f"Tables computed from the benchmark results in `{folder}` ({len(files)} JSON files; "
         "`make bench` runs every benchmark). Ratios and rates are recomputed from the raw "
         "timings each benchmark recorded.", ""]
    used: set[str] = set()

    def section(title: str, bench: str, build: Callable[[str, Any], list[str]]) -> None:
        pattern, command = BENCHMARKS[bench]
        names = sorted(n for n in loaded if Path(n).match(pattern))
        names += sorted(n for n in unreadable if Path(n).match(pattern) and n not in names)
        used.update(names)
        L.extend([f"### {title}", ""])
        if not names:
            summary["missing"].append(bench)
            L.extend([f"No result file (`{pattern}`): run `{command}`.", ""])
            return
        for n in names:
            if n in unreadable:
                L.extend([f"`{n}` could not be read: {unreadable[n]}; rerun `{command}`.", ""])
                continue
            try:
                L.extend(_fast_note(loaded[n]) + build(n, loaded[n]))
            except BenchmarkLayoutError as exc:
                unreadable[n] = str(exc)
                L.extend([f"`{n}` has an unexpected layout ({exc}); rerun `{command}`.", ""])

    def build_pair(name: str, data: Any) -> list[str]:
        rows = pair_rows(data, name)
        sp = pair_speedups(rows)
        fig = pair_cost_figure(rows, out / "pair_cost_per_particle_step.png").name
        summary.update(pair=rows, pair_speedup=sp)
        summary["figures"].append(fig)
        write_csv(out / "pair.csv", rows)
        return _section_pair(rows, sp, fig)

    def build_run(name: str, data: Any) -> list[str]:
        rows = run_rows(data, name)
        summary["run"] = rows
        write_csv(out / "run.csv", rows)
        return _section_run(data, rows)

    def build_packing(name: str, data: Any) -> list[str]:
        rows = packing_rows(data, name)
        summary["packing"] = rows
        write_csv(out / "packing.csv", rows)
        return _section_packing(data, rows)

    def build_analysis(name: str, data: Any) -> list[str]:
        rows = analysis_rows(data, name)
        summary["analysis"] = rows
        write_csv(out / "analysis.csv", rows)
        return _section_analysis(data, rows)

    def build_overdamped(name: str, data: Any) -> list[str]:
        rows = [{"file": name, **r} for r in overdamped_rows(data, name)]
        summary.setdefault("overdamped", []).extend(rows)
        write_csv(out / "overdamped.csv", summary["overdamped"])
        return _section_overdamped(name, data, rows)

    section("Pair style: sinter/coble against pair_style granular", "bench_pair", build_pair)
    section("Runs: steps/s on 1 and 2 ranks", "bench_run", build_run)
    section("Packing", "bench_packing", build_packing)
    section("Analysis: frames/s and peak memory", "bench_analysis", build_analysis)
    section("Overdamped against explicit DEM: time to solution and error", "bench_overdamped",
            build_overdamped)
    others = [n for n in summary["files"] if n not in used]
    summary["other_files"] = others
    if others:
        L += ["### Appendix: other result files", "",
              "JSON files of no benchmark tabulated above, flattened as recorded.", ""]
        for n in others:
            L += _appendix(n, loaded[n]) if n in loaded else [f"#### {n}", "",
                                                              f"Could not be read: {unreadable[n]}.", ""]
    write_json(out / "summary.json", summary)
    (out / "section.md").write_text("\n".join(L) + "\n")
    write_index(output)
    log(f"performance: {len(files)} result files, missing: {', '.join(summary['missing']) or '-'}")
    return summary
