"""Benchmark: the inertia-free integrator (fix sinter/overdamped) against explicit DEM.

The paper's 500-particle layer (R = 127 um, circle of 6.35 mm, copper at 1300 K), sintered to
``--tend`` (1e5 s; ``--long`` adds 5e6 s) on ``--np`` MPI ranks (2).  Measured in one run of this
script, each case a fresh ``mpiexec -n NP lmp`` process:

* ``reference``: overdamped, tol 1e-10, adaptive 0.002, hfloor 3e-4 (AB2), landing exactly on
  the end time;
  its own error is estimated from a second run at adaptive 0.004 (AB2: error ~ adaptive^2, so
  the reference carries about a third of the difference between the two);
* ``overdamped``: the setting for positions (the goal's measure) on this layer: tol 5e-4,
  adaptive 0.3, growth 1.3, hfloor 3e-4 (the fix's default, as is precond globalmass);
* ``overdamped_default``: the driver's default (in.sinter, sinternet run), tol 1e-4, which also
  gives the N_s of the contacts to a few %;
* ``explicit``: fix nve/sphere at dt = 1 s with the mass scaling m = 2e10 kg per particle (stable
  for the whole run), the usual way to run the model;
* the work-precision series (not with ``--fast``): explicit with mass / 4 and / 16 and dt with
  it (the same stability margin; up to 1e5 s), overdamped around ``overdamped`` over tol,
  adaptive, growth, hfloor, ``gaps floor`` and ``precond mass``, the driver's step rule
  (adaptive 0.1, growth 1.2) at tol 5e-4, and explicit and overdamped with ``newton on`` (all
  other cases run with newton off, as in.sinter does).

For each: wall time (LAMMPS loop time and process time; the fastest of ``--repeat`` timings,
all of them recorded, since the machine may be shared), steps, CG iterations, and the error
against the reference: median, 90th percentile and max of the per-particle |dx| / R, and the RMS
of dx relative to the RMS displacement; the fraction of contacts that differ and the relative L2
difference of N_s on the common contacts (also over <|N_s|>).  The goal of the integrator: <= 1 % error in <= 1/10 of
the explicit wall time.  Results go to ``workflows/results/bench_overdamped.json``.

``--fast`` (the test suite): the same layer to 1e4 s, reference at adaptive 0.005, no second
reference.

Usage::

    python workflows/bench_overdamped.py [--fast] [--long] [--tends T ...] [--append] [--np 2]
                                         [--output PATH]
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

R = 127e-6  # m, the paper's particle radius
EXPLICIT_MASS = 2e10  # kg per particle: stable at dt = 1 s up to ~5e6 s
EXPLICIT_DT = 1.0  # s
DENSITY = 8960.0  # kg/m^3 (the data file's; only the explicit path sees masses)


def make_packing(seed: int = 0):
    """The paper's layer from sinternet.packing; if the packing module refuses the paper's
    density for this seed, the densest area fraction it accepts (recorded in the results)."""
    from sinternet.errors import UserError
    from sinternet.packing import random_packing

    note = "random_packing() (paper defaults)"
    try:
        p = random_packing(seed=seed)
    except UserError as exc:
        for af in (0.78, 0.76, 0.75, 0.72):
            try:
                p = random_packing(seed=seed, area_fraction=af)
                note = f"random_packing(area_fraction={af}) (paper defaults refused: {exc})"
                break
            except UserError:
                continue
        else:
            raise
    return np.asarray(p.positions, dtype=float), np.asarray(p.radii, dtype=float), note


def write_data(path: Path, x: np.ndarray, radii: np.ndarray) -> None:
    """A LAMMPS data file (atom_style sphere, 2D, SI), box +- 3 layer radii."""
    half = 3.0 * float(np.hypot(*x.T).max() + radii.max())
    zh = 4.0 * float(radii.max())
    lines = [
        "sinternet bench_overdamped",
        "",
        f"{len(x)} atoms",
        "1 atom types",
        "",
        f"{-half!r} {half!r} xlo xhi",
        f"{-half!r} {half!r} ylo yhi",
        f"{-zh!r} {zh!r} zlo zhi",
        "",
        "Atoms # sphere",
        "",
    ]
    for k in range(len(x)):
        lines.append(
            f"{k + 1} 1 {float(2 * radii[k])!r} {DENSITY!r} {float(x[k, 0])!r} "
            f"{float(x[k, 1])!r} 0.0"
        )
    path.write_text("\n".join(lines) + "\n")


def script(integrator: str, tend: float, skin: float = 0.1) -> str:
    """The input of one case.  ``integrator``: "explicit" (or "explicit mass M dt D") or the
    keywords of fix sinter/overdamped; either may end with "newton on" (default: newton off, as
    in.sinter).  ``skin``: the neighbor skin in R (in.sinter's default is 0.25)."""
    from sinternet.physics import COPPER

    newton = "off"
    if integrator.endswith("newton on"):
        integrator, newton = integrator[: -len("newton on")].strip(), "on"

    if integrator.startswith("explicit"):
        # "explicit" or "explicit mass M dt D" (the work-precision series)
        words = integrator.split()
        opts = dict(zip(words[1::2], map(float, words[2::2])))
        mass, dt = opts.get("mass", EXPLICIT_MASS), opts.get("dt", EXPLICIT_DT)
        integ = f"set group all mass {mass!r}\nfix integ all nve/sphere\ntimestep {dt!r}\n"
        run = f"run {int(round(tend / dt))}\n"
        thermo = "thermo_style custom step time dt\n"
        final = 'print "FINAL $(step) $(time:%.17g) 0"\n'
    else:
        integ = f"fix integ all sinter/overdamped {integrator} stoptime {tend!r}\ntimestep 1e-2\n"
        run = (
            f"variable t equal time\nfix halt all halt 1 v_t >= {tend * (1 - 1e-12)!r} "
            "error continue\nrun 1000000000\n"
        )
        thermo = "thermo_style custom step time dt f_integ[1] f_integ[2] f_integ[5]\n"
        final = 'print "FINAL $(step) $(time:%.17g) $(f_integ[5])"\n'
    return (
        f"units si\ndimension 2\natom_style sphere\nnewton {newton}\ncomm_modify vel yes\n"
        "boundary f f p\n"
        "read_data layer.data\n"
        f"pair_style sinter/coble amin 0.01\npair_coeff * * {COPPER.pair_coeff_args()}\n"
        f"neighbor {skin * R!r} bin\nneigh_modify delay 0 every 1 check yes\n"
        f"{integ}fix e2d all enforce2d\n{thermo}thermo 1000000\n"
        "compute ids all property/local patom1 patom2\ncompute pc all pair/local p1\n"
        f"{run}{final}"
        "write_dump all custom final.dump id x y vx vy modify sort id format float %.17g\n"
        "write_dump all local final.contacts c_ids[1] c_ids[2] c_pc modify format float %.17g\n"
    )


def launch(
    workdir: Path, name: str, integrator: str, text: str, nranks: int
) -> tuple[Path, str, dict]:
    """One fresh ``[mpiexec -n P] lmp`` process in ``workdir/name`` on a copy of
    ``workdir/layer.data``, running the input ``text`` (which prints a ``FINAL step time value``
    line): its folder, its log, and what every case reports (loop and process seconds, steps,
    simulated time; CG iterations, the FINAL value, for the overdamped integrator)."""
    from sinternet.lammps_env import executable, mpiexec_command, subprocess_env

    d = workdir / name
    d.mkdir()
    (d / "layer.data").write_bytes((workdir / "layer.data").read_bytes())
    (d / "in.bench").write_text(text)
    cmd = [executable("lmp"), "-in", "in.bench", "-log", "log.lammps", "-screen", "none"]
    if nranks > 1:
        cmd = mpiexec_command(nranks) + cmd
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=d, capture_output=True, text=True, env=subprocess_env())
    wall = time.perf_counter() - t0
    log = (d / "log.lammps").read_text() if (d / "log.lammps").exists() else ""
    if proc.returncode != 0:
        raise RuntimeError(f"{name} failed:\n{log[-3000:]}\n{proc.stderr[-2000:]}")
    loop = float(re.findall(r"Loop time of ([0-9.eE+-]+) on", log)[-1])
    final = re.findall(r"^FINAL (\S+) (\S+) (\S+)", log, flags=re.M)[-1]
    out = {
        "integrator": integrator,
        "loop_seconds": loop,
        "process_seconds": wall,
        "steps": int(final[0]),
        "time": float(final[1]),
    }
    if not integrator.startswith("explicit"):
        out["cg_iterations"] = int(float(final[2]))
    return d, log, out


