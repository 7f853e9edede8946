"""Study: do the paper's network measures depend on the integrator's settings, at scale? (#11)

At 8 000 discs and more no run is a converged reference for the positions of the layer's rim:
its near-mechanisms (discs rolling on one neck) follow the order of the contact events, and
moving the packing by 1e-9 R moves some rim discs by 0.1-0.5 R (doc/findings.md).  What a user
reads off a run, though, is the contact and force networks.  This study runs the same layer
with settings that should agree, through the main command (``sinternet pipeline``: pack, run,
analyse to HDF5), and compares what the analysis reports at the end:

* ``implicit``: ``--od-events implicit`` (what ``make run N=...`` runs; tol 1e-5, globalmass);
* ``implicit_factor``: the same at ``--od-tol 1e-8 --od-precond factor`` (resolves the rim's
  near-mechanisms);
* ``step``: ``--od-events step``, every contact event resolved by the global step (its steps
  grow with the layer: run up to ``--step-max-n`` discs);
* ``explicit``: explicit DEM at dt = 1 s with the automatic mass (the paper's method), for
  contrast: its force network is largely the inertia of the scaled mass;
* ``converged``: ``sinternet run`` on the implicit case's packing with the fix's step rule at
  tol 1e-8, adaptive 0.01, hfloor 1e-5 (the event study's reference, converged there to 0.2 %
  in N_s), up to ``--converged-max-n`` discs: the reference of the layers where it is run;
* ``implicit_a0.05``, ``implicit_a0.025`` (only when named in ``--cases``): the implicit
  setting at ``od_adaptive`` 0.05 and 0.025, the same way.

Per layer and case: steps, the run's wall time (``summary.json``; a finished run kept in
``--work`` is reused unless ``--fresh``), a failed case's message, the final frame's network
measures (``/series``), the positions against the reference (``converged`` where it is run,
else ``--reference``; ``bench_overdamped.errors``: RMS |dx| over the RMS displacement,
quantiles and max in R) and the force network on the contacts both have (the correlation of
N_s, the RMS of its difference over the reference's mean |N_s|, the share of contacts with the
same sign, the overlap of the high-force sets).  Per measure, the spread of the overdamped
cases, (max - min) / |reference|, next to its change over the run.  Output: JSON
(``--output``) and a markdown table next to it.

Usage::

    python workflows/network_agreement_study.py [--sizes N ...] [--cases implicit,...]
        [--tend T] [--frames F] [--seed S] [--step-max-n N] [--converged-max-n N]
        [--reference CASE] [--output PATH] [--work DIR [--fresh]]
    python workflows/network_agreement_study.py --fast   (the test suite: 150 discs, 1e3 s)
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_overdamped import errors  # noqa: E402

from sinternet import store  # noqa: E402
from sinternet.config import config_from_dict, to_toml  # noqa: E402
from sinternet.physics import COPPER  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
SINTERNET = Path(sys.executable).with_name("sinternet")

#: the pipeline's options per case
CASES = {
    "implicit": ["--integrator", "overdamped", "--od-events", "implicit"],
    "implicit_factor": [
        "--integrator",
        "overdamped",
        "--od-events",
        "implicit",
        "--od-tol",
        "1e-8",
        "--od-precond",
        "factor",
    ],
    "step": ["--integrator", "overdamped", "--od-events", "step"],
    "explicit": ["--integrator", "explicit"],
    # (a dict: not a pipeline run but sinternet run of this [run] table on the implicit case's
    # packing; the finer implicit steps are not in the default --cases)
    "implicit_a0.05": {"od_events": "implicit", "od_adaptive": 0.05},
    "implicit_a0.025": {"od_events": "implicit", "od_adaptive": 0.025},
    "converged": {"od_events": "step", "od_tol": 1e-8, "od_adaptive": 0.01, "od_hfloor": 1e-5},
}
#: the cases in the order they run (the [run] tables read the packing of implicit)
ORDER = list(CASES)
DEFAULT_CASES = ["implicit", "implicit_factor", "step", "explicit", "converged"]
#: the final frame's measures compared (``/series`` names)
MEASURES = [
    "contacts",
    "coordination_nonrattler",
    "rattlers",
    "frac_attractive",
    "mean_abs_N",
    "high_contacts",
    "high_force_chains",
    "max_chain_particles",
    "rings",
    "faces_closed",
    "pore_area",
    "shrinkage",
    "relative_density",
]


def run_case(
    n: int, case: str, tend: float, frames: int, seed: int, work: Path, fresh: bool = True
) -> dict:
    """One ``sinternet pipeline`` run of the layer (``converged``: ``sinternet run`` and
    ``analyze`` on the packing of the ``implicit`` run): its folder, steps and the run's wall
    time (``summary.json``), or ``failed`` with the first line of the message.  Without
    ``fresh`` a finished run of the same config in ``work`` is reused."""
    out = work / f"n{n}_{case}"
    if isinstance(CASES[case], dict):
        cmds = _config_commands(case, out, work / f"n{n}_implicit", tend, frames, fresh)
    else:
        cmd = [str(SINTERNET), "pipeline", "--output", str(out), "--n", str(n)]
        cmd += ["--seed", str(seed), "--tend", repr(float(tend)), "--frames", str(frames)]
        cmd += ["--np", "1", "--no-refine", "--quiet", *(["--fresh"] if fresh else [])]
        cmds = [cmd + CASES[case]]
    for cmd in cmds:
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
            return {"dir": out, "failed": lines[0] if lines else f"exit status {proc.returncode}"}
    summary = json.loads((out / "summary.json").read_text())
    return {"dir": out, "steps": int(summary["steps"]), "wall_s": float(summary["wall_time_total"])}


def _config_commands(
    case: str, out: Path, implicit: Path, tend: float, frames: int, fresh: bool
) -> list[list[str]]:
    """``sinternet run`` of a case given as a [run] table, on the packing of the implicit run,
    and ``sinternet analyze`` of it (none if a finished run is kept and not ``fresh``)."""
    if not fresh and (out / "network.h5").exists():
        return []
    out.mkdir(parents=True, exist_ok=True)
    run_table = {"integrator": "overdamped", "tend": float(tend), "frames": int(frames)}
    raw = {
        "packing": {"data": str(implicit / "packing.data")},
        "material": {"temperature": COPPER.temperature, "eta": COPPER.eta},
        "run": {**run_table, **CASES[case]},
    }
    cfg = out / f"{case}.toml"
    cfg.write_text(to_toml(config_from_dict(raw), header=f"network_agreement_study: {case}"))
    run = [str(SINTERNET), "run", str(cfg), "--output", str(out), "--quiet", "--force"]
    analyze = [str(SINTERNET), "analyze", str(out), "--output", str(out / "network.h5"), "-q"]
    return [run, analyze]


def force_agreement(ref: dict, other: dict, high_factor: float = 1.0) -> dict:
    """The force network of ``other`` against ``ref`` (``store.read_frame`` contacts) on the
    contacts both have: correlation of N_s, RMS difference over the mean |N_s| of ``ref``, the
    share with the same sign, and the Jaccard index of the high-force sets (|N_s| above
    ``high_factor`` times each run's own mean |N_s|, over all contacts of either).

    >>> a = {"id1": np.array([1, 1, 2]), "id2": np.array([2, 3, 3])}
    >>> a["N_s"] = np.array([-2.0, -1.0, 1.0])
    >>> b = {"id1": np.array([1, 2]), "id2": np.array([2, 3]), "N_s": np.array([-2.0, -1.0])}
    >>> f = force_agreement(a, b)
    >>> f["common"], f["only_ref"], f["only_other"], f["same_sign"]
    (2, 1, 0, 0.5)
    >>> round(f["rms_diff_over_mean_abs"], 4), f["high_jaccard"]
    (1.0607, 1.0)
    """
    key = {}
    for name, c in (("ref", ref), ("other", other)):
        k = c["id1"].astype(np.int64) * (1 << 32) + c["id2"].astype(np.int64)
        key[name] = {int(x): i for i, x in enumerate(k)}
    common = sorted(set(key["ref"]) & set(key["other"]))
    ia = np.array([key["ref"][k] for k in common], dtype=int)
    ib = np.array([key["other"][k] for k in common], dtype=int)
    na, nb = ref["N_s"][ia], other["N_s"][ib]
    scale = float(np.mean(np.abs(ref["N_s"])))
    corr = float(np.corrcoef(na, nb)[0, 1]) if len(common) > 2 else float("nan")

    def high(c: dict, index: dict) -> set:
        strong = np.abs(c["N_s"]) > high_factor * np.mean(np.abs(c["N_s"]))
        return {k for k, i in index.items() if strong[i]}

    ha, hb = high(ref, key["ref"]), high(other, key["other"])
    return {
        "common": len(common),
        "only_ref": len(key["ref"]) - len(common),
        "only_other": len(key["other"]) - len(common),
        "correlation": corr,
        "rms_diff_over_mean_abs": float(np.sqrt(np.mean((na - nb) ** 2)) / scale),
        "same_sign": float(np.mean(np.sign(na) == np.sign(nb))),
        "high_jaccard": len(ha & hb) / max(len(ha | hb), 1),
    }


def spread(values: dict[str, float], reference: float) -> float:
    """(max - min) / |reference| over the values (NaN without a reference value).

    >>> spread({"a": 1.0, "b": 1.2, "c": 0.9}, 1.0)
    0.3
    """
    v = [x for x in values.values() if np.isfinite(x)]
    if not v or not reference:
        return float("nan")
    return round((max(v) - min(v)) / abs(reference), 12)


def study_size(n: int, cases: list[str], reference: str, args, work: Path) -> dict:
    runs = {c: run_case(n, c, args.tend, args.frames, args.seed, work, args.fresh) for c in cases}
    failed = {c: runs[c]["failed"] for c in cases if "failed" in runs[c]}
    if reference in failed:
        raise SystemExit(f"network_agreement_study: the reference run failed: {failed[reference]}")
    cases = [c for c in cases if c not in failed]
    h5 = {c: runs[c]["dir"] / "network.h5" for c in cases}
    series = {c: store.read_series(h5[c]) for c in cases}
    frames = {c: store.read_frame(h5[c], -1) for c in cases}
    first = store.read_frame(h5[reference], 0)
    radius = float(np.median(first["radius"]))
    ref = frames[reference]
    row = {"n": n, "reference": reference, "cases": {}, "measures": {}, "failed": failed}
    for c in cases:
        fr = frames[c]
        assert np.array_equal(fr["ids"], ref["ids"])
        row["cases"][c] = {
            "steps": runs[c]["steps"],
            "wall_s": runs[c]["wall_s"],
            "final": {m: float(series[c][m][-1]) for m in MEASURES},
            "positions": errors(fr["pos"], ref["pos"], first["pos"], radius),
            "forces": force_agreement(ref["contacts"], fr["contacts"], ref["high_factor"]),
        }
    overdamped = [c for c in cases if c != "explicit"]
    for m in MEASURES:
        ref_value = row["cases"][reference]["final"][m]
        start = float(series[reference][m][0])
        row["measures"][m] = {
            "start": start,
            "change": ref_value - start,
            "spread_overdamped": spread(
                {c: row["cases"][c]["final"][m] for c in overdamped}, ref_value
            ),
        }
    return row


def _fmt(x: float) -> str:
    if not np.isfinite(x):
        return "-"
    return f"{x:.4g}" if abs(x) >= 1e-3 or x == 0 else f"{x:.3e}"


def table(results: dict) -> str:
    cases = [c for c in ORDER if c in results["cases"]]
    lines = [
        "# network_agreement_study results",
        "",
        f"Written by `python workflows/network_agreement_study.py {' '.join(results['argv'])}`."
        f" Layers of N discs at the paper's area fraction (seed {results['seed']}), "
        f"`sinternet pipeline` to {results['tend']:g} s ({results['frames']} frames), one rank."
        " Against each layer's reference (`converged`, the fix's step rule at tol 1e-8, adaptive"
        f" 0.01, hfloor 1e-5, where it is run; else `{results['reference']}`): positions (RMS"
        " |dx| over the RMS displacement, max / R) and the force network on the contacts both"
        " have. The spread is over the overdamped cases, over the reference's value.",
        "",
    ]
    for row in results["rows"]:
        present = [c for c in cases if c in row["cases"]]
        lines += [f"## {row['n']} discs (reference: {row['reference']})", ""]
        lines.append(
            "| case | steps | run wall (s) | RMS dx % | p90 dx / R | max dx / R | "
            "N_s corr | N_s RMS diff / mean | same sign | high-force Jaccard |"
        )
        lines.append("|---" * 10 + "|")
        for c in present:
            e, f = row["cases"][c]["positions"], row["cases"][c]["forces"]
            lines.append(
                f"| {c} | {row['cases'][c]['steps']} | {row['cases'][c]['wall_s']:.1f} | "
                f"{100 * e['rms_dx_over_rms_displacement']:.3g} | {_fmt(e['p90_dx_over_R'])} | "
                f"{_fmt(e['max_dx_over_R'])} | {_fmt(f['correlation'])} | "
                f"{_fmt(f['rms_diff_over_mean_abs'])} | {_fmt(f['same_sign'])} | "
                f"{_fmt(f['high_jaccard'])} |"
            )
        lines += [
            "",
            "| measure | start | "
            + " | ".join(present)
            + " | change over the run | overdamped spread / value |",
        ]
        lines.append("|---" * (len(present) + 4) + "|")
        for m in MEASURES:
            ms = row["measures"][m]
            vals = " | ".join(_fmt(row["cases"][c]["final"][m]) for c in present)
            lines.append(
                f"| {m} | {_fmt(ms['start'])} | {vals} | {_fmt(ms['change'])} | "
                f"{_fmt(ms['spread_overdamped'])} |"
            )
        for c, why in row.get("failed", {}).items():
            lines.append(f"- `{c}` failed: {why}")
        lines.append("")
    return "\n".join(lines)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[500, 2000, 8000, 32000])
    p.add_argument("--cases", default=",".join(DEFAULT_CASES))
    p.add_argument("--tend", type=float, default=1e4)
    p.add_argument("--frames", type=int, default=10)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--step-max-n", type=int, default=2000, help="largest layer of case step")
    p.add_argument(
        "--converged-max-n",
        type=int,
        default=2000,
        help="largest layer of the cases given as [run] tables (converged, implicit_a...)",
    )
    p.add_argument("--reference", default="implicit_factor")
    p.add_argument("--output", type=Path, default=RESULTS / "network_agreement_study.json")
    p.add_argument("--work", type=Path, default=None, help="keep the runs here (and reuse them)")
    p.add_argument("--fresh", action="store_true", help="redo the runs kept in --work")
    p.add_argument("--fast", action="store_true")
    return p


def main(argv=None) -> dict:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser().parse_args(argv)
    cases = [c for c in args.cases.split(",") if c]
    unknown = [c for c in cases if c not in CASES]
    if unknown:
        parser().error(f"--cases {args.cases!r}: choose from {', '.join(CASES)}")
    if args.reference not in cases:
        parser().error(f"--reference {args.reference!r} is not among --cases {args.cases!r}")
    tables = [c for c in cases if isinstance(CASES[c], dict)]
    if tables and "implicit" not in cases:
        parser().error(f"--cases: {', '.join(tables)} run on the packing of implicit; add implicit")
    if args.fast:
        args.sizes, args.tend, args.frames = [150], 1e3, 4
    results = {
        "argv": argv,
        "cases": cases,
        "reference": args.reference,
        "seed": args.seed,
        "tend": args.tend,
        "frames": args.frames,
        "rows": [],
    }
    with tempfile.TemporaryDirectory() as tmp:
        work = args.work or Path(tmp)
        args.fresh = args.fresh or args.work is None
        work.mkdir(parents=True, exist_ok=True)
        for n in args.sizes:
            here = [
                c
                for c in ORDER
                if c in cases
                and (c != "step" or n <= args.step_max_n)
                and (not isinstance(CASES[c], dict) or n <= args.converged_max_n)
            ]
            # (the converged run is the reference where it is run)
            ref = "converged" if "converged" in here else args.reference
            results["rows"].append(study_size(n, here, ref, args, work))
            print(f"network_agreement_study: {n} discs done", flush=True)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(results, indent=1, default=str) + "\n")
    args.output.with_suffix(".md").write_text(table(results) + "\n")
    return results


if __name__ == "__main__":
    main()
