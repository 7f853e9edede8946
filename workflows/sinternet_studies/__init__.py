"""Studies, figures and the report of sinternet (``sinternet report <study>``).

Every study is one function ``study_<name>(output, fast=False, ...) -> dict`` that

1. runs what it needs (small systems in-process through :func:`simulate`, i.e. ``lammps.lammps``
   with the plugin; the 500-particle figures read a run folder and its HDF5 analysis),
2. writes its data (``<output>/<study>/*.csv`` and ``summary.json``) and figures (PNG),
3. writes a Markdown fragment ``<output>/<study>/section.md``,

and :func:`write_index` (re)writes ``<output>/index.md`` from every fragment present, so studies
can be run one at a time in any order.  Nothing in a caption or table is typed in by hand: every
number is computed by the study that prints it.

Studies
-------
``work_precision``
    Error against wall time of explicit DEM (over dt and mass scaling) and of the overdamped
    integrator (over fixed steps, adaptive step controls, tolerances) for two free particles
    against the closed form ``h^3 = h0^3 + 27 gamma Delta_b t / (4 R_p)``; with the 50-particle
    random and regular benchmarks against a converged overdamped reference; and the paper's
    500-particle layer from the result file of ``workflows/bench_overdamped.py`` (read, not
    run).
``stability``
    Stable / unstable / inertia-dominated map of explicit DEM over (dt, mass) for the 50-particle
    random benchmark (and the 500-particle layer unless fast), with the bound ``dt = 2 m/(z c)``;
    under it, on the same dt axis, explicit DEM with the real copper mass and the overdamped
    integrator at fixed and adaptive steps, classified the same way, and the largest stable and
    accurate dt of each method.
``transient``
    The new-contact transient: three discs, a gap closing between two sintering necks;
    explicit DEM at several masses against the overdamped integrator (overlap and force of
    the new contact, their lag, overshoot and decay against the derived inertial scales).
``paper``
    Fig. 1 and 2 with the 50-particle benchmarks; with ``--run RUN_DIR`` also Fig. 3-9 from a run
    folder and its analysis (``analysis.h5``), the animation, and the claims table: one row per
    claim of the paper with explicit DEM (``--run``) and overdamped (``--run-overdamped``) side
    by side and whether the claim depends on inertia (computed from the two verdicts).
``features``
    Cost and effect of the tangential term, of rotations and of 3D for a small case.
``robustness``
    Every claim of Fig. 3-9 over many packings: "holds in k of n seeds" with the spread of its
    measure, per integrator, for equal and for spread initial necks (not part of ``all``).
``performance``
    Curated tables from the JSON results of the benchmarks under ``workflows/results/``: pair
    throughput against ``pair_style granular`` and the cost per particle-step against N, run
    steps/s and the parallel speed-up, packing and analysis times, overdamped against explicit
    time-to-solution; a missing result names the benchmark to run.

Modules
-------
:mod:`~sinternet_studies.common`
    :func:`simulate`, :class:`Snapshot`, :func:`frame_errors`, the shared run helpers and the
    CSV/JSON/Markdown writers.
:mod:`~sinternet_studies.work_precision`, :mod:`~sinternet_studies.stability`,
:mod:`~sinternet_studies.transient`, :mod:`~sinternet_studies.paper`,
:mod:`~sinternet_studies.features`,
:mod:`~sinternet_studies.performance`
    One study each.
:mod:`~sinternet_studies.claims`
    The claims table of the paper study (:func:`claims_table`, :func:`depends_on_inertia`).
:mod:`~sinternet_studies.index`
    :data:`STUDIES` (the order of the sections) and :func:`write_index`.

Everything is re-exported here, so ``import sinternet_studies as report; report.simulate(...)`` and
``report.study_paper(...)`` work without naming the submodule.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from sinternet_studies.claims import (
    CLAIMS,
    claims_markdown,
    claims_table,
    depends_on_inertia,
    verdict_class,
)
from sinternet_studies.common import (
    AMIN,
    DENSITY,
    INERTIA_TOL,
    KE_BLOWUP,
    SAFETY,
    SimResult,
    Snapshot,
    benchmark_packing,
    contact_keys,
    fit_slope,
    fmt,
    frame_errors,
    initial_necks,
    md_table,
    neck_scale,
    read_csv,
    reference_run,
    rule_mass,
    shrinkage,
    simulate,
    write_csv,
    write_json,
)
from sinternet_studies.features import study_features
from sinternet_studies.index import SECTION_TITLES, STUDIES, write_index
from sinternet_studies.paper import chain_stats, paper_run_figures, pipeline_figures, study_paper
from sinternet_studies.performance import (
    analysis_rows,
    overdamped_rows,
    packing_rows,
    pair_rows,
    pair_speedups,
    run_rows,
    study_performance,
)
from sinternet_studies.robustness import study_robustness
from sinternet_studies.stability import classify, largest_dts, real_mass, study_stability
from sinternet_studies.stability import method_of as stability_method
from sinternet_studies.transient import (
    Trace,
    closing_mode_mass,
    inertial_scales,
    run_three_discs,
    study_transient,
    three_discs,
    transient_metrics,
    universal_transient,
)
from sinternet_studies.work_precision import (
    DTS,
    FIXED_MASSES,
    LAYER500_COMMAND,
    LAYER500_FILE,
    TIMES_FAST,
    TIMES_FULL,
    TWO_H0_OVER_R,
    TWO_RADIUS,
    layer500_part,
    layer500_rows,
    rewrite_work_precision_section,
    study_work_precision,
    two_particle_lag,
    two_particles,
)

__all__ = [
    "AMIN",
    "CLAIMS",
    "claims_markdown",
    "claims_table",
    "depends_on_inertia",
    "verdict_class",
    "DENSITY",
    "DTS",
    "FIXED_MASSES",
    "INERTIA_TOL",
    "KE_BLOWUP",
    "SAFETY",
    "SECTION_TITLES",
    "STUDIES",
    "TIMES_FAST",
    "TIMES_FULL",
    "TWO_H0_OVER_R",
    "TWO_RADIUS",
    "SimResult",
    "Snapshot",
    "benchmark_packing",
    "build_parser",
    "chain_stats",
    "classify",
    "contact_keys",
    "fit_slope",
    "fmt",
    "frame_errors",
    "initial_necks",
    "main",
    "md_table",
    "neck_scale",
    "analysis_rows",
    "overdamped_rows",
    "packing_rows",
    "pair_rows",
    "pair_speedups",
    "run_rows",
    "paper_run_figures",
    "pipeline_figures",
    "read_csv",
    "reference_run",
    "rewrite_work_precision_section",
    "rule_mass",
    "shrinkage",
    "simulate",
    "study_features",
    "study_paper",
    "study_performance",
    "study_stability",
    "study_work_precision",
    "two_particle_lag",
    "two_particles",
    "write_csv",
    "write_index",
    "write_json",
    "largest_dts",
    "real_mass",
    "stability_method",
    "LAYER500_COMMAND",
    "LAYER500_FILE",
    "layer500_part",
    "layer500_rows",
    "Trace",
    "closing_mode_mass",
    "inertial_scales",
    "run_three_discs",
    "study_transient",
    "three_discs",
    "transient_metrics",
    "universal_transient",
    "study_robustness",
]


ALIASES = {
    "work-precision": "work_precision",
    "wp": "work_precision",
    "new-contact-transient": "transient",
    "new_contact_transient": "transient",
    "stability-map": "stability",
    "stability_map": "stability",
    "paper-figures": "paper",
    "paper_figures": "paper",
    "model-features": "features",
    "model_features": "features",
    "perf": "performance",
}


def build_parser() -> argparse.ArgumentParser:
    """The options of ``sinternet report``."""
    p = argparse.ArgumentParser(
        prog="sinternet report",
        description=(
            "Run a study and (re)write report/index.md. Studies: work_precision, stability, "
            "transient, paper, robustness, features, performance, all (all but robustness), "
            "index (only rewrite index.md)."
        ),
    )
    p.add_argument("study", help="study name (or all / index)")
    p.add_argument("--fast", action="store_true", help="tiny sizes (seconds; what the tests run)")
    p.add_argument("--output", "-o", default="report", help="report folder (default report/)")
    p.add_argument(
        "--run",
        default=None,
        help="paper: run folder of the 500-particle layer "
        "with its network.h5 (make run writes runs/paper500)",
    )
    p.add_argument(
        "--run-overdamped",
        default=None,
        help="paper: the same layer run with the overdamped integrator",
    )
    p.add_argument(
        "--results",
        default=None,
        help="performance, work_precision: folder of "
        "benchmark JSON files (default workflows/results)",
    )
    return p


def main(args: Sequence[str] | argparse.Namespace | None = None) -> int:
    """``sinternet report <study> [--fast] [--output report/] [--run DIR]``."""
    if not isinstance(args, argparse.Namespace):
        args = build_parser().parse_args(list(args) if args is not None else None)
    study = ALIASES.get(args.study, args.study)
    # robustness runs many layers (an hour): only on request, not in "all"
    todo = [s for s in STUDIES if s != "robustness"] if study == "all" else [study]
    for s in todo:
        if s == "index":
            continue
        if s not in STUDIES:
            from sinternet.errors import UserError

            raise UserError(
                f"unknown study {args.study!r}; choose one of {', '.join(STUDIES)}, all, index"
            )
        if s == "work_precision":
            study_work_precision(args.output, args.fast, results=getattr(args, "results", None))
        elif s == "stability":
            study_stability(args.output, args.fast)
        elif s == "transient":
            study_transient(args.output, args.fast)
        elif s == "paper":
            study_paper(
                args.output,
                args.fast,
                run=getattr(args, "run", None),
                run_overdamped=getattr(args, "run_overdamped", None),
            )
        elif s == "features":
            study_features(args.output, args.fast)
        elif s == "performance":
            study_performance(args.output, getattr(args, "results", None), args.fast)
        elif s == "robustness":
            study_robustness(args.output, args.fast)
    path = write_index(args.output)
    print(f"report: {path}")
    return 0
