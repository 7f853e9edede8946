"""Benchmark: the inertia-free integrator (fix sinter/overdamped) at scale (issue #11).

Random layers of N discs (R = 127 um, copper at 1300 K) at the paper's area fraction 0.8 (the
circle grows with sqrt(N)), from ``sinternet.packing.random_packing(n=N, area_fraction=0.8,
seed=1)``, cached under ``workflows/results/cache/`` (git-ignored).  Each case is a fresh
``[mpiexec -n P] lmp`` process with the input of ``bench_overdamped.script`` (pair_style
sinter/coble amin 0.01, newton off), run to each end time of ``--tends``:

* ``driver``: overdamped at the driver's setting, tol 1e-4, adaptive 0.1 (growth 1.2);
* ``positions``: overdamped at the setting for positions, tol 5e-4, adaptive 0.3, growth 1.3
  (bench_overdamped's; tol 1e-3 with growth 1.5 was 1.4 % RMS off on the amorphous layer);
* ``driver_young``, ``positions_young``: the same with ``young 9e-4 gaps pass`` (new necks
  implicit per contact, gaps closing inside a step: the events no longer set the global step);
* ``events``: the driver's setting with ``young 0.5 gaps pass resume yes`` (new necks solved
  inside the step, gaps passing into contact, the step after a cut resumes);
* ``implicit``: the same with ``gaps implicit`` (run.od_events = "implicit"): a gap that closes
  within a step is solved inside it, its sintering force acting from its closing time on;
* ``explicit``: fix nve/sphere at dt = 0.5 s with m = 1e10 kg per particle (stable);
* ``reference``: overdamped tol 1e-7, adaptive 0.03 (AB2), the converged reference of the same
  layer (the error of the settings above is mostly their tolerance's: bench_overdamped's tol
  series); ``reference_check`` (adaptive 0.06) bounds its step-control error (AB2: error ~
  adaptive^2, so the reference carries about 1/3 of the difference between the two);
* ``--extra NAME=KEYWORDS`` adds overdamped cases (e.g. a new step-control keyword).
* every overdamped case carries ``maxiter 20000`` (at 8000 discs the fix's default 2000 CG
  iterations stop the driver's setting and the reference); ``--reference-case NAME`` runs another
  case's setting as the reference row (``reference_fast``, tol 1e-6 adaptive 0.06, or an
  ``--extra``) where the reference does not fit the time.

Per case: steps, CG iterations (``f_ID[5]``), LAMMPS loop time and process time, the histogram of
what limited each step (``f_ID[7]``, logged every step: 0 growth/stoptime, 1 a growing overlap,
2 a shrinking overlap, 3 a closing gap, 4 the skin limit), the steps per simulated second, the
wall time per disc per simulated second, and (where the reference was run) the error against
the reference: RMS |dx| over the RMS displacement and max |dx| / R.  Output: JSON
(``--output``), a log-log chart of cost against N per case (``*_cost.png``) and a markdown table
(``*.md``) next to the JSON.

Usage::

    python workflows/bench_scaling.py [--fast] [--sizes N ...] [--tends T ...] [--ranks P ...]
        [--cases driver,positions,explicit,reference] [--extra NAME=KEYWORDS] [--append]
        [--reference-max-n N] [--reference-case NAME] [--skin S] [--repeat K] [--output PATH]

``--fast`` (the test suite): 150 and 400 discs to 1e3 s on 1 rank.  ``--repeat K`` runs every
case K times, the rank counts interleaved (1, 2, 1, 2, ...): the loop time is the median, and
the 2-rank speed-up is also given per repeat (a run over the one right after it), so that the
machine's noise shows next to the ratio.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_overdamped import R, errors, launch, script, write_data  # noqa: E402

RESULTS = ROOT / "workflows" / "results"
CACHE = RESULTS / "cache"
AREA_FRACTION = 0.8
EXPLICIT = "explicit mass 1e10 dt 0.5"
# maxiter 20000 on every overdamped case: at 8000 discs the default 2000 CG iterations stop the
# driver's setting (tol 1e-4) at step 276 and the reference (tol 1e-7) at step 0
MAXITER = " maxiter 20000"
CASES = {
    "driver": "tol 1e-4 adaptive 0.1 hfloor 3e-4" + MAXITER,
    "positions": "tol 5e-4 adaptive 0.3 hfloor 3e-4 growth 1.3" + MAXITER,
    # young contacts implicit, gaps passing into contact inside a step (issue #11)
    "driver_young": "tol 1e-4 adaptive 0.1 hfloor 3e-4 young 9e-4 gaps pass" + MAXITER,
    "positions_young": "tol 5e-4 adaptive 0.3 hfloor 3e-4 growth 1.3 young 9e-4 gaps pass"
    + MAXITER,
    # contact events inside the step (run.od_events = "implicit"): every growing contact
    # implicit, gaps passing into contact, and the step after a cut resumes
    "events": "tol 1e-4 adaptive 0.1 hfloor 3e-4 young 0.5 gaps pass resume yes" + MAXITER,
    # ... and closing gaps solved inside the step from their closing time on (gaps implicit):
    # run.od_events = "implicit" since issue #11's last round
    "implicit": "tol 1e-4 adaptive 0.1 hfloor 3e-4 young 0.5 gaps implicit resume yes" + MAXITER,
    "explicit": EXPLICIT,
    "reference": "tol 1e-7 adaptive 0.03 hfloor 3e-4" + MAXITER,
    "reference_check": "tol 1e-7 adaptive 0.06 hfloor 3e-4" + MAXITER,
    # a cheaper reference for layers where the reference does not fit the time (--reference-case)
    "reference_fast": "tol 1e-6 adaptive 0.06 hfloor 3e-4" + MAXITER,
}
LIMIT_NAMES = ("growth", "growing_overlap", "shrinking_overlap", "closing_gap", "skin")
#: the per-step thermo columns of the overdamped cases (case_script, parse_steps)
STEP_COLUMNS = 8


def packing(n: int, seed: int = 1, cache: Path = CACHE) -> tuple[np.ndarray, np.ndarray]:
    """Positions (n, 2) and radii of the random layer of ``n`` discs at area fraction 0.8,
    from the cache if it holds it (random_packing is deterministic for a seed)."""
    path = cache / f"packing_n{n}_seed{seed}_af{AREA_FRACTION:g}.npz"
    if path.exists():
        d = np.load(path)
        return np.asarray(d["positions"], dtype=float)[:, :2], np.asarray(d["radii"], dtype=float)
    from sinternet.packing import random_packing

    p = random_packing(n=n, area_fraction=AREA_FRACTION, seed=seed)
    cache.mkdir(parents=True, exist_ok=True)
    np.savez(
        path,
        positions=np.asarray(p.positions),
        radii=np.asarray(p.radii),
        circle_diameter=p.circle_diameter,
    )
    return np.asarray(p.positions, dtype=float)[:, :2], np.asarray(p.radii, dtype=float)


def case_script(integrator: str, tend: float, skin: float = 0.1) -> str:
    """bench_overdamped's input (neighbor skin ``skin`` R), with the overdamped runs' thermo
    every step: dt, the step's limit f_ID[7], and the cumulative CG iterations f_ID[5], Newton
    passes f_ID[10], rounds of passes for closing gaps f_ID[17] and steps tried again at
    another dt f_ID[18] (every pass and round is one more CG solve of the whole layer)."""
    text = script(integrator, tend, skin)
    if integrator.startswith("explicit"):
        return text
    old = "thermo_style custom step time dt f_integ[1] f_integ[2] f_integ[5]\nthermo 1000000\n"
    if old not in text:
        raise RuntimeError(
            "bench_overdamped.script() changed its thermo lines: update bench_scaling.case_script"
        )
    return text.replace(
        old,
        "thermo_style custom step time dt f_integ[7] f_integ[5] f_integ[10] f_integ[17] "
        "f_integ[18]\nthermo_modify norm no\nthermo 1\n",
    )


def parse_steps(log: str) -> np.ndarray:
    """The per-step thermo rows (step, time, dt, limit, cumulative CG iterations, Newton
    passes, rounds for closing gaps, retried steps) of the last run of a log."""
    block = log.rsplit("Step ", 1)[-1].split("Loop time", 1)[0]
    rows = []
    for ln in block.splitlines()[1:]:
        w = ln.split()
        if len(w) == STEP_COLUMNS:
            try:
                rows.append([float(v) for v in w])
            except ValueError:
                continue
    return np.array(rows).reshape(-1, STEP_COLUMNS)


def run_case(
    work: Path, name: str, integrator: str, tend: float, ranks: int, skin: float = 0.1
) -> dict:
    """One fresh LAMMPS process on ``work/layer.data``; its counts, timings and final state."""
    d, log, out = launch(work, name, integrator, case_script(integrator, tend, skin), ranks)
    if not integrator.startswith("explicit"):
        rows = parse_steps(log)
        # the limit of each step taken: row k (k >= 1) is the state after step k, its dt the
        # next step's; the limit recorded on row k-1 chose step k's dt
        lim = rows[:-1, 3].astype(int) if len(rows) > 1 else np.zeros(0, dtype=int)
        out["limit_counts"] = {nm: int(np.sum(lim == k)) for k, nm in enumerate(LIMIT_NAMES)}
        out["logged_steps"] = int(rows[-1, 0]) if len(rows) else 0
        out["cg_per_step"] = out["cg_iterations"] / max(out["steps"], 1)
        # (cumulative since the fix was defined: the passes of its setup solve count too)
        for col, key in ((5, "passes"), (6, "gap_rounds"), (7, "retries")):
            out[f"{key}_per_step"] = (
                float(rows[-1, col]) / max(out["steps"], 1) if len(rows) else 0.0
            )
        out["dt_quantiles_s"] = [float(q) for q in np.quantile(rows[:, 2], [0.1, 0.5, 0.9])]
    out["_xy"] = np.loadtxt(d / "final.dump", skiprows=9)[:, 1:3]
    return out


def bench_size(
    n: int,
    tends: list[float],
    ranks_list: list[int],
    cases: dict,
    seed: int,
    reference: bool,
    work: Path,
    say,
    reference_setting: str = CASES["reference"],
    failed: list | None = None,
    keep: Path | None = None,
    perturb: float = 0.0,
    skin: float = 0.1,
    repeat: int = 1,
) -> list[dict]:
    """Every case of one layer size at every end time and rank count (``repeat`` times, the
    rank counts and cases interleaved; the reference once).  A case that LAMMPS stops (e.g. a
    CG that does not converge) goes to ``failed`` with its error line, and the others run on:
    no result is lost (without ``failed`` the error is raised)."""
    x, radii = packing(n, seed)
    rows = []

    def attempt(sub: Path, name: str, integ: str, tend: float, ranks: int, case: str):
        try:
            r = run_case(sub, name, integ, tend, ranks, skin)
            if keep is not None:  # the final positions, to compare runs of different processes
                keep.mkdir(parents=True, exist_ok=True)
                np.save(keep / f"n{n}_t{tend:g}_p{ranks}_{case}.npy", r["_xy"])
            return r
        except RuntimeError as exc:
            if failed is None:
                raise
            msg = next((ln for ln in str(exc).splitlines() if "ERROR" in ln), str(exc)[:300])
            failed.append({"n": n, "tend_s": tend, "ranks": ranks, "case": case, "error": msg})
            print(f"N={n} t={tend:g} p={ranks} {case}: failed: {msg}", flush=True)
            return None

    for tend in tends:
        sub = work / f"n{n}_t{tend:g}"
        sub.mkdir()
        write_data(sub / "layer.data", x, radii)
        ref_xy = None
        ref = None
        if reference:
            ref = attempt(sub, "reference", reference_setting, tend, max(ranks_list), "reference")
        if ref is not None:
            ref_xy = ref.pop("_xy")
            disp = np.hypot(*(ref_xy - x).T)
            rms_disp = float(np.sqrt(np.mean(disp**2)) / R)
            rows.append(row_of(n, tend, max(ranks_list), "reference", ref, rms_disp))
            say(rows[-1])
            if perturb > 0.0:  # the noise floor: the reference on a layer moved by ~perturb R
                pert = sub / "perturbed"
                pert.mkdir()
                rng = np.random.default_rng(seed)
                write_data(
                    pert / "layer.data", x + perturb * R * rng.standard_normal(x.shape), radii
                )
                rp = attempt(
                    pert, "reference", reference_setting, tend, max(ranks_list), "ref_perturbed"
                )
                if rp is not None:
                    rp["error"] = errors(rp.pop("_xy"), ref_xy, x)
                    rows.append(
                        row_of(n, tend, max(ranks_list), "reference_perturbed", rp, rms_disp)
                    )
                    say(rows[-1])
        runs: dict[tuple[int, str], list[dict]] = {}
        for k in range(repeat):  # interleaved: each repeat runs every rank count and case
            for ranks in ranks_list:
                for name, integ in cases.items():
                    if name != "reference":
                        run = f"{name}_p{ranks}" + (f"_r{k}" if k else "")
                        r = attempt(sub, run, integ, tend, ranks, name)
                        if r is not None:
                            runs.setdefault((ranks, name), []).append(r)
        for (ranks, name), done in runs.items():
            r = repeated(done)
            xy = r.pop("_xy")
            if ref_xy is not None:
                r["error"] = errors(xy, ref_xy, x)
            rows.append(row_of(n, tend, ranks, name, r, rms_disp if ref_xy is not None else None))
            say(rows[-1])
    return rows


def repeated(runs: list[dict]) -> dict:
    """One row from the repeats of a case: the first run's numbers, with the median loop time
    and every run's (``loop_seconds_runs``).  The runs must agree on steps and CG iterations
    (the same process on the same layer); else ``repeats_differ`` lists theirs."""
    r = dict(runs[0])
    if len(runs) > 1:
        r["loop_seconds_runs"] = [q["loop_seconds"] for q in runs]
        r["loop_seconds"] = float(np.median(r["loop_seconds_runs"]))
        counts = [(q["steps"], q.get("cg_iterations")) for q in runs]
        if len(set(counts)) > 1:
            r["repeats_differ"] = counts
    return r


def row_of(n: int, tend: float, ranks: int, name: str, r: dict, rms_disp) -> dict:
    """One result row: the case's numbers plus the per-disc, per-simulated-second cost."""
    r = dict(r, n=n, tend_s=tend, ranks=ranks, case=name)
    r["steps_per_simulated_s"] = r["steps"] / tend
    r["wall_per_disc_per_simulated_s"] = r["loop_seconds"] / (n * tend)
    if rms_disp is not None:
        r["rms_displacement_over_R"] = rms_disp
    return r


