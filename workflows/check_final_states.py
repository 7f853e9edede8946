"""Study: is the fix's solve resolved at the final states of the scaling benchmark?

For every overdamped case whose final positions ``workflows/bench_scaling.py --keep-positions
DIR`` kept (files ``n{N}_t{T}_p{P}_{case}.npy``), the state is checked as ``sinternet
check-solve`` checks it (:func:`sinternet.soft_modes.check.check_state`): the fix's M^-1 CG at
the case's own ``tol`` (and at every ``--tols``) against a direct solve of the m -> 0 limit,
disc by disc. The radii are the benchmark's (its cached packings); ``amin`` 0.01 as in its
input. Output: JSON and a markdown table next to it.

Usage::

    python workflows/check_final_states.py --positions DIR [DIR ...] [--tols 1e-6 1e-8]
        [--max-n 32000] [--tols-max-n 32000] [--case-tol NAME=TOL ...] [--output PATH]
    python workflows/check_final_states.py --fast   (the test suite: fresh 150- and 400-disc
        packings, no runs)
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_scaling import CASES, RESULTS, packing  # noqa: E402

from sinternet.errors import UserError  # noqa: E402
from sinternet.soft_modes.check import compare, resolve  # noqa: E402
from sinternet.soft_modes.viscous_system import viscous_system  # noqa: E402
from sinternet_studies.results import write_study  # noqa: E402

#: the CG's iteration limit at each tol (the fix's at 8 000 discs in the benchmark: 20 000)
MAXITER = 50000

NAME = re.compile(r"^n(\d+)_t([0-9.e+]+)_p(\d+)_(\w+)\.npy$")
#: the cases the benchmark runs with other names for the same settings
ALIASES = {"reference": "tol 1e-7", "ref_perturbed": "tol 1e-7", "reference_fast": "tol 1e-6"}


def case_tol(case: str, extra: dict[str, float]) -> float | None:
    """The fix's tol of a benchmark case (None: not an overdamped case)."""
    if case in extra:
        return extra[case]
    setting = CASES.get(case, ALIASES.get(case, ""))
    if case == "explicit" or "tol" not in setting:
        return None
    return float(re.search(r"tol (\S+)", setting).group(1))


def states(dirs: list[Path], max_n: int):
    """(n, tend, ranks, case, positions) of every kept final state, smallest first."""
    found = []
    for d in dirs:
        for path in sorted(d.glob("n*_t*_p*_*.npy")):
            m = NAME.match(path.name)
            if m and int(m.group(1)) <= max_n:
                n, tend, ranks, case = int(m.group(1)), float(m.group(2)), int(m.group(3)), m[4]
                found.append((n, tend, ranks, case, path))
    return sorted(found, key=lambda s: (s[0], s[1], s[2], s[3]))


def check_row(n: int, tend: float, ranks: int, case: str, x, radii, tols: list[float]) -> dict:
    """The checks of one state at each tol (the first: the case's own); a tol whose CG does
    not converge in MAXITER iterations is recorded as such."""
    start = time.perf_counter()
    row = {"n": n, "tend_s": tend, "ranks": ranks, "case": case, "checks": []}
    system = viscous_system(x[:, :2], radii)
    try:
        resolved = resolve(system, x[:, :2])
    except UserError as exc:  # the check's own limits: recorded, the other states go on
        row.update(error=str(exc), seconds=time.perf_counter() - start)
        return row
    row["direct_seconds"] = time.perf_counter() - start
    for tol in tols:
        try:
            row["checks"].append(compare(system, resolved, radii, tol, MAXITER).as_dict())
        except UserError as exc:
            row["checks"].append({"tol": tol, "error": str(exc)})
    row["seconds"] = time.perf_counter() - start
    return row


def table(rows: list[dict]) -> str:
    """The markdown table of the rows."""
    lines = [
        "| discs | t (s) | ranks | case | floppy components (largest) | softest / λ_max | "
        "tol: missed, flagged | direct solve, all (s) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if "error" in r:
            lines.append(
                f"| {r['n']} | {r['tend_s']:g} | {r['ranks']} | {r['case']} | | | {r['error']} | |"
            )
            continue
        c0 = next((c for c in r["checks"] if "error" not in c), None)
        cells = "; ".join(
            f"{c['tol']:g}: CG did not converge in {MAXITER} iterations"
            if "error" in c
            else f"{c['tol']:g}: {100 * c['missed']:.3g} %, {c['flagged']}"
            + ("" if c["resolved"] else " (NOT resolved)")
            for c in r["checks"]
        )
        if c0 is None:
            lines.append(
                f"| {r['n']} | {r['tend_s']:g} | {r['ranks']} | {r['case']} | | | {cells} | |"
            )
            continue
        lines.append(
            f"| {r['n']} | {r['tend_s']:g} | {r['ranks']} | {r['case']} | "
            f"{c0['components']} ({c0['largest_component']}) | {c0['softest']:.2g} | {cells} | "
            f"{r['direct_seconds']:.1f}, {r['seconds']:.1f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--positions", type=Path, nargs="+", default=[])
    ap.add_argument("--tols", type=float, nargs="*", default=[], help="tols besides the case's")
    ap.add_argument("--max-n", type=int, default=32000)
    ap.add_argument(
        "--tols-max-n", type=int, default=32000, help="the --tols only up to this many discs"
    )
    ap.add_argument(
        "--case-tol", action="append", default=[], metavar="NAME=TOL", help="an --extra's tol"
    )
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--fast", action="store_true", help="fresh 150/400-disc packings, no runs")
    ap.add_argument("--output", type=Path, default=RESULTS / "check_final_states.json")
    args = ap.parse_args(argv)
    extra = {k: float(v) for k, v in (item.split("=", 1) for item in args.case_tol)}
    rows = []
    if args.fast:
        for n in (150, 400):
            x, radii = packing(n, args.seed)
            rows.append(check_row(n, 0.0, 1, "packing", x, radii, [1e-4, *args.tols]))
    elif not args.positions:
        ap.error("give --positions DIR (of bench_scaling.py --keep-positions) or --fast")
    for n, tend, ranks, case, path in states(args.positions, args.max_n):
        tol = case_tol(case, extra)
        if tol is None:
            continue
        _, radii = packing(n, args.seed)
        tols = [tol, *args.tols] if n <= args.tols_max_n else [tol]
        rows.append(check_row(n, tend, ranks, case, np.load(path), radii, tols))
        print(table(rows[-1:]).splitlines()[-1], flush=True)
    result = {"positions": [str(p) for p in args.positions], "rows": rows}
    note = (
        "the fix's solve at each final state of the scaling benchmark against a direct solve "
        "(doc/check_solve.md). Missed: share of the mass norm; flagged: discs off by more than "
        "the RMS speed."
    )
    write_study(args.output, result, "check_final_states.py", argv, note, table(rows))
    return result


if __name__ == "__main__":
    main()
