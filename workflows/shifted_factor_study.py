"""Study: CG preconditioned by a sparse factorisation of C + beta M, against the fix's M^-1 CG.

The last unmet goal of issue #11 is the solver: M^-1-CG needs about sqrt(N) iterations per
step, and a two-level preconditioner does not mend it without breaking the m -> 0 limit
(``coarse_space_study.py``). The exact inverse of C + beta M keeps that limit for any beta > 0
(:class:`sinternet.soft_modes.solvers.ShiftedFactor`). This study measures, on the final states
that ``bench_scaling.py --keep-positions DIR`` kept, per state and per shift beta /
lambda_max: the factorisation's time and fill, the CG iterations and time to the fix's tol
1e-4 and 1e-6, the share of the mass norm missed against the direct m -> 0 solve (without the
null-space part), and the null-space part itself (what the m -> 0 limit does not allow);
M^-1-CG (the fix's solve, in Python) for comparison. The system is Eq. (1) (no young contacts);
``amin`` 0.01.

Usage::

    python workflows/shifted_factor_study.py --positions DIR [DIR ...] [--cases implicit]
        [--shifts 1e-9 1e-12] [--max-n 128000] [--output PATH]
    python workflows/shifted_factor_study.py --fast   (the test suite: fresh 150- and 400-disc
        packings)
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_scaling import RESULTS, packing  # noqa: E402
from check_final_states import states  # noqa: E402

from sinternet.soft_modes.check import resolve  # noqa: E402
from sinternet.soft_modes.floppy import null_part  # noqa: E402
from sinternet.soft_modes.solvers import ShiftedFactor, mass_error, mass_preconditioner, pcg  # noqa: E402
from sinternet.soft_modes.viscous_system import viscous_system  # noqa: E402
from sinternet_studies.results import write_study  # noqa: E402

TOLS = (1e-4, 1e-6)
MAXITER = 200000


def solve_row(system, resolved, precondition, tol: float) -> dict:
    """One CG solve to ``tol``: iterations, seconds, missed and null part (mass norm)."""
    start = time.perf_counter()
    v, its = pcg(system, precondition, tol, MAXITER)
    seconds = time.perf_counter() - start
    nul = null_part(resolved.modes, v)
    m = system.mass
    return {
        "tol": tol,
        "iterations": its,
        "seconds": seconds,
        "missed": mass_error(v - nul, resolved.v, m),
        "null_part": float(np.sqrt(np.sum(m * nul**2) / np.sum(m * resolved.v**2))),
    }


def state_row(n: int, tend: float, case: str, x: np.ndarray, radii, shifts) -> dict:
    """Every solver on one state."""
    system = viscous_system(x[:, :2], radii)
    start = time.perf_counter()
    resolved = resolve(system, x[:, :2])
    row = {"n": n, "tend_s": tend, "case": case, "direct_seconds": time.perf_counter() - start}
    row["mass_cg"] = [solve_row(system, resolved, mass_preconditioner(system), t) for t in TOLS]
    row["shifted"] = []
    for shift in shifts:
        start = time.perf_counter()
        factor = ShiftedFactor(system, shift)
        entry = {"shift": shift, "factor_seconds": time.perf_counter() - start}
        entry["fill"] = factor.nnz
        entry["solves"] = [solve_row(system, resolved, factor, t) for t in TOLS]
        row["shifted"].append(entry)
    return row


def table(rows: list[dict]) -> str:
    """Markdown: one line per state and solver."""
    lines = [
        "| discs | t (s) | case | solver | factor (s), fill | tol 1e-4: iterations, s, missed, "
        "null part | tol 1e-6: the same |",
        "|---|---|---|---|---|---|---|",
    ]

    def cells(solves: list[dict]) -> str:
        return " | ".join(
            f"{s['iterations']}, {s['seconds']:.2g} s, {s['missed']:.2g}, {s['null_part']:.1g}"
            for s in solves
        )

    for r in rows:
        head = f"| {r['n']} | {r['tend_s']:g} | {r['case']} |"
        lines.append(f"{head} M^-1 CG (the fix) | – | {cells(r['mass_cg'])} |")
        for e in r["shifted"]:
            lines.append(
                f"{head} LU(C + {e['shift']:g} λ_max M) | {e['factor_seconds']:.2g} s, "
                f"{e['fill']:.2g} | {cells(e['solves'])} |"
            )
    return "\n".join(lines) + "\n"


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--positions", type=Path, nargs="+", default=[])
    ap.add_argument("--cases", default="implicit", help="comma-separated cases to study")
    ap.add_argument("--shifts", type=float, nargs="+", default=[1e-9, 1e-12])
    ap.add_argument("--max-n", type=int, default=128000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--fast", action="store_true", help="fresh 150/400-disc packings")
    ap.add_argument("--output", type=Path, default=RESULTS / "shifted_factor_study.json")
    args = ap.parse_args(argv)
    rows = []
    if args.fast:
        for n in (150, 400):
            x, radii = packing(n, args.seed)
            rows.append(state_row(n, 0.0, "packing", x, radii, args.shifts))
    elif not args.positions:
        ap.error("give --positions DIR (of bench_scaling.py --keep-positions) or --fast")
    cases = set(args.cases.split(","))
    for n, tend, _, case, path in states(args.positions, args.max_n):
        if case in cases:
            _, radii = packing(n, args.seed)
            rows.append(state_row(n, tend, case, np.load(path), radii, args.shifts))
            print("\n".join(table(rows[-1:]).splitlines()[2:]), flush=True)
    result = {"positions": [str(p) for p in args.positions], "rows": rows}
    note = (
        "CG on C V = b of each state, preconditioned by M^-1 (the fix's) or by a sparse LU of "
        "C + beta M, against the direct m -> 0 solve. Missed: share of the mass norm (without "
        "the null-space part); null part: the solution's part along the mechanisms (0 in the "
        "m -> 0 limit), same norm. One core, other work running."
    )
    write_study(args.output, result, "shifted_factor_study.py", argv, note, table(rows))
    return result


if __name__ == "__main__":
    main()