def derived(rows: list[dict]) -> dict:
    """Ratios measured side by side: overdamped over explicit wall time, steps relative to the
    smallest layer, 2-rank speedup."""
    key = {(r["n"], r["tend_s"], r["ranks"], r["case"]): r for r in rows}
    out = {"wall_over_explicit": [], "steps_over_smallest": [], "speedup_2_ranks": []}
    sizes = sorted({r["n"] for r in rows})
    for (n, tend, ranks, case), r in sorted(key.items()):
        if case in ("explicit", "reference", "reference_perturbed"):
            continue
        ex = key.get((n, tend, ranks, "explicit"))
        if ex:
            out["wall_over_explicit"].append(
                {
                    "n": n,
                    "tend_s": tend,
                    "ranks": ranks,
                    "case": case,
                    "ratio": r["loop_seconds"] / ex["loop_seconds"],
                }
            )
        small = key.get((sizes[0], tend, ranks, case))
        if small and n != sizes[0]:
            out["steps_over_smallest"].append(
                {
                    "n": n,
                    "n_smallest": sizes[0],
                    "tend_s": tend,
                    "ranks": ranks,
                    "case": case,
                    "ratio": r["steps"] / small["steps"],
                    "wall_per_disc_ratio": r["wall_per_disc_per_simulated_s"]
                    / small["wall_per_disc_per_simulated_s"],
                }
            )
        one = key.get((n, tend, 1, case))
        if ranks == 2 and one:
            w = {
                "n": n,
                "tend_s": tend,
                "case": case,
                "speedup": one["loop_seconds"] / r["loop_seconds"],
            }
            pairs = list(zip(one.get("loop_seconds_runs", []), r.get("loop_seconds_runs", [])))
            if pairs:  # each repeat's 1-rank run over the 2-rank run right after it
                w["speedup_runs"] = [a / b for a, b in pairs]
            out["speedup_2_ranks"].append(w)
    return out


