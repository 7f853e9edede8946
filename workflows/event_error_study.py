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
* ``pass``, ``land``: the same with ``gaps pass`` (a closing gap passes into contact within the
  step, a young contact from the next step on) and ``gaps land`` (the step is cut to land on
  it); ``global_step``: no young contacts, gaps land (the fix's own step rule at tol 1e-10);
* ``reference``: tol 1e-10 adaptive 0.01 hfloor 1e-5;
* ``reference_check`` (``--check-seeds``): the reference at adaptive 0.003 hfloor 3e-6, which
  bounds the reference's own step error.

Per seed and case (``--cases``): steps, the RMS of |x - x_ref| over the RMS displacement of the
reference, and max |x - x_ref| / R.  Output: JSON (``--output``) and a markdown table next to it.

Usage::

    python workflows/event_error_study.py [--seeds S ...] [--check-seeds S ...] [--tend T]
        [--cases implicit,pass,...] [--output PATH] [--fast]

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

from bench_overdamped import contact_errors, errors, launch, read_contacts, write_data  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"

R = 40e-6  # m
CIRCLE = 640e-6  # m, the random50 preset's circle
H0 = 1e-3 * R  # the packing's initial overlap, the scale of the jitter
SEEDS = list(range(10, 22)) + [47, 58, 111]  # the findings' 15 layers
_STEP = "adaptive 0.1 hfloor 3e-4"
SETTINGS = {
    "implicit": f"tol 1e-10 {_STEP} young 0.5 gaps implicit resume yes",
    "implicit_default_tol": f"tol 1e-5 {_STEP} young 0.5 gaps implicit resume yes",
    "pass": f"tol 1e-10 {_STEP} young 0.5 gaps pass resume yes",
    "land": f"tol 1e-10 {_STEP} young 0.5 gaps land resume yes",
    "global_step": f"tol 1e-10 {_STEP}",
    "reference": "tol 1e-10 adaptive 0.01 hfloor 1e-5",
    "reference_check": "tol 1e-10 adaptive 0.003 hfloor 3e-6",
}
# the cases compared with the reference (the reference and its check are run for them)
CASES = ["implicit", "implicit_default_tol", "pass", "land", "global_step"]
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
        "compute ids all property/local patom1 patom2 cutoff radius\n"
        "compute pc all pair/local p1 cutoff radius\n"
        f"variable t equal time\nfix halt all halt 1 v_t >= {tend * (1 - 1e-12)!r} "
        "error continue\nrun 1000000000\n"
        'print "FINAL $(step) $(time:%.17g) $(f_integ[5])"\n'
        "write_dump all custom final.dump id x y modify sort id format float %.17g\n"
        # (N_s at the end: with young contacts the fix's balance at the last positions)
        "write_dump all local final.contacts c_ids[1] c_ids[2] c_pc modify format float %.17g\n"
    )


def final_positions(work: Path, name: str, keywords: str, tend: float) -> tuple[dict, dict]:
    """One run in ``work/name`` on ``work/layer.data``: its final positions (``xy``) and
    contact forces (``contacts``: {(id1, id2): N_s}), and its counts."""
    d, _, out = launch(work, name, keywords, script(keywords, tend), 1)
    final = {
        "xy": np.loadtxt(d / "final.dump", skiprows=9)[:, 1:3],
        "contacts": read_contacts(d / "final.contacts"),
    }
    return final, out


def error_of(state: dict, ref: dict, x0: np.ndarray) -> dict:
    """bench_overdamped's errors in R (RMS |xy - ref| over the reference's RMS displacement
    from x0, max |xy - ref| / R, ...), with that displacement in R, and of the force network:
    the RMS of N_s - N_s,ref on the shared contacts over the reference's mean |N_s| on them
    (``ns_rms_over_mean_abs``), the share of contacts in one run only, and the shares of
    attractive contacts (``attractive``, ``attractive_ref``)."""
    xy, rxy = state["xy"], ref["xy"]
    e = errors(xy, rxy, x0, R)
    e["rms_displacement_over_R"] = float(np.sqrt(np.mean(np.sum((rxy - x0) ** 2, axis=1))) / R)
    e.update(contact_errors(state["contacts"], ref["contacts"]))
    for key, c in (("attractive", state["contacts"]), ("attractive_ref", ref["contacts"])):
        e[key] = float(np.mean(np.array(list(c.values())) < 0.0))
    return e


def study_seed(seed: int, tend: float, cases: list[str], check: bool, work: Path) -> dict:
    """The reference (and its check) and every case on one layer."""
    x, radii = layer(seed)
    sub = work / f"seed{seed}"
    sub.mkdir()
    write_data(sub / "layer.data", x, radii)
    ref, rref = final_positions(sub, "reference", SETTINGS["reference"], tend)
    row = {"seed": seed, "tend_s": tend, "steps": {"reference": rref["steps"]}, "errors": {}}
    for case in cases:
        state, r = final_positions(sub, case, SETTINGS[case], tend)
        row["steps"][case] = r["steps"]
        row["errors"][case] = error_of(state, ref, x)
    if check:
        chk, rchk = final_positions(sub, "reference_check", SETTINGS["reference_check"], tend)
        row["steps"]["reference_check"] = rchk["steps"]
        row["reference_check_error"] = error_of(ref, chk, x)
    return row


