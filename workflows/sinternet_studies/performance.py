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

The sections are built by :mod:`~sinternet_studies.performance_pair` (a),
:mod:`~sinternet_studies.performance_runs` (b-d) and
:mod:`~sinternet_studies.performance_overdamped` (e); every public name of those is importable
from here.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from sinternet_studies.common import fmt, md_table, write_csv, write_json
from sinternet_studies.index import write_index
from sinternet_studies.performance_overdamped import (
    GOAL_ERROR,
    GOAL_WALL,
    overdamped_rows,
    section_overdamped,
)
from sinternet_studies.performance_pair import (
    PAIR_STYLES,
    pair_cost_figure,
    pair_rows,
    pair_speedups,
    section_pair,
)
from sinternet_studies.performance_runs import (
    analysis_rows,
    packing_rows,
    run_rows,
    section_analysis,
    section_packing,
    section_run,
)
from sinternet_studies.results import BenchmarkLayoutError, results_dir

__all__ = [
    "BENCHMARKS",
    "GOAL_ERROR",
    "GOAL_WALL",
    "PAIR_STYLES",
    "analysis_rows",
    "overdamped_rows",
    "packing_rows",
    "pair_cost_figure",
    "pair_rows",
    "pair_speedups",
    "run_rows",
    "study_performance",
]

#: The benchmarks tabulated here: name -> (file pattern in the results folder, command).
BENCHMARKS: dict[str, tuple[str, str]] = {
    "bench_pair": ("bench_pair.json", "python workflows/bench_pair.py"),
    "bench_run": ("bench_run.json", "python workflows/bench_run.py"),
    "bench_packing": ("bench_packing.json", "python workflows/bench_packing.py"),
    "bench_analysis": ("bench_analysis.json", "python workflows/bench_analysis.py"),
    "bench_overdamped": ("bench_overdamped*.json", "python workflows/bench_overdamped.py"),
}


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
    return L + [
        md_table(
            cols,
            [
                [rec.get(c, "-") if isinstance(rec.get(c), str) else fmt(rec.get(c)) for c in cols]
                for rec in recs
            ],
        ),
        "",
    ]


def _fast_note(data: Any) -> list[str]:
    """A warning line when a result file was written with ``--fast``."""
    if isinstance(data, Mapping) and data.get("fast"):
        return [
            "*These results were written with `--fast` (tiny sizes): rerun the benchmark "
            "without it for representative numbers.*",
            "",
        ]
    return []