def cost_figure(rows: list[dict], path: Path) -> Path:
    """Log-log: wall time per disc per simulated second, and steps, against N, per case."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    series = sorted(
        {(r["case"], r["tend_s"], r["ranks"]) for r in rows if r["case"] != "reference"}
    )
    for case, tend, ranks in series:
        pts = sorted(
            (r["n"], r["wall_per_disc_per_simulated_s"], r["steps"])
            for r in rows
            if (r["case"], r["tend_s"], r["ranks"]) == (case, tend, ranks)
        )
        style = dict(
            marker="s" if case == "explicit" else "o",
            ls="-" if ranks == 1 else "--",
            label=f"{case}, {tend:g} s, {ranks} rk",
        )
        axes[0].plot([p[0] for p in pts], [p[1] for p in pts], **style)
        axes[1].plot([p[0] for p in pts], [p[2] / tend for p in pts], **style)
    axes[0].set_ylabel("wall time / (disc x simulated s)")
    axes[1].set_ylabel("steps / simulated s")
    for ax in axes:
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("discs N")
    axes[1].legend(fontsize=6, ncol=2)
    fig.suptitle("fix sinter/overdamped vs explicit DEM at scale (bench_scaling.py)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def table(results: dict) -> str:
    """The markdown table of the results (one row per layer, end time, ranks and case)."""
    lines = [
        "# bench_scaling results",
        "",
        f"Written by `python workflows/bench_scaling.py {results.get('argv', '')}`; "
        "machine shared, wall times noisy. Error: against the reference of the same layer "
        "(RMS |dx| over the RMS displacement; max |dx| / R). Limits: the share of steps "
        "limited by growth / a growing overlap / a shrinking overlap / a closing gap / "
        "the skin. Passes / rounds / retries: per step, the young contacts' Newton passes, the "
        "rounds of passes for gaps found to close, and the steps tried again at another dt "
        "(each pass is one more CG solve of the whole layer). With --repeat, loop is the "
        "median of the repeats.",
        "",
        "| N | t_end (s) | ranks | case | steps | CG it/step | loop (s) | wall/(N t) (s) | "
        "RMS err | p99 err / R | max err / R | discs > 0.01 R | limits "
        "g/grow/shrink/gap/skin (%) | passes / rounds / retries per step |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in sorted(results["rows"], key=lambda r: (r["n"], r["tend_s"], r["ranks"], r["case"])):
        e = r.get("error", {})
        lim = r.get("limit_counts")
        lim_s = (
            "/".join(f"{100 * lim[k] / max(sum(lim.values()), 1):.0f}" for k in LIMIT_NAMES)
            if lim
            else "-"
        )
        cg = f"{r['cg_per_step']:.1f}" if "cg_per_step" in r else "-"
        rms = f"{e['rms_dx_over_rms_displacement']:.2e}" if e else "-"
        mx = f"{e['max_dx_over_R']:.2e}" if e else "-"
        p99 = f"{e['p99_dx_over_R']:.2e}" if "p99_dx_over_R" in e else "-"
        over = str(e["discs_over_0.01R"]) if "discs_over_0.01R" in e else "-"
        passes = (
            f"{r['passes_per_step']:.1f} / {r['gap_rounds_per_step']:.2f} / "
            f"{r['retries_per_step']:.2f}"
            if "passes_per_step" in r
            else "-"
        )
        lines.append(
            f"| {r['n']} | {r['tend_s']:g} | {r['ranks']} | {r['case']} | {r['steps']} | "
            f"{cg} | {r['loop_seconds']:.2f} | {r['wall_per_disc_per_simulated_s']:.2e} | "
            f"{rms} | {p99} | {mx} | {over} | {lim_s} | {passes} |"
        )
    if results.get("failed"):
        lines += ["", "Cases that LAMMPS stopped (not in the table):", ""]
        lines += [
            f"- N = {f['n']}, {f['tend_s']:g} s, {f['ranks']} rk, {f['case']}: {f['error']}"
            for f in results["failed"]
        ]
    d = results.get("derived", {})
    if d.get("wall_over_explicit"):
        lines += ["", "Wall time overdamped / explicit (same N, end time, ranks):", ""]
        lines += [
            f"- N = {w['n']}, {w['tend_s']:g} s, {w['ranks']} rk, {w['case']}: {w['ratio']:.3f}"
            for w in d["wall_over_explicit"]
        ]
    if d.get("steps_over_smallest"):
        lines += ["", "Steps and wall per disc per simulated s relative to the smallest layer:", ""]
        lines += [
            f"- N = {w['n']} / {w['n_smallest']}, {w['tend_s']:g} s, {w['ranks']} rk, "
            f"{w['case']}: steps x{w['ratio']:.2f}, wall/(N t) x{w['wall_per_disc_ratio']:.2f}"
            for w in d["steps_over_smallest"]
        ]
    if d.get("speedup_2_ranks"):
        lines += ["", "2 ranks over 1 rank (loop time):", ""]
        lines += [
            f"- N = {w['n']}, {w['tend_s']:g} s, {w['case']}: {w['speedup']:.2f}x"
            + (
                " (medians; the repeats: " + ", ".join(f"{q:.2f}x" for q in w["speedup_runs"]) + ")"
                if "speedup_runs" in w
                else ""
            )
            for w in d["speedup_2_ranks"]
        ]
    return "\n".join(lines) + "\n"


def parser() -> argparse.ArgumentParser:
    """The command line of the benchmark."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fast", action="store_true", help="150 and 400 discs to 1e3 s, 1 rank")
    ap.add_argument("--sizes", type=int, nargs="+", default=[500, 2000, 8000])
    ap.add_argument("--tends", type=float, nargs="+", default=[1e4])
    ap.add_argument("--ranks", type=int, nargs="+", default=[1])
    ap.add_argument(
        "--cases",
        default="driver,positions,driver_young,positions_young,explicit,reference",
        help="comma-separated: driver, positions, explicit, reference (the reference "
        "is run only up to --reference-max-n), reference_check, and --extra names",
    )
    ap.add_argument(
        "--extra",
        action="append",
        default=[],
        metavar="NAME=KEYWORDS",
        help="an extra overdamped case: its fix keywords",
    )
    ap.add_argument("--reference-max-n", type=int, default=8000)
    ap.add_argument(
        "--reference-case",
        default="reference",
        help="the case whose setting is run as the 'reference' row (e.g. "
        "reference_fast on layers where the reference is too long)",
    )
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument(
        "--append",
        action="store_true",
        help="keep the rows of --output that this run does not redo",
    )
    ap.add_argument("--output", type=Path, default=RESULTS / "bench_scaling.json")
    ap.add_argument(
        "--perturb",
        type=float,
        default=0.0,
        metavar="EPS",
        help="also run the reference on the layer moved by EPS R (normal, seeded): the row "
        "reference_perturbed is the comparison's noise floor (e.g. 1e-9)",
    )
    ap.add_argument(
        "--skin",
        type=float,
        default=0.1,
        metavar="S",
        help="the neighbor skin in R (default 0.1; in.sinter's is 0.25, and 1 with od_events "
        "implicit)",
    )
    ap.add_argument(
        "--keep-positions",
        type=Path,
        metavar="DIR",
        help="save every case's final positions as DIR/n{N}_t{T}_p{P}_{case}.npy",
    )
    ap.add_argument(
        "--repeat",
        type=int,
        default=1,
        metavar="K",
        help="run every case K times, the rank counts interleaved; the rows give the median "
        "loop time and every run's (default 1)",
    )
    return ap


