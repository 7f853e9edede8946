"""Benchmark: wall time of the random packing generator for 500 and 20 000 discs.

Usage::

    python workflows/bench_packing.py [--output workflows/results/bench_packing.json] [--fast]

Each case is the paper's layer scaled up at its area fraction (R = 127 um, area fraction 0.80,
seed 0).  ``--fast`` packs 50 and 500 discs instead (a few seconds; the tests call it).  The JSON
holds, per case, the wall time and the packing's figures (contacts, coordination, largest
cluster, overlap range, FIRE steps).
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))

from sinternet.packing import PAPER_RADIUS, random_packing  # noqa: E402

DEFAULT_OUTPUT = Path(__file__).resolve().parent / "results" / "bench_packing.json"


def bench(n: int, seed: int = 0) -> dict[str, Any]:
    """Pack ``n`` discs like the paper's layer and return the timing and figures."""
    t0 = time.perf_counter()
    packing = random_packing(n=n, radius=PAPER_RADIUS, area_fraction=0.80, seed=seed)
    seconds = time.perf_counter() - t0
    s = packing.stats()
    keys = ("quench_steps", "decompression_steps", "neck_steps", "neck_rounds", "released",
            "jam_seconds", "neck_seconds")
    return {
        "n": n,
        "seed": seed,
        "wall_seconds": seconds,
        "area_fraction": s["area_fraction"],
        "contacts": s["contacts"],
        "mean_coordination": s["mean_coordination"],
        "largest_cluster_fraction": s["largest_cluster_fraction"],
        "six_coordinated_fraction": s["six_coordinated_fraction"],
        "rattler_fraction": s["rattler_fraction"],
        "overlap_over_h0": {k: s["overlap_over_Rp"][k] / packing.h0_over_R
                            for k in ("min", "max")},
        **{k: packing.params[k] for k in keys},
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--output", type=Path, default=DEFAULT_OUTPUT,
                        help=f"JSON file to write (default: {DEFAULT_OUTPUT})")
    parser.add_argument("--fast", action="store_true", help="tiny mode: 50 and 500 discs")
    args = parser.parse_args(argv)
    sizes = (50, 500) if args.fast else (500, 20_000)
    results = []
    for n in sizes:
        r = bench(n)
        results.append(r)
        print(f"{n:6d} discs: {r['wall_seconds']:7.2f} s, coordination "
              f"{r['mean_coordination']:.2f}, largest cluster "
              f"{100 * r['largest_cluster_fraction']:.1f} %, overlap "
              f"{r['overlap_over_h0']['min']:.2f}..{r['overlap_over_h0']['max']:.2f} h0",
              flush=True)
    out = {"benchmark": "packing", "fast": args.fast, "python": platform.python_version(),
           "machine": platform.machine(), "cases": results}
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