def table(results: dict) -> str:
    """The markdown table of the results, one row per seed, and the counts within the goal."""
    cases = results["cases"]
    lines = [
        "# event_error_study results",
        "",
        f"Written by `python workflows/event_error_study.py {results['argv']}`. Each case "
        f"against the event-resolving reference ({SETTINGS['reference']}) on 50-disc layers, "
        f"from timestep 1 s to {results['tend_s']:g} s. Per case: steps, RMS |dx| over the "
        "reference's RMS displacement (%), max |dx| / R; * = not within 1 % and 0.01 R; N_s %: "
        "the RMS of N_s - N_s,ref on the shared contacts over the reference's mean |N_s| on them "
        "(the force network at the end). Reference check: the reference against the same at "
        "adaptive 0.003.",
        "",
        "Cases:",
        "",
        *[f"- `{c}`: {SETTINGS[c]}" for c in cases],
        "",
        "| seed | reference steps | "
        + " | ".join(f"{c}: steps, RMS %, max / R, N_s %" for c in cases)
        + " | reference check: RMS %, max / R, N_s % |",
        "|---|---|" + "---|" * len(cases) + "---|",
    ]
    for r in results["rows"]:
        c = r.get("reference_check_error")
        chk = (
            f"{100 * c['rms_dx_over_rms_displacement']:.2g}, {c['max_dx_over_R']:.2g}, "
            f"{100 * c['ns_rms_over_mean_abs']:.2g}"
            if c
            else "-"
        )
        cells = []
        for case in cases:
            e = r["errors"][case]
            mark = "" if within_goal(e) else " *"
            cells.append(
                f"{r['steps'][case]}, {100 * e['rms_dx_over_rms_displacement']:.2f}, "
                f"{e['max_dx_over_R']:.2e}{mark}, {100 * e['ns_rms_over_mean_abs']:.2g}"
            )
        lines.append(
            f"| {r['seed']} | {r['steps']['reference']} | " + " | ".join(cells) + f" | {chk} |"
        )
    n = len(results["rows"])
    ns = {c: [100 * r["errors"][c]["ns_rms_over_mean_abs"] for r in results["rows"]] for c in cases}
    lines += [
        "",
        "N_s % over the layers (median, worst): "
        + ", ".join(f"{c} {np.median(v):.2g}, {max(v):.2g}" for c, v in ns.items())
        + ".",
        "",
        f"Within the goal (of {n} layers): "
        + ", ".join(f"{c} {results['within_goal'][c]}" for c in cases)
        + ".",
    ]
    return "\n".join(lines) + "\n"


def within_goal(e: dict) -> bool:
    """The goal of #11 for one error: RMS <= 1 % of the RMS displacement, max <= 0.01 R."""
    return e["rms_dx_over_rms_displacement"] <= GOAL_RMS and e["max_dx_over_R"] <= GOAL_MAX


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=SEEDS)
    ap.add_argument("--check-seeds", type=int, nargs="*", default=[58])
    ap.add_argument("--tend", type=float, default=3000.0)
    ap.add_argument(
        "--cases",
        default=",".join(CASES),
        help=f"comma-separated, of {', '.join(CASES)} (default: all)",
    )
    ap.add_argument("--output", type=Path, default=RESULTS / "event_error_study.json")
    ap.add_argument("--fast", action="store_true", help="seeds 58 and 47 to 500 s")
    args = ap.parse_args(argv)
    if args.fast:
        args.seeds, args.check_seeds, args.tend = [58, 47], [58], 500.0
    if not args.tend > 0.0:
        ap.error(f"--tend {args.tend}: the end time must be > 0 (s)")
    cases = [c for c in args.cases.split(",") if c]
    unknown = [c for c in cases if c not in CASES]
    if unknown or not cases:
        ap.error(f"--cases {args.cases!r}: choose from {', '.join(CASES)}")
    rows = []
    with tempfile.TemporaryDirectory(prefix="event_error_") as tmp:
        for seed in args.seeds:
            rows.append(study_seed(seed, args.tend, cases, seed in args.check_seeds, Path(tmp)))
            errs = rows[-1]["errors"]
            print(
                f"seed {seed}: "
                + ", ".join(
                    f"{c} {100 * e['rms_dx_over_rms_displacement']:.2f} % {e['max_dx_over_R']:.2e} R"
                    for c, e in errs.items()
                ),
                flush=True,
            )
    results = {
        "argv": " ".join(sys.argv[1:] if argv is None else argv),
        "tend_s": args.tend,
        "radius_m": R,
        "settings": SETTINGS,
        "cases": cases,
        "rows": rows,
        "within_goal": {c: sum(within_goal(r["errors"][c]) for r in rows) for c in cases},
    }
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(results, indent=2) + "\n")
    args.output.with_suffix(".md").write_text(table(results))
    return results


if __name__ == "__main__":
    main()
