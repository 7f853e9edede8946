"""Study ``paper``: the paper's figures and its claims table.

Fig. 1 and 2 from the 50-particle benchmarks run in-process; Fig. 3-9 and the animation from an
analysed run folder (:func:`paper_run_figures`, also the figure hook of ``sinternet pipeline``
through :func:`pipeline_figures`); :func:`sinternet_studies.claims.claims_table` turns the
measurements into the claims table (one row per claim, explicit DEM and overdamped side by side).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from sinternet import physics
from sinternet.geometry import contact_pairs
from sinternet.network.forces import HIGH_FACTORS
from sinternet_studies.claims import claims_table, claims_text, dump_json, write_claims
from sinternet_studies.common import (
    AMIN,
    Snapshot,
    benchmark_packing,
    contact_keys,
    fmt,
    frame_errors,
    initial_necks,
    neck_scale,
    reference_run,
    rule_mass,
    simulate,
    write_csv,
    write_json,
)
from sinternet_studies.index import write_index
from sinternet_studies.paper_run import paper_run_figures
from sinternet_studies.paper_section import section_paper

__all__ = [
    "chain_stats",
    "find_h5",
    "paper_run_figures",
    "pipeline_figures",
    "resolve_runs",
    "study_paper",
]


def chain_stats(snap: Snapshot, radius: float, high_factor: float = 1.0) -> dict[str, float]:
    """High-force chains and force uniformity of one snapshot (``sinternet.network.forces``)."""
    from sinternet.network.forces import force_chains, high_force_mask

    n = len(snap.pos)
    if len(snap.N_s) == 0:
        return {
            "chains": 0,
            "max_chain": 0,
            "high": 0,
            "cv_absN": float("nan"),
            "frac_attractive": float("nan"),
            "mean_absN_Fs": float("nan"),
        }
    high = high_force_mask(snap.N_s, high_factor)
    ch = force_chains(n, snap.id1, snap.id2, high)
    absn = np.abs(snap.N_s)
    return {
        "chains": ch.n,
        "max_chain": int(ch.sizes.max()) if ch.n else 0,
        "high": int(high.sum()),
        "cv_absN": float(absn.std() / absn.mean()) if absn.mean() > 0 else float("nan"),
        "frac_attractive": float(np.mean(snap.N_s < 0)),
        "mean_absN_Fs": float(absn.mean() / physics.sintering_force(radius)),
    }


def _draw_snapshot(ax, snap: Snapshot, radii: np.ndarray, title: str) -> None:
    from sinternet import plots

    fs = physics.sintering_force(float(np.mean(radii)))
    mean = float(np.mean(np.abs(snap.N_s))) / fs if len(snap.N_s) else float("nan")
    plots.force_network(
        snap.pos,
        radii,
        snap.id1,
        snap.id2,
        snap.N_s,
        ax=ax,
        title=f"{title}\n<|N_s|>/F_s = {fmt(mean, 2)}",
    )


def _high_jaccard(a: Snapshot, b: Snapshot) -> float:
    """Jaccard overlap of the high-force contact sets of two snapshots (same site?)."""
    from sinternet.network.forces import high_force_mask

    n = len(a.pos)
    ka = set(contact_keys(a.id1, a.id2, n)[high_force_mask(a.N_s)].tolist())
    kb = set(contact_keys(b.id1, b.id2, n)[high_force_mask(b.N_s)].tolist())
    return len(ka & kb) / len(ka | kb) if (ka | kb) else 1.0


def _paper_fig1(out: Path, fast: bool, log: Callable[[str], None]) -> dict[str, Any]:
    from sinternet import plots

    T = 98.0
    fig, axes = plots.plt.subplots(2, 5, figsize=(15, 6.4))
    result: dict[str, Any] = {"rows": []}
    for row, name in enumerate(("random50", "regular50")):
        pk = benchmark_packing(name)
        x, r = pk.positions, pk.radii
        R = float(r.mean())
        ref = reference_run(x, r, [T], 2e-3)
        c, z = neck_scale(ref.at(T), R)
        mass = rule_mass(1.0, c, z)
        runs = {
            dt: simulate(x, r, mass=mass, dt=dt, times=[T], amin=AMIN, checks=4)
            for dt in (1.0, 0.1, 0.01)
        }
        bad = [dt for dt, res in runs.items() if not res.ok]
        if bad:
            raise RuntimeError(f"Fig. 1 {name}: explicit runs failed at dt = {bad}")
        c0 = initial_necks(x, r)
        pairs0 = contact_pairs(x, r)
        i0, j0 = pairs0.i, pairs0.j
        plots.contact_network(
            x, r, i0, j0, ax=axes[row, 0], title=f"{name}: initial state ({len(i0)} contacts)"
        )
        for k, dt in enumerate((1.0, 0.1, 0.01)):
            s = runs[dt].at(T)
            _draw_snapshot(
                axes[row, k + 1], s, r, f"dt = {dt:g} s: {s.step} steps, t = {s.time:g} s"
            )
        _draw_snapshot(axes[row, 4], ref.at(T), r, f"overdamped (no inertia), t = {T:g} s")
        fine = runs[0.01].at(T)
        for dt in (1.0, 0.1, 0.01):
            s = runs[dt].at(T)
            e_fine = frame_errors(s, fine, x, R)
            e_ref = frame_errors(s, ref.at(T), x, R)
            result["rows"].append(
                {
                    "benchmark": name,
                    "dt": dt,
                    "steps": s.step,
                    "mass": mass,
                    "pos_median_vs_dt0.01": e_fine["pos_median"],
                    "pos_max_vs_dt0.01": e_fine["pos_max"],
                    "N_l2_vs_dt0.01": e_fine["N_l2"],
                    "high_jaccard_vs_dt0.01": _high_jaccard(s, fine),
                    "pos_rms_rel_vs_overdamped": e_ref["pos_rms_rel"],
                    "N_rms_Fs_vs_overdamped": e_ref["N_rms_Fs"],
                    **chain_stats(s, R),
                }
            )
        result[f"{name}_overdamped"] = chain_stats(ref.at(T), R)
        result[f"{name}_mass"] = mass
        result[f"{name}_initial_c_z"] = c0
    fig1 = plots.save(fig, out / "fig1_benchmarks_98s.png")
    write_csv(out / "fig1_differences.csv", result["rows"])
    log("paper: Fig. 1 done")
    result["figure"] = fig1.name
    return result


def _paper_fig2(out: Path, fast: bool, log: Callable[[str], None]) -> dict[str, Any]:
    from sinternet import plots

    shots = (0.0, 700.0, 5000.0, 10000.0)
    every = 500.0 if fast else 100.0
    series_t = sorted(set(np.arange(every, shots[-1] + every / 2, every).tolist()) | set(shots[1:]))
    fig, axes = plots.plt.subplots(2, 4, figsize=(12, 6.4))
    result: dict[str, Any] = {"series": []}
    for row, name in enumerate(("random50", "regular50")):
        pk = benchmark_packing(name)
        x, r = pk.positions, pk.radii
        R = float(r.mean())
        ref = reference_run(x, r, series_t, 4e-3 if fast else 2e-3)
        c, z = neck_scale(ref.at(shots[-1]), R)
        mass = rule_mass(1.0, c, z)
        res = simulate(x, r, mass=mass, dt=1.0, times=[1.0] + series_t, amin=AMIN, checks=2)
        if not res.ok:
            raise RuntimeError(f"Fig. 2 {name}: the explicit run failed: {res.message}")
        # t = 0: the state at rest (first step of 1 s shows the same forces within 1e-3)
        for k, t in enumerate(shots):
            s = res.at(max(t, 1.0))
            _draw_snapshot(
                axes[row, k], s, r, f"{name}, t = {t:g} s" + (" (first step)" if t == 0 else "")
            )
        for method, rr in (("explicit", res), ("overdamped", ref)):
            for s in rr.snapshots:
                result["series"].append(
                    {
                        "benchmark": name,
                        "method": method,
                        "time": s.time,
                        **chain_stats(s, R),
                        **{f"chains_{f:g}": chain_stats(s, R, f)["chains"] for f in HIGH_FACTORS},
                    }
                )
        result[f"{name}_mass"] = mass
    fig2 = plots.save(fig, out / "fig2_random_vs_regular.png")
    write_csv(out / "fig2_chains.csv", result["series"])
    fig, axes = plots.plt.subplots(1, 3, figsize=(13, 3.8))
    for name, col in (("random50", "C0"), ("regular50", "C1")):
        for method, ls in (("explicit", "-"), ("overdamped", ":")):
            sel = [q for q in result["series"] if q["benchmark"] == name and q["method"] == method]
            t = [q["time"] for q in sel]
            axes[0].plot(t, [q["chains"] for q in sel], ls, color=col, label=f"{name} {method}")
            axes[1].plot(t, [q["max_chain"] for q in sel], ls, color=col, label=f"{name} {method}")
            axes[2].semilogy(
                t, [q["mean_absN_Fs"] for q in sel], ls, color=col, label=f"{name} {method}"
            )
    axes[0].set_ylabel("high-force chains (>= 3 particles)")
    axes[1].set_ylabel("particles in the largest chain")
    axes[2].set_ylabel("<|N_s|> / F_s")
    for ax in axes:
        ax.set_xlabel("time (s)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=6)
    fig2b = plots.save(fig, out / "fig2_chains_over_time.png")
    for name in ("random50", "regular50"):
        ex = [q for q in result["series"] if q["benchmark"] == name and q["method"] == "explicit"]
        with_chain = [q["time"] for q in ex if q["chains"] > 0]
        result[f"{name}_chain_fraction"] = len(with_chain) / len(ex) if ex else float("nan")
        result[f"{name}_first_chain"] = min(with_chain) if with_chain else float("nan")
        result[f"{name}_last_chain"] = max(with_chain) if with_chain else float("nan")
        result[f"{name}_cv_late"] = float(np.nanmean([q["cv_absN"] for q in ex[-5:]]))
        od = [q for q in result["series"] if q["benchmark"] == name and q["method"] == "overdamped"]
        result[f"{name}_overdamped_chain_fraction"] = (
            sum(q["chains"] > 0 for q in od) / len(od) if od else float("nan")
        )
        result[f"{name}_overdamped_force_max"] = (
            float(np.nanmax([q["mean_absN_Fs"] for q in od])) if od else float("nan")
        )
        for f in HIGH_FACTORS:
            for pre, sel in (("", ex), ("overdamped_", od)):
                result[f"{name}_{pre}chain_fraction_{f:g}"] = (
                    sum(q[f"chains_{f:g}"] > 0 for q in sel) / len(sel) if sel else float("nan")
                )
    log("paper: Fig. 2 done")
    result["figures"] = [fig2.name, fig2b.name]
    return result


def pipeline_figures(h5: str | Path, folder: str | Path) -> dict[str, Any]:
    """The hook of ``sinternet pipeline``: the run's figures into ``folder``.

    The run folder is the HDF5's folder (its refined ``events/`` enter the measures, which are
    cached in ``claim_measures.json`` there).
    """
    return paper_run_figures(h5, folder, run_dir=Path(h5).parent)


def find_h5(run_dir: Path) -> Path:
    """The analysis HDF5 of a run folder (``network.h5``, ``analysis.h5`` or the one ``*.h5``)."""
    run_dir = Path(run_dir)
    for name in ("network.h5", "analysis.h5"):
        if (run_dir / name).exists():
            return run_dir / name
    found = sorted(run_dir.glob("*.h5"))
    if not found:
        from sinternet.errors import UserError

        hint = " (make run writes runs/paper500/explicit and runs/paper500/overdamped)"
        raise UserError(
            f"no analysis HDF5 in {run_dir}: run 'sinternet analyze {run_dir} "
            f"--output {run_dir}/network.h5' (or make run) first{hint}"
        )
    return found[0]


_find_h5 = find_h5


def resolve_runs(
    run: str | Path | None, run_overdamped: str | Path | None
) -> tuple[Path | None, Path | None]:
    """The explicit and overdamped run folders of ``--run`` / ``--run-overdamped``.

    A ``--run`` folder without an analysis of its own but with ``explicit/`` (and
    ``overdamped/``) run folders inside, as ``make run`` writes ``runs/paper500``, stands for
    both: ``explicit/`` is the explicit run and ``overdamped/`` the overdamped one unless
    ``--run-overdamped`` is given.
    """
    ex = Path(run) if run is not None else None
    od = Path(run_overdamped) if run_overdamped is not None else None
    if ex is not None and not list(ex.glob("*.h5")) and (ex / "explicit").is_dir():
        if od is None and (ex / "overdamped").is_dir():
            od = ex / "overdamped"
        ex = ex / "explicit"
    return ex, od


def _fingerprint(fast: bool) -> str:
    """Key of the cached 50-particle results: the code that makes them and the mode."""
    import hashlib

    import sinternet
    from sinternet.network import forces

    h = hashlib.sha256(f"{sinternet.__version__} fast={fast}".encode())
    for mod in (__file__, forces.__file__, Path(__file__).with_name("common.py")):
        h.update(Path(mod).read_bytes())
    return h.hexdigest()[:16]


def fifty_results(
    out: Path, fast: bool, log: Callable[[str], None], reuse: bool = True
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Fig. 1 and 2 (the 50-particle benchmarks), reused from ``out/fifty.json`` when the code
    and the mode are unchanged (``reuse``) and their figures are there."""
    cache = out / "fifty.json"
    key = _fingerprint(fast)
    if reuse and cache.is_file():
        try:
            got = json.loads(cache.read_text())
        except ValueError:
            got = {}
        figs = [got.get("fig1", {}).get("figure")] + list(got.get("fig2", {}).get("figures", []))
        if got.get("key") == key and all(f and (out / f).is_file() for f in figs):
            log(f"paper: Fig. 1 and 2 reused from {cache}")
            return got["fig1"], got["fig2"]
    t0 = time.perf_counter()
    f1 = _paper_fig1(out, fast, log)
    f2 = _paper_fig2(out, fast, log)
    dump_json(cache, {"key": key, "fig1": f1, "fig2": f2})
    log(f"paper: Fig. 1 and 2 (50-particle benchmarks) in {time.perf_counter() - t0:.0f} s")
    return f1, f2