def study_performance(
    output: str | Path = "report",
    results: str | Path | None = None,
    fast: bool = False,
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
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
    study = _Sections(out, files)
    summary = study.summary
    summary["folder"] = str(folder) if folder else None
    L = [
        "## Performance",
        "",
        f"Tables computed from the benchmark results in `{folder}` ({len(files)} JSON files; "
        "`make bench` runs every benchmark). Ratios and rates are recomputed from the raw "
        "timings each benchmark recorded.",
        "",
    ]
    study.section(
        "Pair style: sinter/coble against pair_style granular", "bench_pair", study.build_pair
    )
    study.section("Runs: steps/s on 1 and 2 ranks", "bench_run", study.build_run)
    study.section("Packing", "bench_packing", study.build_packing)
    study.section("Analysis: frames/s and peak memory", "bench_analysis", study.build_analysis)
    study.section(
        "Overdamped against explicit DEM: time to solution and error",
        "bench_overdamped",
        study.build_overdamped,
    )
    L += study.lines
    others = [n for n in summary["files"] if n not in study.used]
    summary["other_files"] = others
    if others:
        L += [
            "### Appendix: other result files",
            "",
            "JSON files of no benchmark tabulated above, flattened as recorded.",
            "",
        ]
        for n in others:
            L += (
                _appendix(n, study.loaded[n])
                if n in study.loaded
                else [f"#### {n}", "", f"Could not be read: {study.unreadable[n]}.", ""]
            )
    write_json(out / "summary.json", summary)
    (out / "section.md").write_text("\n".join(L) + "\n")
    write_index(output)
    log(f"performance: {len(files)} result files, missing: {', '.join(summary['missing']) or '-'}")
    return summary


class _Sections:
    """The result files of one :func:`study_performance` and the sections built from them.

    Parameters
    ----------
    out : Path
        The study's folder (the CSV files and the figure go there).
    files : list of Path
        The JSON files of the results folder; those that do not parse are ``unreadable``.

    Attributes
    ----------
    loaded : dict
        File name -> parsed JSON.
    unreadable : dict
        File name -> why its table could not be built.
    summary : dict
        The study's summary, filled by the ``build_*`` methods.
    lines : list of str
        The Markdown of the sections built so far.
    used : set of str
        Names of the files a section took.
    """

    def __init__(self, out: Path, files: list[Path]) -> None:
        self.out = out
        self.loaded: dict[str, Any] = {}
        self.unreadable: dict[str, str] = {}
        for p in files:
            try:
                self.loaded[p.name] = json.loads(p.read_text())
            except ValueError as exc:
                self.unreadable[p.name] = f"not valid JSON ({exc})"
        # "folder" first, as the summary has always listed it
        self.summary: dict[str, Any] = {
            "folder": None,
            "files": [p.name for p in files],
            "missing": [],
            "unreadable": self.unreadable,
            "figures": [],
        }
        self.lines: list[str] = []
        self.used: set[str] = set()

    def section(self, title: str, bench: str, build: Callable[[str, Any], list[str]]) -> None:
        """Append the section ``title`` of benchmark ``bench``: one ``build`` per result file,
        or why there is none (missing, unreadable, an unexpected layout)."""
        pattern, command = BENCHMARKS[bench]
        loaded, unreadable, L = self.loaded, self.unreadable, self.lines
        names = sorted(n for n in loaded if Path(n).match(pattern))
        names += sorted(n for n in unreadable if Path(n).match(pattern) and n not in names)
        self.used.update(names)
        L.extend([f"### {title}", ""])
        if not names:
            self.summary["missing"].append(bench)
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

    def build_pair(self, name: str, data: Any) -> list[str]:
        """Section (a): rows, speed-ups, the figure and ``pair.csv``."""
        out, summary = self.out, self.summary
        rows = pair_rows(data, name)
        sp = pair_speedups(rows)
        fig = pair_cost_figure(rows, out / "pair_cost_per_particle_step.png").name
        summary.update(pair=rows, pair_speedup=sp)
        summary["figures"].append(fig)
        write_csv(out / "pair.csv", rows)
        return section_pair(rows, sp, fig)

    def build_run(self, name: str, data: Any) -> list[str]:
        """Section (b) and ``run.csv``."""
        rows = run_rows(data, name)
        self.summary["run"] = rows
        write_csv(self.out / "run.csv", rows)
        return section_run(data, rows)

    def build_packing(self, name: str, data: Any) -> list[str]:
        """Section (c) and ``packing.csv``."""
        rows = packing_rows(data, name)
        self.summary["packing"] = rows
        write_csv(self.out / "packing.csv", rows)
        return section_packing(data, rows)

    def build_analysis(self, name: str, data: Any) -> list[str]:
        """Section (d) and ``analysis.csv``."""
        rows = analysis_rows(data, name)
        self.summary["analysis"] = rows
        write_csv(self.out / "analysis.csv", rows)
        return section_analysis(data, rows)

    def build_overdamped(self, name: str, data: Any) -> list[str]:
        """Section (e) of one result file; ``overdamped.csv`` holds the rows of all of them."""
        rows = [{"file": name, **r} for r in overdamped_rows(data, name)]
        self.summary.setdefault("overdamped", []).extend(rows)
        write_csv(self.out / "overdamped.csv", self.summary["overdamped"])
        return section_overdamped(name, data, rows)