def main(argv=None) -> dict:
    ap = parser()
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error(f"--repeat {args.repeat}: give at least 1 run per case")
    if not args.skin > 0.0:
        ap.error(f"--skin {args.skin}: the neighbor skin must be > 0 (in R)")
    if args.fast:
        args.sizes, args.tends, args.ranks = [150, 400], [1e3], [1]
    known = dict(CASES)
    for spec in args.extra:
        name, _, kw = spec.partition("=")
        if not kw:
            ap.error(f"--extra {spec!r}: give NAME=KEYWORDS")
        known[name] = kw
    names = [c for c in args.cases.split(",") if c]
    unknown = [c for c in names if c not in known]
    if unknown:
        ap.error(f"unknown case(s) {', '.join(unknown)}; choose from {', '.join(known)}")
    cases = {c: known[c] for c in names}
    if args.reference_case not in known:
        ap.error(f"--reference-case {args.reference_case!r}: not a case")
    rows: list[dict] = []
    say = lambda r: print(
        f"N={r['n']} t={r['tend_s']:g} p={r['ranks']} {r['case']}: {r['steps']} "
        f"steps, {r['loop_seconds']:.2f} s"
        + (f", RMS err {r['error']['rms_dx_over_rms_displacement']:.2e}" if "error" in r else ""),
        flush=True,
    )
    failed: list[dict] = []
    with tempfile.TemporaryDirectory(prefix="bench_scaling_") as tmp:
        for n in args.sizes:
            rows += bench_size(
                n,
                args.tends,
                args.ranks,
                cases,
                args.seed,
                "reference" in cases and n <= args.reference_max_n,
                Path(tmp),
                say,
                known[args.reference_case],
                failed,
                args.keep_positions,
                args.perturb,
                args.skin,
                args.repeat,
            )
    key = lambda r: (r["n"], r["tend_s"], r["ranks"], r["case"])
    if args.append and args.output.exists():
        done = {key(r) for r in rows}
        rows = [r for r in json.loads(args.output.read_text())["rows"] if key(r) not in done] + rows
    results = {
        "argv": " ".join(sys.argv[1:] if argv is None else argv),
        "area_fraction": AREA_FRACTION,
        "seed": args.seed,
        "radius_m": R,
        "skin_over_R": args.skin,
        "cases": known,
        "reference_case": args.reference_case,
        "rows": sorted(rows, key=key),
        "failed": failed,
    }
    results["derived"] = derived(results["rows"])
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(results, indent=2) + "\n")
    cost_figure(results["rows"], args.output.with_name(args.output.stem + "_cost.png"))
    args.output.with_suffix(".md").write_text(table(results))
    return results


if __name__ == "__main__":
    main()
