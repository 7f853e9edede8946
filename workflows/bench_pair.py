"""Throughput of pair style sinter/coble against LAMMPS's built-in pair style granular.

Both styles run the same 2D packing (a jittered triangular patch of discs in contact, every
disc with ~6 necks), the same neighbor settings, ``fix nve/sphere`` + ``fix enforce2d``, on 1
and 2 MPI ranks, one after the other in this one process (so the ratios compare like with
like on a noisy machine).  The granular model is the lean one of the issue: hooke normal
force, viscoelastic damping, linear_nohistory tangential friction.

Reported per case: Matom-step/s of the whole run and of the Pair section alone, and the ratio
sinter/coble over granular.

Usage::

    python workflows/bench_pair.py [--sizes 500 20000 100000] [--steps 2000] [--ranks 1 2] [--fast]
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from sinternet.lammps_env import executable, mpiexec_command, subprocess_env
from sinternet.physics import COPPER

R = 127e-6

STYLES = {
    "sinter/coble": f"pair_style sinter/coble\npair_coeff * * {COPPER.pair_coeff_args()}\n",
    # lean granular model: hooke (k_n, damping), viscoelastic damping, friction without history
    "granular": (
        "pair_style granular\n"
        "pair_coeff * * hooke 1.0e-3 0.5 damping viscoelastic "
        "tangential linear_nohistory 1.0 0.5\n"
    ),
}


def write_data(path: Path, n: int, seed: int = 1) -> None:
    """A jittered triangular patch of ``n`` discs with overlaps ~ 1e-2 R (LAMMPS data file)."""
    rng = np.random.default_rng(seed)
    d = 2 * R * (1 - 5e-3)
    m = int(np.ceil(np.sqrt(n)))
    i, j = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
    x = d * (i + 0.5 * (j % 2))
    y = d * j * np.sqrt(3) / 2
    pts = np.column_stack([x.ravel(), y.ravel()])[:n]
    pts += rng.uniform(-2e-3 * R, 2e-3 * R, size=pts.shape)
    pts -= pts.mean(axis=0)
    half = float(1.5 * np.abs(pts).max() + 4 * R)
    with open(path, "w") as f:
        f.write(f"benchmark patch N={n}\n\n{n} atoms\n1 atom types\n\n")
        f.write(
            f"{-half!r} {half!r} xlo xhi\n{-half!r} {half!r} ylo yhi\n{-2 * R!r} {2 * R!r} zlo zhi\n\n"
        )
        f.write("Atoms # sphere\n\n")
        for k, (px, py) in enumerate(pts, start=1):
            f.write(f"{k} 1 {2 * R!r} 8960.0 {float(px)!r} {float(py)!r} 0.0\n")


def script(style: str, steps: int) -> str:
    return f"""units si
dimension 2
atom_style sphere
comm_modify vel yes
boundary f f p
read_data bench.data
set type 1 mass 2.0e11
{STYLES[style]}
neighbor {0.1 * R!r} bin
neigh_modify every 1 delay 0 check yes
fix 1 all nve/sphere
fix 2 all enforce2d
timestep 1.0
thermo {steps}
run {steps}
"""


def run_case(workdir: Path, style: str, steps: int, ranks: int) -> dict:
    (workdir / "in.bench").write_text(script(style, steps))
    cmd = [executable("lmp"), "-in", "in.bench", "-log", "none", "-echo", "none"]
    if ranks > 1:
        cmd = mpiexec_command(ranks) + cmd
    out = subprocess.run(
        cmd, cwd=workdir, capture_output=True, text=True, env=subprocess_env(), check=True
    ).stdout
    loop = re.search(
        r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", out
    )
    pair = re.search(r"^Pair\s+\|\s*[0-9.eE+-]+\s*\|\s*([0-9.eE+-]+)", out, re.M)
    wall, _, nsteps, natoms = float(loop[1]), int(loop[2]), int(loop[3]), int(loop[4])
    pair_time = float(pair[1])
    return {
        "style": style,
        "ranks": ranks,
        "atoms": natoms,
        "steps": nsteps,
        "loop_s": wall,
        "pair_s": pair_time,
        "Matom_step_per_s": natoms * nsteps / wall / 1e6,
        "pair_Matom_step_per_s": natoms * nsteps / pair_time / 1e6,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[500, 20000, 100000])
    p.add_argument(
        "--steps", type=int, default=None, help="steps per run (default: ~2e7 atom-steps)"
    )
    p.add_argument("--ranks", type=int, nargs="+", default=[1, 2])
    p.add_argument(
        "--repeat", type=int, default=3, help="alternating repetitions; the best is kept"
    )
    p.add_argument("--fast", action="store_true", help="tiny sizes, for the test suite")
    p.add_argument(
        "--output", type=Path, default=Path(__file__).parent / "results" / "bench_pair.json"
    )
    args = p.parse_args(argv)
    if args.fast:
        args.sizes, args.ranks, args.repeat = [200], [1], 1
        args.steps = args.steps or 200

    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            wd = Path(tmp) / f"n{n}"
            wd.mkdir()
            write_data(wd / "bench.data", n)
            steps = args.steps or max(200, int(2e7 / n))
            for ranks in args.ranks:
                best: dict[str, dict] = {}
                for _ in range(args.repeat):  # alternate the two styles, keep each one's best
                    for style in STYLES:
                        r = run_case(wd, style, steps, ranks)
                        if style not in best or r["loop_s"] < best[style]["loop_s"]:
                            best[style] = r
                s, g = best["sinter/coble"], best["granular"]
                row = {
                    "atoms": n,
                    "ranks": ranks,
                    "steps": steps,
                    "sinter": s,
                    "granular": g,
                    "ratio_total": s["Matom_step_per_s"] / g["Matom_step_per_s"],
                    "ratio_pair": s["pair_Matom_step_per_s"] / g["pair_Matom_step_per_s"],
                }
                results.append(row)
                print(
                    f"N={n:6d} ranks={ranks}  sinter/coble {s['Matom_step_per_s']:7.3f}  granular "
                    f"{g['Matom_step_per_s']:7.3f} Matom-step/s  ratio {row['ratio_total']:.2f} "
                    f"(pair section only: {row['ratio_pair']:.2f})",
                    flush=True,
                )
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(
        json.dumps({"benchmark": "pair throughput", "results": results}, indent=2)
    )
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
