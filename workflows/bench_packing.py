"""Benchmark: cost of the random packing generator from 500 to 100 000 discs (N log N?).

Usage::

    python workflows/bench_packing.py [--output workflows/results/bench_packing.json] [--fast]
                                      [--sizes 500 2000 ...]

Each case is the paper's layer scaled up at its area fraction (R = 127 um, area fraction 0.80,
seed 0), packed in this process one after the other.  Per case the JSON holds the wall time,
the CPU time of this process (``time.process_time``: on a shared machine the wall time also
counts the other users' load, the CPU time much less so), the 1-minute load average before
and after, and the packing's figures (contacts, coordination, largest cluster, overlap range,
crystalline fraction, fabric anisotropy, FIRE steps).  The exponent ``p`` of
``time = a (N ln N)^p`` is fitted by least squares in log-log over the cases, for the wall
and the CPU time: ``p ~ 1`` is N log N growth.  ``--fast`` packs 50, 200 and 500 discs (a few
seconds; the tests call it).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))

from sinternet.packing import PAPER_RADIUS, random_packing  # noqa: E402

DEFAULT_OUTPUT = Path(__file__).resolve().parent / "results" / "bench_packing.json"
FULL_SIZES = (500, 2000, 10_000, 30_000, 100_000)
FAST_SIZES = (50, 200, 500)


def bench(n: int, seed: int = 0) -> dict[str, Any]:
    """Pack ``n`` discs like the paper's layer and return the timing and figures."""
    load0 = os.getloadavg()[0]
    t0, c0 = time.perf_counter(), time.process_time()
    packing = random_packing(n=n, radius=PAPER_RADIUS, area_fraction=0.80, seed=seed)
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    load1 = os.getloadavg()[0]
    s = packing.stats()
    keys = (
        "quench_steps",
        "decompression_steps",
        "neck_steps",
        "neck_rounds",
        "released",
        "jam_seconds",
        "neck_seconds",
    )
    return {
        "n": n,
        "seed": seed,
        "wall_seconds": seconds,
        "cpu_seconds": cpu,
        "load_average_1min": [load0, load1],
        "area_fraction": s["area_fraction"],
        "contacts": s["contacts"],
        "mean_coordination": s["mean_coordination"],
        "largest_cluster_fraction": s["largest_cluster_fraction"],
        "six_coordinated_fraction": s["six_coordinated_fraction"],
        "rattler_fraction": s["rattler_fraction"],
        "crystalline_fraction": s["order"]["crystalline_fraction"],
        "fabric_anisotropy": s["fabric_anisotropy"],
        "overlap_over_h0": {k: s["overlap_over_Rp"][k] / packing.h0_over_R for k in ("min", "max")},
        **{k: packing.params[k] for k in keys},
    }


def fit_exponent(ns: Sequence[int], times: Sequence[float]) -> float | None:
    """Least-squares slope of ln(time) against ln(N ln N); None with fewer than 2 cases."""
    if len(ns) < 2:
        return None
    x = [math.log(n * math.log(n)) for n in ns]
    y = [math.log(t) for t in times]
    mx, my = sum(x) / len(x), sum(y) / len(y)
    sxx = sum((a - mx) ** 2 for a in x)
    return sum((a - mx) * (b - my) for a, b in zip(x, y)) / sxx if sxx > 0 else None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--output",
        type=Path,
        default=DEFAULT_OUTPUT,
        help=f"JSON file to write (default: {DEFAULT_OUTPUT})",
    )
    parser.add_argument("--fast", action="store_true", help="tiny mode: 50, 200 and 500 discs")
    parser.add_argument(
        "--sizes",
        type=int,
        nargs="+",
        default=None,
        help=f"disc counts (default {' '.join(map(str, FULL_SIZES))})",
    )
    args = parser.parse_args(argv)
    sizes = args.sizes or (FAST_SIZES if args.fast else FULL_SIZES)
    if any(n < 2 for n in sizes):
        parser.error("every size must be at least 2 discs")
    results: list[dict[str, Any]] = []
    for n in sizes:
        r = bench(n)
        results.append(r)
        _write(args.output, args.fast, results, complete=False)
        print(
            f"{n:7d} discs: wall {r['wall_seconds']:7.2f} s, cpu {r['cpu_seconds']:7.2f} s "
            f"(load {r['load_average_1min'][0]:.1f}), coordination "
            f"{r['mean_coordination']:.2f}, largest cluster "
            f"{100 * r['largest_cluster_fraction']:.1f} %, crystalline "
            f"{100 * r['crystalline_fraction']:.1f} %, overlap "
            f"{r['overlap_over_h0']['min']:.3f}..{r['overlap_over_h0']['max']:.3f} h0",
            flush=True,
        )
    fit = _write(args.output, args.fast, results, complete=True)
    if fit["p_cpu"] is not None:
        print(f"exponent p of time ~ (N ln N)^p: wall {fit['p_wall']:.2f}, cpu {fit['p_cpu']:.2f}")
    print(f"wrote {args.output}")
    return 0


def _write(path: Path, fast: bool, results: list[dict[str, Any]], complete: bool) -> dict[str, Any]:
    """Write the JSON (after every case, so that a long run keeps what it measured)."""
    ns = [r["n"] for r in results]
    fit = {
        "model": "time = a (N ln N)^p",
        "p_wall": fit_exponent(ns, [r["wall_seconds"] for r in results]),
        "p_cpu": fit_exponent(ns, [r["cpu_seconds"] for r in results]),
    }
    out = {
        "benchmark": "packing",
        "fast": fast,
        "complete": complete,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "fit": fit,
        "cases": results,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2) + "\n")
    return fit


if __name__ == "__main__":
    raise SystemExit(main())