def _up_to_date(path: Path, *deps: Path) -> bool:
    return path.is_file() and all(
        path.stat().st_mtime >= d.stat().st_mtime for d in deps if d.is_file()
    )


def _run_part(key: str, rd: Path, out: Path, log: Callable[[str], None]) -> dict[str, Any]:
    """Figures, measures and refined events of one run, reused when up to date."""
    import shutil

    from sinternet_studies.claims import measures_of

    t0 = time.perf_counter()
    h5 = find_h5(rd)
    folder = out / f"run_{key}"
    folder.mkdir(parents=True, exist_ok=True)
    m = measures_of(rd)
    cached = rd / "claim_measures.json"
    own = rd / "figures" / "run_summary.json"  # drawn by the pipeline
    if _up_to_date(own, h5, cached):
        res = json.loads(own.read_text())
        for name in res.get("figures", []):
            shutil.copy2(rd / "figures" / name, folder / name)
        res["measures"] = m
        log(f"paper: run figures ({key}) reused from {own.parent}")
    else:
        res = paper_run_figures(h5, folder, measures=m)
    res["run_dir"] = str(rd)
    res["events"] = _event_figures(rd, folder / "events")
    log(f"paper: run {key} ({rd}): measures and figures in {time.perf_counter() - t0:.0f} s")
    return res


