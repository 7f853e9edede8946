"""Benchmark of ``sinternet analyze``: frames per second and peak memory.

Cases (``--fast`` shrinks them for the tests):

* 1000 frames x 500 particles (the paper's system size), and 100 x 500 to show that memory does
  not grow with the number of frames;
* 1 frame x 20000 particles.

Dumps are synthesised in the exact format of ``inputs/in.sinter`` (``tests/dumpfactory.py``): a
jittered triangular packing in a disc, slowly jiggled from frame to frame, contacts wherever
discs overlap, random signed normal forces.  Each case is analysed in a fresh subprocess, so its
peak resident memory (``ru_maxrss``) is the analysis's own; the resident size after the imports is
reported too.

Usage::

    python workflows/bench_analysis.py [--fast] [--output workflows/results/bench_analysis.json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "python"))

R = 127e-6  # m, the paper's particle radius

CHILD = r"""
import json, resource, sys, time, warnings
sys.path.insert(0, {python!r})
from sinternet.analyze import analyze_run
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t0, c0 = time.perf_counter(), time.process_time()
summary = analyze_run({run!r}, {out!r}, progress=False)
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({{"seconds": wall, "cpu_seconds": cpu, "frames": summary["frames"],
                  "peak_rss_kb": peak,
                  "import_rss_kb": base}}))
"""


def synthesise(run_dir: Path, n_particles: int, n_frames: int, seed: int = 0) -> dict:
    """Write a benchmark run; returns its size (frames, particles, mean contacts, bytes)."""
    import dumpfactory as df

    rng = np.random.default_rng(seed)
    pos0, _ = df.jittered_packing(n_particles, R, rng, jitter=0.03, overlap=0.03)
    ids = np.arange(1, len(pos0) + 1)
    radius = np.full(len(pos0), R)
    run_dir.mkdir(parents=True, exist_ok=True)
    n_contacts = 0
    with open(run_dir / "atoms.dump", "w") as fa, open(run_dir / "contacts.dump", "w") as fc:
        pos = pos0.copy()
        for k in range(n_frames):
            pos += rng.normal(scale=2e-3 * R, size=pos.shape)
            pairs = df.touching_pairs(pos, radius)
            contacts = df.geometry_contacts(
                pos, radius, pairs, rng.normal(scale=1e-4, size=len(pairs)), ids, rng
            )
            n_contacts += len(pairs)
            fa.write(
                df.atoms_frame_text(
                    1000 * k, ids, pos, radius, vel=rng.normal(scale=1e-9, size=pos.shape)
                )
            )
            fc.write(df.contacts_frame_text(1000 * k, contacts, time=1000.0 * k, shuffle=rng))
    size = sum(p.stat().st_size for p in run_dir.iterdir())
    return {
        "frames": n_frames,
        "particles": len(pos0),
        "mean_contacts": n_contacts / max(n_frames, 1),
        "dump_bytes": size,
    }


def run_case(name: str, n_particles: int, n_frames: int, workdir: Path) -> dict:
    """Synthesise and analyse one case in a subprocess."""
    run_dir = workdir / name
    t0 = time.perf_counter()
    info = synthesise(run_dir, n_particles, n_frames)
    info["synthesis_seconds"] = time.perf_counter() - t0
    out = workdir / f"{name}.h5"
    code = CHILD.format(python=str(ROOT / "python"), run=str(run_dir), out=str(out))
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise RuntimeError(f"analysis of {name} failed:\n{res.stderr}")
    child = json.loads(res.stdout.strip().splitlines()[-1])
    info.update(child)
    info["case"] = name
    info["frames_per_second"] = child["frames"] / child["seconds"]
    info["frames_per_cpu_second"] = child["frames"] / child["cpu_seconds"]
    info["peak_rss_mb"] = child["peak_rss_kb"] / 1024
    info["import_rss_mb"] = child["import_rss_kb"] / 1024
    info["h5_bytes"] = out.stat().st_size
    return info


def main(argv: list[str] | None = None) -> dict:
    """Run the benchmark, print a table, write the JSON; returns the results."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fast", action="store_true", help="tiny sizes (for the tests)")
    ap.add_argument("--output", default=str(ROOT / "workflows/results/bench_analysis.json"))
    args = ap.parse_args(argv)
    if args.fast:
        cases = [("frames_20x100", 100, 20), ("frames_5x100", 100, 5), ("one_2000", 2000, 1)]
    else:
        cases = [
            ("frames_1000x500", 500, 1000),
            ("frames_100x500", 500, 100),
            ("one_20000", 20000, 1),
        ]
    results = []
    with tempfile.TemporaryDirectory(prefix="bench_analysis_") as tmp:
        for name, n, f in cases:
            results.append(run_case(name, n, f, Path(tmp)))
    print(
        f"{'case':<18}{'particles':>10}{'frames':>8}{'contacts':>10}{'wall s':>9}"
        f"{'cpu s':>8}{'frames/s':>10}{'peak MB':>9}{'import MB':>10}"
    )
    for r in results:
        print(
            f"{r['case']:<18}{r['particles']:>10d}{r['frames']:>8d}{r['mean_contacts']:>10.0f}"
            f"{r['seconds']:>9.2f}{r['cpu_seconds']:>8.2f}{r['frames_per_second']:>10.2f}"
            f"{r['peak_rss_mb']:>9.0f}{r['import_rss_mb']:>10.0f}"
        )
    print("frames/s is wall clock; cpu s is the analysis process's CPU time (one core)")
    doc = {
        "fast": args.fast,
        "python": sys.version.split()[0],
        "cpu_count": os.cpu_count(),
        "results": results,
    }
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=2))
    return doc


if __name__ == "__main__":
    main()
