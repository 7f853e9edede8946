"""Benchmark of the default run: wall time and steps/s on 1 and 2 MPI ranks, side by side.

    python workflows/bench_run.py            # the paper's 500-disc layer, 2e5 steps per case
    python workflows/bench_run.py --fast     # the 50-disc benchmark, 2e4 steps (seconds)

Each case is ``mpiexec -n NP sinternet run CONFIG --output DIR --quiet`` on the same data file
(the paper's preset, dt = 1 s, the automatic mass scaling of the default job's tend); the
steps/s are those of the run loop (summary.json), the wall time is that of the whole command
(start-up, packing copy and set-up included).  Results: workflows/results/bench_run.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from sinternet import packing
from sinternet.lammps_env import executable, mpiexec_command, subprocess_env

HERE = Path(__file__).resolve().parent


def bench(
    preset: str,
    steps: int,
    mass_tend: float,
    ranks: list[int],
    workdir: Path,
    frames: int,
    data: Path | None = None,
) -> dict:
    if data is None:
        data = workdir / f"{preset}.data"
        packing.write_data(packing.make_preset(preset, seed=0), data)
    data = Path(data).resolve()
    exe = executable("sinternet")
    rows = []
    for np_ in ranks:
        # the mass of the default job (stable up to mass_tend), run for `steps` steps
        cfg = workdir / f"np{np_}.toml"
        cfg.write_text(
            f'[packing]\ndata = "{data}"\n[run]\ntend = {float(steps)!r}\n'
            f"mass = {_mass(data, mass_tend)!r}\nframes = {frames}\n"
        )
        out = workdir / f"np{np_}"
        t0 = time.perf_counter()
        subprocess.run(
            mpiexec_command(np_) + [exe, "run", str(cfg), "--output", str(out), "--quiet"],
            check=True,
            env=subprocess_env(),
        )
        wall = time.perf_counter() - t0
        s = json.loads((out / "summary.json").read_text())
        rows.append(
            {
                "ranks": np_,
                "steps": s["steps"],
                "wall_time_command": wall,
                "wall_time_loop": s["wall_time"],
                "steps_per_second": s["steps_per_second"],
                "atoms": s["atoms"],
                "mass": s["mass"],
                "frames": s["frames"],
            }
        )
        print(
            f"{preset}: {np_} rank(s): {s['steps']} steps in {s['wall_time']:.1f} s "
            f"({s['steps_per_second']:,.0f} steps/s), command {wall:.1f} s",
            flush=True,
        )
    base = rows[0]["steps_per_second"]
    for r in rows:
        r["speedup"] = r["steps_per_second"] / base
    return {"preset": preset, "cases": rows}


def _mass(data: Path, tend: float) -> float:
    """The automatic mass of a run to ``tend`` (what sinternet run would pick)."""
    import numpy as np

    from sinternet import driver, physics

    p = packing.read_data(data)
    st = driver.stiffness(
        p.positions,
        p.radii,
        np.ones(len(p.radii)),
        np.arange(1, len(p.radii) + 1),
        physics.COPPER,
        grow_for=tend,
    )
    return driver.auto_mass(st, 1.0, 0.5)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fast", action="store_true", help="50 discs, 2e4 steps")
    ap.add_argument("--steps", type=int, default=None, help="steps per case")
    ap.add_argument("--data", default=None, help="a data file instead of the preset's packing")
    ap.add_argument("--output", default=str(HERE / "results" / "bench_run.json"))
    args = ap.parse_args(argv)
    preset, steps, tend = ("random50", 20000, 2e4) if args.fast else ("paper500", 200000, 2e6)
    steps = args.steps or steps
    with tempfile.TemporaryDirectory(prefix="bench_run_") as tmp:
        result = bench(
            preset, steps, tend, [1, 2], Path(tmp), frames=max(1, steps // 5000), data=args.data
        )
    result["data"] = args.data or f"preset {preset}"
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    result.update(
        {
            "fast": args.fast,
            "machine": platform.machine(),
            "cpus": os.cpu_count(),
            "load_average_after": load,
            "python": platform.python_version(),
            "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        }
    )
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
