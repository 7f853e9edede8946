#!/usr/bin/env python
"""Robustness of the paper's claims over packings (sinternet_studies.robustness).

    python workflows/robustness.py [--fast] [--output report/] [--results workflows/results]
        [--seeds-overdamped 10] [--seeds-explicit 3] [--necks default,spread]
        [--h0 3.16e-4] [--h0-spread 10] [--tend 2e5] [--frame-dt 2500] [--n N] [--np 1]

Runs the paper's layer for many seeds with both integrators and two initial neck states (the
packer's equal necks, and necks spread log-uniformly over a ratio --h0-spread around --h0), and
states every claim of Fig. 3-9 as "holds in k of n seeds" with the spread of its measure.
Writes robustness.json, robustness.md and robustness.png to --results, the report section to
<output>/robustness/section.md, and caches every run under <output>/robustness/runs/ (or
--runs): a second call reuses the finished runs, so several calls with different --necks or
seed ranges can run side by side and a last one gathers them all.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

from sinternet.errors import UserError
from sinternet_studies import robustness as rb

HERE = Path(__file__).resolve().parent


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        description="Robustness of the paper's claims over packings.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument(
        "--fast",
        action="store_true",
        help="60 discs to 3e4 s, 2 seeds each (what the tests run; other options override it)",
    )
    p.add_argument("--output", default="report", help="report folder")
    p.add_argument(
        "--runs", default=None, help="cache folder of the runs (default OUTPUT/robustness/runs)"
    )
    p.add_argument(
        "--results", default=str(HERE / "results"), help="folder of robustness.json/.md/.png"
    )
    p.add_argument(
        "--seeds-overdamped", type=int, default=None, help="overdamped seeds (default 10, fast 2)"
    )
    p.add_argument(
        "--seeds-explicit", type=int, default=None, help="explicit DEM seeds (default 3, fast 2)"
    )
    p.add_argument("--first-seed", type=int, default=0, help="seeds are first-seed, +1, ...")
    p.add_argument(
        "--necks",
        default="default,spread",
        help="neck states to run: default (equal necks), spread, or both",
    )
    p.add_argument(
        "--h0",
        type=float,
        default=rb.SPREAD_NECKS.h0_over_R,
        help="h0/R of the spread neck state (the geometric middle)",
    )
    p.add_argument(
        "--h0-spread",
        type=float,
        default=rb.SPREAD_NECKS.h0_spread,
        help="ratio of the largest to the smallest initial overlap (>= 1)",
    )
    p.add_argument(
        "--tend",
        type=float,
        default=None,
        help="simulated time of every run, s (default 2e5, fast 3e4)",
    )
    p.add_argument(
        "--frame-dt",
        type=float,
        default=None,
        help="time between analysed frames, s (default 2500)",
    )
    p.add_argument("--n", type=int, default=None, help="discs per layer (default 500, fast 60)")
    p.add_argument("--np", type=int, default=1, help="MPI ranks per run")
    p.add_argument(
        "--runs-only",
        action="store_true",
        help="only run and analyse the cases "
        "into the cache (no claims, no result files): several such calls can run "
        "side by side, a last call without it gathers them",
    )
    p.add_argument(
        "--ready-only",
        action="store_true",
        help="run nothing: state the claims "
        "over the finished runs (the others are listed as pending)",
    )
    return p.parse_args(argv)


def settings_from(args: argparse.Namespace) -> rb.Settings:
    """The study's settings from the command line (validated)."""
    st = rb.fast_settings() if args.fast else rb.Settings()
    seeds = dict(st.seeds)
    for integ, n in (("overdamped", args.seeds_overdamped), ("explicit", args.seeds_explicit)):
        if n is not None:
            if n < 0:
                raise UserError(f"--seeds-{integ} must be >= 0 (got {n})")
            seeds[integ] = tuple(range(args.first_seed, args.first_seed + n))
        elif args.first_seed:
            seeds[integ] = tuple(args.first_seed + s for s in seeds[integ])
    seeds = {k: v for k, v in seeds.items() if v}
    states = {
        "default": rb.DEFAULT_NECKS,
        "spread": rb.NeckState("spread", args.h0, args.h0_spread),
    }
    names = [s.strip() for s in args.necks.split(",") if s.strip()]
    bad = [s for s in names if s not in states]
    if bad or not names:
        raise UserError(
            f"--necks: unknown neck state {', '.join(bad) or '(none)'}; "
            "choose default, spread or default,spread"
        )
    st = replace(st, seeds=seeds, necks=tuple(states[s] for s in names), np=args.np)
    for name in ("tend", "frame_dt", "n"):
        if getattr(args, name) is not None:
            st = replace(st, **{name: getattr(args, name)})
    if args.tend is not None and not args.fast:
        st = replace(st, force_times=tuple(t for t in st.force_times if t <= st.tend) or (st.tend,))
    return st.check()


def main(argv: list[str] | None = None) -> int:
    try:
        args = parse(argv)
        st = settings_from(args)
        out = rb.study_robustness(
            args.output,
            fast=args.fast,
            settings=st,
            results=args.results,
            runs=args.runs,
            runs_only=args.runs_only,
            ready_only=args.ready_only,
        )
    except UserError as exc:
        print(f"sinternet: error: {exc}", file=sys.stderr)
        return 2
    if args.runs_only:
        failed = [r for r in out["records"] if r["status"] == "failed"]
        print(
            f"robustness: {len(out['records'])} runs ready in {out['seconds']:.0f} s, "
            f"{len(failed)} failed"
        )
        return 1 if failed else 0
    print(Path(out["paths"]["md"]).read_text())
    print(
        f"robustness: {len(out['records'])} runs in {out['seconds']:.0f} s; "
        f"results in {args.results}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
