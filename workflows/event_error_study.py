"""Study: the implicit setting's error at contact events, against runs that resolve them (#11).

The accuracy figures of ``bench_scaling`` compare runs of one step rule at different tols: they
measure the solver.  Here the reference resolves every contact event with the global step (no
young contacts, no implicit gaps), so the difference is the error of taking the events inside
the step (``young 0.5 gaps implicit resume yes``, the setting of ``run.od_events = "implicit"``).

The layers are small enough for a fine reference: 50 copper discs of R = 40 um, the packing
module's random layer in a circle of 640 um (``random_packing(n=50, radius=40e-6,
circle_diameter=640e-6, seed=S)``), positions moved by up to 0.5e-3 R so that the overlaps
differ (the tests' ``packing50``).  Every run is a fresh ``lmp`` process on one rank, from
``timestep 1`` (for the implicit setting 60 times its first step), to ``--tend`` (3 000 s).

* ``implicit``: tol 1e-10 adaptive 0.1 hfloor 3e-4 young 0.5 gaps implicit resume yes;
* ``implicit_default_tol``: the same at the fix's default tol 1e-5 (what a run gets);
* ``reference``: tol 1e-10 adaptive 0.01 hfloor 1e-5;
* ``reference_check`` (``--check-seeds``): the reference at adaptive 0.003 hfloor 3e-6, which
  bounds the reference's own step error.

Per seed: steps of the runs, the RMS of |x - x_ref| over the RMS displacement of the reference,
and max |x - x_ref| / R.  Output: JSON (``--output``) and a markdown table next to it.

Usage::

    python workflows/event_error_study.py [--seeds S ...] [--check-seeds S ...] [--tend T]
        [--output PATH] [--fast]

``--fast`` (the test suite): seeds 58 and 47 to 500 s, seed 58 checked.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_overdamped import launch, write_data  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"

R = 40e-6  # m
CIRCLE = 640e-6  # m, the random50 preset's circle
H0 = 1e-3 * R  # the packing's initial overlap, the scale of the jitter
SEEDS = list(range(10, 22)) + [47, 58, 111]  # the findings' 15 layers
SETTINGS = {
    "implicit": "tol 1e-10 adaptive 0.1 hfloor 3e-4 young 0.5 gaps implicit resume yes",
    "implicit_default_tol": "tol 1e-5 adaptive 0.1 hfloor 3e-4 young 0.5 gaps implicit resume yes",
    "reference": "tol 1e-10 adaptive 0.01 hfloor 1e-5",
    "reference_check": "tol 1e-10 adaptive 0.003 hfloor 3e-6",
}
# the goal of issue #11 for the error against a converged run
GOAL_RMS, GOAL_MAX = 0.01, 0.01


def layer(seed: int, jitter: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """The 50-disc layer of ``seed``: positions (50, 2) and radii (m)."""
    from sinternet.packing import random_packing

    p = random_packing(n=50, radius=R, circle_diameter=CIRCLE, seed=seed)
    x = np.asarray(p.positions, dtype=float)[:, :2]
    rng = np.random.default_rng(seed)
    x = x + rng.uniform(-jitter * H0, jitter * H0, size=x.shape)
    return x, np.asarray(p.radii, dtype=float)


def script(keywords: str, tend: float) -> str:
    """The input of one run: Eq. (1) with amin 0.01, newton off, skin 0.1 R, from timestep 1 s
    to ``tend`` (the adaptive step lands on it)."""
    from sinternet.physics import COPPER

    return (
        "units si\ndimension 2\natom_style sphere\nnewton off\ncomm_modify vel yes\n"
        "boundary f f p\natom_modify map array\nread_data layer.data\n"
        f"pair_style sinter/coble amin 0.01\npair_coeff * * {COPPER.pair_coeff_args()}\n"
        f"neighbor {0.1 * R!r} bin\nneigh_modify delay 0 every 1 check yes\n"
        f"fix integ all sinter/overdamped {keywords} stoptime {tend!r}\n"
        "fix e2d all enforce2d\ntimestep 1\nthermo 0\n"
        f"variable t equal time\nfix halt all halt 1 v_t >= {tend * (1 - 1e-12)!r} "
        "error continue\nrun 1000000000\n"
        'print "FINAL $(step) $(time:%.17g) $(f_integ[5])"\n'
        "write_dump all custom final.dump id x y modify sort id format float %.17g\n"
    )


def final_positions(work: Path, name: str, keywords: str, tend: float) -> tuple[np.ndarray, dict]:
    """One run in ``work/name`` on ``work/layer.data``: its final positions and its counts."""
    d, _, out = launch(work, name, keywords, script(keywords, tend), 1)
    return np.loadtxt(d / "final.dump", skiprows=9)[:, 1:3], out


def error_of(xy: np.ndarray, ref: np.ndarray, x0: np.ndarray) -> dict:
    """RMS |xy - ref| over the reference's RMS displacement from x0, and max |xy - ref| / R."""
    e = np.hypot(*(xy - ref).T)
    disp = float(np.sqrt(np.mean(np.sum((ref - x0) ** 2, axis=1))))
    return {
        "rms_over_rms_displacement": float(np.sqrt(np.mean(e**2)) / disp),
        "max_over_R": float(e.max() / R),
        "rms_displacement_over_R": disp / R,
    }