def run_case(workdir: Path, name: str, integrator: str, tend: float, nranks: int) -> dict:
    d, _, out = launch(workdir, name, integrator, script(integrator, tend), nranks)
    data = np.loadtxt(d / "final.dump", skiprows=9)
    out["_xy"] = data[:, 1:3]
    out["_contacts"] = read_contacts(d / "final.contacts")
    return out


def read_contacts(path: Path) -> dict:
    """{(id1, id2): N_s} (id1 < id2) of a write_dump local file."""
    lines = path.read_text().splitlines()
    start = next(k for k, ln in enumerate(lines) if ln.startswith("ITEM: ENTRIES")) + 1
    out = {}
    for ln in lines[start:]:
        w = ln.split()
        if len(w) >= 3:
            a, b = int(float(w[0])), int(float(w[1]))
            out[(min(a, b), max(a, b))] = float(w[2])
    return out


def contact_errors(test: dict, ref: dict) -> dict:
    """Fraction of contacts that differ (symmetric difference over union), and the relative L2
    difference of N_s on the common contacts, also relative to <|N_s|> of the reference."""
    common = sorted(set(test) & set(ref))
    union = set(test) | set(ref)
    n_t = np.array([test[k] for k in common])
    n_r = np.array([ref[k] for k in common])
    l2 = float(np.linalg.norm(n_t - n_r) / np.linalg.norm(n_r)) if len(common) else float("nan")
    return {
        "contacts_differ": float(1.0 - len(common) / len(union)) if union else 0.0,
        "ns_rel_l2": l2,
        "ns_rms_over_mean_abs": float(np.sqrt(np.mean((n_t - n_r) ** 2)) / np.mean(np.abs(n_r)))
        if len(common)
        else float("nan"),
    }


