"""Study: which tol should fix sinter/overdamped take by default? (issue #11)

For each random layer (``--sizes`` x ``--seeds``, area fraction 0.8) it runs
``workflows/bench_scaling.py`` with the implicit setting (``young 0.5 gaps implicit resume
yes``, adaptive 0.1) at tol 1e-4 and 1e-5 against tol 1e-8 with the same step rule, the
reference, and tabulates per layer the error (RMS |dx| over the RMS displacement, max |dx| / R,
discs beyond 0.01 R) and the CG iterations per step; per size, how many layers each tol leaves
beyond the accuracy goal (1 % RMS or 0.01 R). A reference that fails (the rounding floor of
tol 1e-8 on large layers) leaves its layer out, named.

Usage::

    python workflows/default_tol_study.py --sizes 500 1000 --seeds 1 2 3 4 [--tend 1e4]
        [--work DIR] [--output PATH]
    python workflows/default_tol_study.py --collect DIR [DIR ...]   (tabulate runs already
        made into DIR/n{N}_s{S}/bench.json)
    python workflows/default_tol_study.py --fast   (the test suite: 150 discs to 1e3 s)
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_scaling  # noqa: E402

from sinternet_studies.results import write_study  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
#: the setting of every case but its tol (bench_scaling's implicit case, maxiter raised)
SETTING = "adaptive 0.1 hfloor 3e-4 young 0.5 gaps implicit resume yes maxiter 50000"
#: the tols compared, by bench_scaling case name ("implicit" is its own tol 1e-4 case)
TOLS = {"implicit": 1e-4, "tol5": 1e-5}
REFERENCE_TOL = 1e-8
#: the accuracy goal of issue #11
RMS_GOAL, MAX_GOAL = 0.01, 0.01


def bench_argv(n: int | str, seed: int | str, tend: float | str, out: Path) -> list[str]:
    """bench_scaling's arguments for one layer (strings: placeholders, for the table's note)."""
    return [
        "--sizes", str(n), "--tends", tend if isinstance(tend, str) else f"{tend:g}", "--seed", str(seed),
        "--cases", "implicit,reference,tol5",
        "--extra", f"tol5=tol 1e-5 {SETTING}",
        "--extra", f"tight=tol {REFERENCE_TOL:g} {SETTING}",
        "--reference-case", "tight", "--skin", "1", "--output", str(out),
    ]  # fmt: skip


def layer_row(bench: dict) -> dict:
    """One layer's figures from its bench_scaling output."""
    rows = {r["case"]: r for r in bench["rows"]}
    first = next(iter(rows.values()))
    row = {"n": first["n"], "seed": bench["seed"], "tend_s": first["tend_s"]}
    if "reference" not in rows:
        row["reference_failed"] = "; ".join(f["error"] for f in bench.get("failed", []))[:300]
        return row
    row["cg_per_step"] = {f"{REFERENCE_TOL:g}": rows["reference"]["cg_per_step"]}
    for case, tol in TOLS.items():
        if case not in rows or rows[case].get("error") is None:
            raise ValueError(f"n {row['n']} seed {row['seed']}: the benchmark has no {case} row")
        r = rows[case]
        e = r["error"]
        row["cg_per_step"][f"{tol:g}"] = r["cg_per_step"]
        row[f"{tol:g}"] = {
            "rms": e["rms_dx_over_rms_displacement"],
            "max_over_R": e["max_dx_over_R"],
            "discs_over_0.01R": e["discs_over_0.01R"],
            "within_goal": e["rms_dx_over_rms_displacement"] <= RMS_GOAL
            and e["max_dx_over_R"] <= MAX_GOAL,
        }
    return row


def summary(rows: list[dict]) -> dict:
    """Per size and tol: layers compared, and those beyond the goal."""
    out: dict = {}
    for r in rows:
        if "reference_failed" in r:
            continue
        size = out.setdefault(str(r["n"]), {f"{t:g}": [0, 0] for t in TOLS.values()})
        for t in TOLS.values():
            size[f"{t:g}"][0] += 1
            size[f"{t:g}"][1] += 0 if r[f"{t:g}"]["within_goal"] else 1
    return out