def _event_figures(run_dir: Path, folder: Path) -> dict[str, Any]:
    """Fig. 7/8 of a run refined by ``sinternet refine`` (its ``events/index.json``), drawn into
    ``folder`` (reused while newer than the index); without refined events, a note of the
    command that makes them."""
    from sinternet import refine

    index = run_dir / refine.EVENTS_DIR / refine.INDEX_NAME
    if not index.is_file():
        return {
            "figures": {},
            "events": {},
            "note": f"no refined events: run `sinternet refine {run_dir}` first",
        }
    folder.mkdir(parents=True, exist_ok=True)
    done = folder / "event_figures.json"
    if _up_to_date(done, index):
        got = json.loads(done.read_text())
        if all((folder / v).is_file() for v in got["figures"].values()):
            return got
    res = refine.event_figures(run_dir, folder=folder)
    got = {
        "figures": {k: Path(v).name for k, v in res["figures"].items()},
        "events": res["events"],
        "note": "",
    }
    dump_json(done, got)
    return got


def study_paper(
    output: str | Path = "report",
    fast: bool = False,
    run: str | Path | None = None,
    run_overdamped: str | Path | None = None,
    log: Callable[[str], None] = print,
    reuse: bool = True,
) -> dict[str, Any]:
    """Study 3: the paper's figures and the claims table.

    Parameters
    ----------
    output : path
        Report folder: writes ``<output>/paper/`` and the claims table
        ``<output>/claims.md`` and ``<output>/claims.json``.
    fast : bool
        Coarser series for Fig. 2.
    run : path, optional
        A run folder of the 500-particle layer with its analysis (``network.h5``): adds
        Fig. 3-9, the animation and the explicit column of the Fig. 3-9 claims.  A folder of
        ``make run`` (``runs/paper500`` with ``explicit/`` and ``overdamped/``) gives both
        columns (:func:`resolve_runs`).
    run_overdamped : path, optional
        The same layer run with the overdamped integrator: its figures and the overdamped column
        of the Fig. 3-9 claims (``not run`` without it).
    log : callable
        Progress messages; the claims table is printed through it at the end.
    reuse : bool
        Reuse the 50-particle results, measures and figures made by the same code from the same
        inputs (``False``: redo everything).
    """
    out = Path(output) / "paper"
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    f1, f2 = fifty_results(out, fast, log, reuse)
    runs: dict[str, Any] = {}
    ex, od = resolve_runs(run, run_overdamped)
    for key, rd in (("explicit", ex), ("overdamped", od)):
        if rd is not None:
            runs[key] = _run_part(key, rd, out, log)
    claims = claims_table(f1, f2, runs)
    write_csv(out / "claims.csv", claims)
    md, js = write_claims(claims, output, {k: r["run_dir"] for k, r in runs.items()})
    summary = {
        "fig1": {k: v for k, v in f1.items() if k != "rows"},
        "fig1_rows": f1["rows"],
        "fig2": {k: v for k, v in f2.items() if k != "series"},
        "runs": runs,
        "claims": claims,
        "fast": fast,
        "seconds": time.perf_counter() - t0,
    }
    write_json(out / "summary.json", summary)
    (out / "section.md").write_text(section_paper(f1, f2, runs, claims, fast))
    write_index(output)
    log(
        "claims of the paper (explicit DEM | overdamped | depends on inertia):\n"
        + claims_text(claims)
        + f"\n  table with the measured values: {md} and {js}"
    )
    return summary