def errors(xy: np.ndarray, ref: np.ndarray, x0: np.ndarray, radius: float = R) -> dict:
    """The distances of ``xy`` from ``ref`` in ``radius`` (quantiles, max, the discs beyond
    0.01), and their RMS over the RMS displacement of ``ref`` from ``x0``."""
    dx = np.hypot(*(xy - ref).T)
    disp = np.hypot(*(ref - x0).T)
    e = dx / radius
    return {
        "median_dx_over_R": float(np.median(e)),
        "p90_dx_over_R": float(np.percentile(e, 90)),
        "p99_dx_over_R": float(np.percentile(e, 99)),
        "max_dx_over_R": float(e.max()),
        "discs_over_0.01R": int(np.sum(e > 0.01)),
        "rms_dx_over_rms_displacement": float(np.sqrt(np.mean(dx**2)) / np.sqrt(np.mean(disp**2))),
    }


def bench(
    tend: float, nranks: int, workdir: Path, x: np.ndarray, check_reference: bool, repeats: int = 5
) -> dict:
    base = "tol 5e-4 adaptive 0.3 hfloor 3e-4 growth 1.3"
    cases = {
        "reference": "tol 1e-10 hfloor 3e-4 adaptive " + ("0.002" if check_reference else "0.005"),
        # for positions (the goal's error measure) on this layer: tol 5e-4, with the step
        # rule at adaptive 0.3 and growth 1.3 (AB2 is stable on the Coble growth up to a
        # relative change 1 / (1 + 1.3) = 0.43 per step).  Measured on the amorphous
        # paper500 layer to 1e4 s: 0.65 % RMS, 149 steps; the old setting (tol 1e-3,
        # growth 1.5: 108 steps) is 1.36 %, half of it the tolerance's and half the
        # growth's (tol 3e-4 growth 1.5: 1.12 %; tol 1e-3 growth 1.2: 1.09 %)
        "overdamped": base,
        # the driver's default (sinternet run, in.sinter; the fix's defaults otherwise):
        # tol 1e-4 also gives the N_s of the contacts to < 1 %
        "overdamped_default": "tol 1e-4 adaptive 0.1 hfloor 3e-4",
        "explicit": "explicit",
    }
    if check_reference:
        cases["reference_check"] = "tol 1e-10 hfloor 3e-4 adaptive 0.004"
        # the work-precision series: explicit with the mass divided by 4 and 16 and dt with it
        # (the stability bound 2 m / (z c) falls with the mass: the same margin); only up to
        # 1e5 s (at 5e6 s the lightest case alone would take 8e7 steps); overdamped around
        # ``base`` over its tolerance, step control and preconditioner
        if tend <= 1e5:
            for k in (4, 16):
                cases[f"explicit_mass_div{k}"] = (
                    f"explicit mass {EXPLICIT_MASS / k:g} dt {EXPLICIT_DT / k:g}"
                )
        for tol in ("1e-3", "2e-3", "1e-6"):
            cases[f"overdamped_tol{tol}"] = base.replace("tol 5e-4", f"tol {tol}")
        # the driver's step rule (adaptive 0.1, growth 1.2: the fix's default) at tol 5e-4
        cases["overdamped_a0.1_growth1.2"] = "tol 5e-4 adaptive 0.1 hfloor 3e-4"
        cases["overdamped_a0.2"] = base.replace("adaptive 0.3", "adaptive 0.2")
        cases["overdamped_a0.05"] = base.replace("adaptive 0.3", "adaptive 0.05")
        cases["overdamped_growth1.2"] = base.replace("growth 1.3", "growth 1.2")
        cases["overdamped_growth1.5"] = base.replace("growth 1.3", "growth 1.5")
        for hf in ("1e-3", "3e-3", "1e-2"):
            cases[f"overdamped_hfloor{hf}"] = base.replace("hfloor 3e-4", f"hfloor {hf}")
        cases["overdamped_gaps_floor"] = base + " gaps floor"
        # the per-particle scaled mass preconditioner: fewer iterations, but mechanisms of
        # several particles are taken differently from the limit of explicit DEM
        cases["overdamped_precond_mass"] = base + " precond mass"
        # newton on: one more reverse communication per CG iteration (and per explicit step)
        cases["explicit_newton_on"] = "explicit newton on"
        cases["overdamped_newton_on"] = base + " newton on"
    sub = workdir / f"t{tend:g}"
    sub.mkdir()
    (sub / "layer.data").write_bytes((workdir / "layer.data").read_bytes())
    res = {}
    for name, integ in cases.items():
        # the machine may be shared: time the cheap cases several times and keep the fastest
        # (the trajectory is the same every time); the reference only once
        main = name in ("overdamped", "overdamped_default", "explicit")
        repeat = repeats if main and (name != "explicit" or tend / EXPLICIT_DT <= 1e5) else 1
        runs = [run_case(sub, f"{name}{k}", integ, tend, nranks) for k in range(repeat)]
        best = min(runs, key=lambda r: r["loop_seconds"])
        best["loop_seconds_all"] = [r["loop_seconds"] for r in runs]
        res[name] = best
    ref = res["reference"]["_xy"]
    disp = np.hypot(*(ref - x).T)
    out = {
        "tend_s": tend,
        "ranks": nranks,
        "rms_displacement_over_R": float(np.sqrt(np.mean(disp**2)) / R),
    }
    ref_contacts = res["reference"]["_contacts"]
    for name, r in res.items():
        xy = r.pop("_xy")
        contacts = r.pop("_contacts")
        if name != "reference":
            r["error"] = errors(xy, ref, x)
            r["error"].update(contact_errors(contacts, ref_contacts))
        out[name] = r
    if check_reference:
        # AB2: the reference's own error is about 1/3 of its difference from the 2x coarser run
        out["reference"]["estimated_error_rms"] = (
            out["reference_check"]["error"]["rms_dx_over_rms_displacement"] / 3.0
        )
    od, ex = out["overdamped"], out["explicit"]
    out["wall_ratio_overdamped_over_explicit"] = od["loop_seconds"] / ex["loop_seconds"]
    out["wall_ratio_default_over_explicit"] = (
        out["overdamped_default"]["loop_seconds"] / ex["loop_seconds"]
    )

    # the goal: <= 1 % error (RMS over the RMS displacement, and max |dx| <= 0.01 R) in <= 1/10
    # of the explicit wall time; which overdamped settings of this run meet it
    def meets(c: dict) -> bool:
        e = c["error"]
        return bool(
            e["rms_dx_over_rms_displacement"] <= 0.01
            and e["max_dx_over_R"] <= 0.01
            and c["loop_seconds"] / ex["loop_seconds"] <= 0.1
        )

    out["goal_met"] = meets(od)
    out["goal_met_by"] = sorted(
        name
        for name, c in out.items()
        if isinstance(c, dict) and name.startswith("overdamped") and "error" in c and meets(c)
    )
    return out