def table(rows: list[dict]) -> str:
    """The markdown table: one row per layer, then the count per size."""
    lines = [
        "| discs | seed | t (s) | tol 1e-4: RMS, max / R, discs > 0.01 R | tol 1e-5: RMS, max / R, "
        "discs > 0.01 R | CG iterations per step, 1e-4 / 1e-5 / 1e-8 |",
        "|---|---|---|---|---|---|",
    ]

    def cell(e: dict) -> str:
        mark = "" if e["within_goal"] else " **(beyond the goal)**"
        return f"{100 * e['rms']:.2g} %, {e['max_over_R']:.2g}, {e['discs_over_0.01R']}{mark}"

    for r in sorted(rows, key=lambda r: (r["tend_s"], r["n"], r["seed"])):
        head = f"| {r['n']} | {r['seed']} | {r['tend_s']:g} |"
        if "reference_failed" in r:
            lines.append(f"{head} reference failed: {r['reference_failed'][:160]} | | |")
            continue
        cg = r["cg_per_step"]
        lines.append(
            f"{head} {cell(r['0.0001'])} | {cell(r['1e-05'])} | "
            f"{cg['0.0001']:.0f} / {cg['1e-05']:.0f} / {cg['1e-08']:.0f} |"
        )
    lines += ["", "| t (s) | discs | layers beyond the goal at tol 1e-4 | at tol 1e-5 |"]
    lines.append("|---|---|---|---|")
    for tend in sorted({r["tend_s"] for r in rows}):
        counts = summary([r for r in rows if r["tend_s"] == tend])
        for n, s in sorted(counts.items(), key=lambda kv: int(kv[0])):
            a, b = s["0.0001"], s["1e-05"]
            lines.append(f"| {tend:g} | {n} | {a[1]} of {a[0]} | {b[1]} of {b[0]} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[500, 1000])
    ap.add_argument("--seeds", type=int, nargs="*", default=[1, 2, 3, 4])
    ap.add_argument("--tend", type=float, default=1e4)
    ap.add_argument("--work", type=Path, default=None, help="keep the runs here")
    ap.add_argument("--collect", type=Path, nargs="*", default=None, help="tabulate these")
    ap.add_argument("--fast", action="store_true", help="one 150-disc layer to 1e3 s")
    ap.add_argument("--output", type=Path, default=RESULTS / "default_tol_study.json")
    args = ap.parse_args(argv)
    if args.fast:
        args.sizes, args.seeds, args.tend = [150], [1], 1e3
    benches = []
    if args.collect is not None:
        for d in args.collect:
            benches += [json.loads(p.read_text()) for p in sorted(d.glob("*/bench.json"))]
    else:
        work = args.work or Path(tempfile.mkdtemp(prefix="default_tol_"))
        for n in args.sizes:
            for seed in args.seeds:
                out = work / f"n{n}_s{seed}" / "bench.json"
                out.parent.mkdir(parents=True, exist_ok=True)
                benches.append(bench_scaling.main(bench_argv(n, seed, args.tend, out)))
                print(table([layer_row(benches[-1])]).splitlines()[2], flush=True)
    rows = [layer_row(b) for b in benches]
    result = {"setting": SETTING, "goal": {"rms": RMS_GOAL, "max_over_R": MAX_GOAL},
              "rows": rows, "summary": summary(rows)}  # fmt: skip
    layer = " ".join(bench_argv("N", "SEED", "T", Path("DIR/bench.json")))
    note = (
        f"random layers (area fraction 0.8), the setting `{SETTING}` at tol 1e-4 and 1e-5 "
        "against tol 1e-8 with the same step rule. Goal: RMS <= 1 % of the RMS displacement "
        "and max <= 0.01 R. Each layer is one run of `python workflows/bench_scaling.py "
        + layer.replace(SETTING, "...")
        + "` (... the setting)."
    )
    write_study(args.output, result, "default_tol_study.py", argv, note, table(rows))
    return result


if __name__ == "__main__":
    main()
