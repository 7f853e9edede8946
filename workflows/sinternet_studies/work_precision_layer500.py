"""The 500-particle part of study ``work_precision``, read from ``bench_overdamped.json``.

The paper's layer is too large for the study to run; ``workflows/bench_overdamped.py`` runs it
and this module tabulates and charts its result file.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from sinternet_studies.common import fmt, md_table, write_csv
from sinternet_studies.results import BenchmarkLayoutError, need, positive, results_dir

LAYER500_FILE = "bench_overdamped.json"
LAYER500_COMMAND = "python workflows/bench_overdamped.py"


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
            rows.append(
                {
                    "tend_s": run.get("tend_s"),
                    "ranks": run.get("ranks"),
                    "case": case,
                    "family": fam,
                    "label": _case_label(fam, integ, data),
                    "integrator": integ,
                    "wall_s": wall,
                    "process_s": v.get("process_seconds"),
                    "steps": v.get("steps"),
                    "cg_iterations": v.get("cg_iterations"),
                    "median": err.get("median_dx_over_R"),
                    "p90": err.get("p90_dx_over_R"),
                    "max": err.get("max_dx_over_R"),
                    "rms": rms,
                    "rms_is_estimate": "error" not in v and rms is not None,
                    "wall_ratio": wall / ex_wall,
                    "rms_ratio": rms / ex_rms if rms is not None and ex_rms else None,
                }
            )
    order = {"explicit": 0, "overdamped": 1, "reference": 2}
    rows.sort(key=lambda r: (r["tend_s"] or 0, r["ranks"] or 0, order[r["family"]], r["wall_s"]))
    return rows


def layer500_figure(rows: Sequence[Mapping[str, Any]], path: Path, title: str) -> Path:
    """Log-log error against wall time of one run of the 500-particle benchmark: RMS error over
    the RMS displacement (left) and max |dx|/R (right), explicit and overdamped series."""
    from sinternet import plots

    fig, axes = plots.plt.subplots(1, 2, figsize=(10, 4.2))
    style = {
        "explicit": ("s", "black", "-"),
        "overdamped": ("o", "tab:red", "none"),
        "reference": ("D", "tab:blue", "none"),
    }
    for ax, key, ylabel in (
        (axes[0], "rms", "RMS |dx| / RMS displacement"),
        (axes[1], "max", "max |dx| / R"),
    ):
        for fam, (mk, col, ls) in style.items():
            pts = sorted(
                [
                    r
                    for r in rows
                    if r["family"] == fam and r.get(key) is not None and float(r[key]) > 0
                ],
                key=lambda r: r["wall_s"],
            )
            if not pts:
                continue
            name = {
                "reference": "reference runs (the check against the reference; the "
                "reference: its own error, estimated)"
            }.get(fam, fam)
            ax.plot(
                [r["wall_s"] for r in pts],
                [r[key] for r in pts],
                marker=mk,
                color=col,
                ls=ls,
                lw=0.9,
                mfc="none" if fam == "reference" else col,
                label=name,
            )
            for r in pts:
                ax.annotate(
                    r["label"].split(", ", 1)[1],
                    (r["wall_s"], r[key]),
                    fontsize=5,
                    xytext=(3, 3),
                    textcoords="offset points",
                )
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
    info: dict[str, Any] = {
        "status": "missing",
        "file": str(path) if path else LAYER500_FILE,
        "message": "",
        "rows": [],
        "runs": [],
        "fast": False,
        "packing": {},
    }
    if path is None or not path.exists():
        info["message"] = "no result file"
        return info
    try:
        data = json.loads(path.read_text())
        rows = layer500_rows(data, path.name)
    except (ValueError, BenchmarkLayoutError) as exc:
        info.update(status="unreadable", message=str(exc))
        return info
    info.update(
        status="ok",
        rows=rows,
        fast=bool(data.get("fast")),
        packing=dict(data.get("packing") or {}),
        explicit_dt_s=data.get("explicit_dt_s"),
        explicit_mass_kg=data.get("explicit_mass_kg"),
    )
    for run in data["runs"]:
        sel = [
            r for r in rows if r["tend_s"] == run.get("tend_s") and r["ranks"] == run.get("ranks")
        ]
        name = f"layer500_work_precision_{float(run.get('tend_s') or 0):g}s.png"
        title = (
            f"paper's layer ({info['packing'].get('n', '?')} discs), t = "
            f"{fmt(run.get('tend_s'))} s, {run.get('ranks')} ranks"
        )
        layer500_figure(sel, out / name, title)
        info["runs"].append(
            {
                "tend_s": run.get("tend_s"),
                "ranks": run.get("ranks"),
                "rms_displacement_over_R": run.get("rms_displacement_over_R"),
                "figure": name,
                "process_s": sum(float(r["process_s"] or 0) for r in sel),
            }
        )
    write_csv(out / "layer500.csv", rows)
    return info


def section_layer500(info: Mapping[str, Any]) -> list[str]:
    """The 500-particle part of the section (Markdown lines) from :func:`layer500_part`."""
    L = ["### The paper's 500-particle layer (from the overdamped benchmark)", ""]
    how = (
        f"`{LAYER500_COMMAND}` (the paper's layer, explicit DEM at several mass/dt and the "
        "overdamped integrator at several settings against a converged overdamped "
        f"reference; it writes `workflows/results/{LAYER500_FILE}`), then `sinternet report "
        "work_precision`"
    )
    if info["status"] == "missing":
        return L + [
            f"No result file `{info['file']}`: run {how}. The test suite does not run "
            "this benchmark.",
            "",
        ]
    if info["status"] == "unreadable":
        return L + [f"`{info['file']}` could not be used ({info['message']}): rerun {how}.", ""]
    pk = info["packing"]
    ex_name = (
        f"explicit dt={fmt(info.get('explicit_dt_s'))} s"
        if info.get("explicit_dt_s")
        else "explicit"
    )
    L += [
        f"Read from `{info['file']}`"
        + (f" ({pk['n']} discs, {pk.get('method', '')})" if pk.get("n") else "")
        + "; reproduce with "
        + how
        + ". Each case is a fresh `lmp` process of one benchmark run; wall time: LAMMPS loop "
        "time; errors against the benchmark's reference (|dx|/R over particles, and RMS |dx| "
        "over the RMS displacement); ratios to the case `explicit` of the same run ("
        + (
            f"explicit DEM at dt = {fmt(info['explicit_dt_s'])} s, m = "
            f"{fmt(info.get('explicit_mass_kg'), 2)} kg"
            if info.get("explicit_dt_s")
            else "explicit DEM"
        )
        + ").",
        "",
    ]
    if info["fast"]:
        L += [
            "*This is a `--fast` benchmark result (short run, no work-precision series): "
            f"rerun `{LAYER500_COMMAND}` without `--fast` for the chart.*",
            "",
        ]
    for run in info["runs"]:
        sel = [
            r for r in info["rows"] if r["tend_s"] == run["tend_s"] and r["ranks"] == run["ranks"]
        ]
        L += [
            f"t = {fmt(run['tend_s'])} s on {run['ranks']} rank(s); RMS displacement "
            f"{fmt(run['rms_displacement_over_R'])} R; the cases of this run took "
            f"{fmt(run['process_s'])} s of process time in all.",
            "",
            f"![500-particle work-precision](work_precision/{run['figure']})",
            "",
            md_table(
                [
                    "case",
                    "settings",
                    "wall (s)",
                    f"wall : {ex_name}",
                    "steps",
                    "median \\|dx\\|/R",
                    "p90",
                    "max",
                    "RMS error",
                    f"RMS : {ex_name}",
                ],
                [
                    [
                        r["case"],
                        r["label"],
                        fmt(r["wall_s"]),
                        fmt(r["wall_ratio"]),
                        "-" if r["steps"] is None else str(int(r["steps"])),
                        fmt(r["median"]),
                        fmt(r["p90"]),
                        fmt(r["max"]),
                        fmt(r["rms"]) + (" (own, estimated)" if r["rms_is_estimate"] else ""),
                        fmt(r["rms_ratio"]),
                    ]
                    for r in sel
                ],
            ),
            "",
        ]
        od = [r for r in sel if r["family"] == "overdamped" and r["rms"] is not None]
        ex = [r for r in sel if r["family"] == "explicit" and r["rms"] is not None]
        if od and ex:
            quick = min(od, key=lambda r: r["wall_s"])
            L.append(
                f"- Fastest overdamped case: {quick['label']}, in "
                f"{fmt(quick['wall_ratio'])} x the wall time of {ex_name} with RMS error "
                f"{fmt(quick['rms'])}"
                + (f" ({fmt(1 / quick['rms_ratio'])} x smaller)" if quick["rms_ratio"] else "")
                + "."
            )
            best_ex = min(ex, key=lambda r: r["rms"])
            fast_od = [r for r in od if r["wall_s"] <= best_ex["wall_s"]]
            L.append(
                f"- The most accurate explicit case ({best_ex['label']}) has RMS error "
                f"{fmt(best_ex['rms'])} in {fmt(best_ex['wall_ratio'])} x the wall time of "
                f"{ex_name}; "
                + (
                    f"{len(fast_od)} of {len(od)} overdamped cases are faster, with RMS "
                    f"errors {fmt(min(r['rms'] for r in fast_od))} to "
                    f"{fmt(max(r['rms'] for r in fast_od))}."
                    if fast_od
                    else "no overdamped case is faster."
                )
            )
            L.append("")
    return L