def study_seed(seed: int, tend: float, check: bool, work: Path) -> dict:
    """The implicit run and the reference (and its check) on one layer."""
    x, radii = layer(seed)
    sub = work / f"seed{seed}"
    sub.mkdir()
    write_data(sub / "layer.data", x, radii)
    ref, rref = final_positions(sub, "reference", SETTINGS["reference"], tend)
    imp, rimp = final_positions(sub, "implicit", SETTINGS["implicit"], tend)
    dflt, rdflt = final_positions(sub, "default_tol", SETTINGS["implicit_default_tol"], tend)
    row = {
        "seed": seed,
        "tend_s": tend,
        "steps": {
            "implicit": rimp["steps"],
            "implicit_default_tol": rdflt["steps"],
            "reference": rref["steps"],
        },
        "loop_seconds": {"implicit": rimp["loop_seconds"], "reference": rref["loop_seconds"]},
        "error": error_of(imp, ref, x),
        "error_default_tol": error_of(dflt, ref, x),
    }
    if check:
        chk, rchk = final_positions(sub, "reference_check", SETTINGS["reference_check"], tend)
        row["steps"]["reference_check"] = rchk["steps"]
        row["reference_check_error"] = error_of(ref, chk, x)
    return row


def table(results: dict) -> str:
    """The markdown table of the results, one row per seed, and the count within the goal."""
    lines = [
        "# event_error_study results",
        "",
        f"Written by `python workflows/event_error_study.py {results['argv']}`. The implicit "
        f"setting ({SETTINGS['implicit']}) against the event-resolving reference "
        f"({SETTINGS['reference']}) on 50-disc layers, from timestep 1 s to "
        f"{results['tend_s']:g} s. Error: RMS |dx| over the reference's RMS displacement, "
        "max |dx| / R. Reference check: the reference against the same at adaptive 0.003.",
        "",
        "| seed | steps implicit / reference | RMS err (%) | max err / R | within 1 % and 0.01 R "
        "| at tol 1e-5: RMS (%), max / R | reference check: RMS (%), max / R |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in results["rows"]:
        e = r["error"]
        c = r.get("reference_check_error")
        chk = f"{100 * c['rms_over_rms_displacement']:.2g}, {c['max_over_R']:.2g}" if c else "-"
        ok = "yes" if within_goal(r) else "no"
        d = r["error_default_tol"]
        lines.append(
            f"| {r['seed']} | {r['steps']['implicit']} / {r['steps']['reference']} | "
            f"{100 * e['rms_over_rms_displacement']:.2f} | {e['max_over_R']:.2e} | {ok} | "
            f"{100 * d['rms_over_rms_displacement']:.2f}, {d['max_over_R']:.2e} | {chk} |"
        )
    lines += [
        "",
        f"Within the goal: {results['within_goal']} of {len(results['rows'])} layers "
        f"({results['within_goal_default_tol']} at tol 1e-5).",
    ]
    return "\n".join(lines) + "\n"


def within_goal(row: dict, key: str = "error") -> bool:
    """The goal of #11: RMS <= 1 % of the RMS displacement and max <= 0.01 R."""
    e = row[key]
    return e["rms_over_rms_displacement"] <= GOAL_RMS and e["max_over_R"] <= GOAL_MAX


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=SEEDS)
    ap.add_argument("--check-seeds", type=int, nargs="*", default=[58])
    ap.add_argument("--tend", type=float, default=3000.0)
    ap.add_argument("--output", type=Path, default=RESULTS / "event_error_study.json")
    ap.add_argument("--fast", action="store_true", help="seeds 58 and 47 to 500 s")
    args = ap.parse_args(argv)
    if args.fast:
        args.seeds, args.check_seeds, args.tend = [58, 47], [58], 500.0
    if not args.tend > 0.0:
        ap.error(f"--tend {args.tend}: the end time must be > 0 (s)")
    rows = []
    with tempfile.TemporaryDirectory(prefix="event_error_") as tmp:
        for seed in args.seeds:
            rows.append(study_seed(seed, args.tend, seed in args.check_seeds, Path(tmp)))
            e = rows[-1]["error"]
            print(
                f"seed {seed}: {100 * e['rms_over_rms_displacement']:.2f} % RMS, "
                f"{e['max_over_R']:.2e} R",
                flush=True,
            )
    results = {
        "argv": " ".join(sys.argv[1:] if argv is None else argv),
        "tend_s": args.tend,
        "radius_m": R,
        "settings": SETTINGS,
        "rows": rows,
        "within_goal": sum(within_goal(r) for r in rows),
        "within_goal_default_tol": sum(within_goal(r, "error_default_tol") for r in rows),
    }
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(results, indent=2) + "\n")
    args.output.with_suffix(".md").write_text(table(results))
    return results


if __name__ == "__main__":
    main()
