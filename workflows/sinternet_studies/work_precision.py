"""Study ``work_precision``: error against wall time of explicit DEM and the overdamped solver.

Two free particles against the closed form ``h^3 = h0^3 + 27 gamma Delta_b t / (4 R_p)``, and
the 50-particle random and regular benchmarks against a converged overdamped reference; the
paper's 500-particle layer from its benchmark's result file.  One module per part
(:mod:`~sinternet_studies.work_precision_two`, :mod:`~sinternet_studies.work_precision_bench50`,
:mod:`~sinternet_studies.work_precision_layer500`); this one runs the study and writes its
section.  Every public name of the parts is importable from here.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from sinternet_studies.common import read_csv, write_json
from sinternet_studies.index import write_index
from sinternet_studies.work_precision_bench50 import section_benchmarks, work_precision_benchmarks
from sinternet_studies.work_precision_layer500 import (
    LAYER500_COMMAND,
    LAYER500_FILE,
    layer500_figure,
    layer500_part,
    layer500_rows,
    section_layer500,
)
from sinternet_studies.work_precision_two import (
    DTS,
    FIXED_MASSES,
    TIMES_FAST,
    TIMES_FULL,
    TWO_H0_OVER_R,
    TWO_RADIUS,
    section_two,
    two_particle_lag,
    two_particles,
    work_precision_two,
)

#: The old private name of :func:`section_layer500` (``tests/test_workflows.py`` imports it).
_section_layer500 = section_layer500

__all__ = [
    "DTS",
    "FIXED_MASSES",
    "LAYER500_COMMAND",
    "LAYER500_FILE",
    "TIMES_FAST",
    "TIMES_FULL",
    "TWO_H0_OVER_R",
    "TWO_RADIUS",
    "layer500_figure",
    "layer500_part",
    "layer500_rows",
    "rewrite_work_precision_section",
    "study_work_precision",
    "two_particle_lag",
    "two_particles",
]


def study_work_precision(
    output: str | Path = "report",
    fast: bool = False,
    log: Callable[[str], None] = print,
    results: str | Path | None = None,
) -> dict[str, Any]:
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
    two = work_precision_two(out, fast, log)
    bench = work_precision_benchmarks(out, fast, log)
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
    (out / "section.md").write_text(
        _section_work_precision(two, bench, bool(summ["fast"]), summ.get("layer500"))
    )
    write_index(output)
    return out / "section.md"


def _section_work_precision(
    two: Mapping[str, Any],
    bench: Mapping[str, Any],
    fast: bool,
    layer: Mapping[str, Any] | None = None,
) -> str:
    """The study's Markdown section: the two-particle, 50-particle and 500-particle parts."""
    L = section_two(two, fast) + section_benchmarks(bench)
    if layer is not None:
        L += section_layer500(layer)
    return "\n".join(L) + "\n"