def work_precision_figure(run: dict, path: Path) -> Path:
    """Error (RMS over the RMS displacement) against wall time, log-log, one point per case."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4))
    for family, marker, colour in (("explicit", "s", "black"), ("overdamped", "o", "tab:red")):
        pts = sorted(
            (c["loop_seconds"], c["error"]["rms_dx_over_rms_displacement"], name)
            for name, c in run.items()
            if isinstance(c, dict) and "error" in c and name.startswith(family)
        )
        if not pts:
            continue
        ax.plot(
            [p[0] for p in pts],
            [p[1] for p in pts],
            marker=marker,
            color=colour,
            ls="-" if family == "explicit" else "none",
            label=family,
        )
        for k, (w, e, name) in enumerate(pts):
            # the case's name (its settings are in the JSON), offsets alternating up and down
            # so that the labels of the cluster at the same error stay apart
            label = name.removeprefix(family).strip("_") or family
            ax.annotate(
                label,
                (w, e),
                fontsize=6,
                xytext=(4, 6 if k % 2 else -9),
                textcoords="offset points",
            )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall time (s, LAMMPS loop)")
    ax.set_ylabel("RMS position error / RMS displacement")
    ax.set_title(
        f"paper's layer, t = {run['tend_s']:g} s, {run['ranks']} ranks; 'overdamped': "
        f"{run['overdamped']['integrator']}",
        fontsize=7,
    )
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fast", action="store_true", help="to 1e4 s only (the test suite)")
    ap.add_argument("--long", action="store_true", help="also to 5e6 s")
    ap.add_argument(
        "--tends",
        type=float,
        nargs="+",
        default=None,
        help="the end times to measure (instead of 1e5 [5e6])",
    )
    ap.add_argument(
        "--append", action="store_true", help="keep the runs of other end times already in --output"
    )
    ap.add_argument("--np", type=int, default=2, help="MPI ranks (default 2)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--repeat",
        type=int,
        default=5,
        help="timings per case, the fastest kept (explicit runs over 1e5 steps: once)",
    )
    ap.add_argument(
        "--output", type=Path, default=ROOT / "workflows" / "results" / "bench_overdamped.json"
    )
    args = ap.parse_args(argv)

    x, radii, note = make_packing(args.seed)
    tends = [1e4] if args.fast else ([1e5, 5e6] if args.long else [1e5])
    if args.tends:
        tends = list(args.tends)
    with tempfile.TemporaryDirectory(prefix="bench_overdamped_") as tmp:
        work = Path(tmp)
        write_data(work / "layer.data", x, radii)
        results = {
            "packing": {"n": int(len(x)), "radius_m": R, "method": note, "seed": args.seed},
            "explicit_mass_kg": EXPLICIT_MASS,
            "explicit_dt_s": EXPLICIT_DT,
            "fast": args.fast,
            "runs": [],
        }
        for tend in tends:
            results["runs"].append(
                bench(
                    tend,
                    args.np,
                    work,
                    x,
                    check_reference=not args.fast,
                    repeats=1 if args.fast else args.repeat,
                )
            )
    args.output.parent.mkdir(parents=True, exist_ok=True)
    if args.append and args.output.exists():
        old = json.loads(args.output.read_text())
        kept = [r for r in old.get("runs", []) if r.get("tend_s") not in tends]
        results["runs"] = sorted(kept + results["runs"], key=lambda r: r["tend_s"])
    args.output.write_text(json.dumps(results, indent=2) + "\n")
    for r in results["runs"]:
        if r["tend_s"] not in tends:
            continue
        work_precision_figure(
            r, args.output.with_name(f"{args.output.stem}_work_precision_{r['tend_s']:g}s.png")
        )
    for r in results["runs"]:
        if r["tend_s"] not in tends:
            continue
        od, ex = r["overdamped"], r["explicit"]
        print(
            f"t = {r['tend_s']:g} s, {r['ranks']} ranks: overdamped {od['loop_seconds']:.2f} s "
            f"({od['steps']} steps, {od['cg_iterations']} CG it.), RMS error "
            f"{od['error']['rms_dx_over_rms_displacement']:.2e}; explicit {ex['loop_seconds']:.2f} s, "
            f"RMS error {ex['error']['rms_dx_over_rms_displacement']:.2e}; ratio "
            f"{r['wall_ratio_overdamped_over_explicit']:.3f}; goal met: {r['goal_met']} "
            f"(met by: {', '.join(r['goal_met_by']) or 'none'})"
        )
    return results


if __name__ == "__main__":
    main()
