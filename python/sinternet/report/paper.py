"""Study ``paper``: the paper's figures and its claims table.

Fig. 1 and 2 from the 50-particle benchmarks run in-process; Fig. 3-9 and the animation from an
analysed run folder (:func:`paper_run_figures`, also the figure hook of ``sinternet pipeline``
through :func:`pipeline_figures`); :func:`sinternet.report.claims.claims_table` turns the
measurements into the claims table (one row per claim, explicit DEM and overdamped side by side).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from sinternet import physics
from sinternet.report.claims import claims_markdown, claims_table
from sinternet.report.common import (AMIN, Snapshot, benchmark_packing, contact_keys, fmt,
                                     frame_errors, initial_necks, md_table, neck_scale,
                                     reference_run, rule_mass, simulate, write_csv, write_json)
from sinternet.report.index import write_index


def chain_stats(snap: Snapshot, radius: float, high_factor: float = 1.0) -> dict[str, float]:
    """High-force chains and force uniformity of one snapshot (``sinternet.network.forces``)."""
    from sinternet.network.forces import force_chains, high_force_mask

    n = len(snap.pos)
    if len(snap.N_s) == 0:
        return {"chains": 0, "max_chain": 0, "high": 0, "cv_absN": float("nan"),
                "frac_attractive": float("nan"), "mean_absN_Fs": float("nan")}
    high = high_force_mask(snap.N_s, high_factor)
    ch = force_chains(n, snap.id1, snap.id2, high)
    absn = np.abs(snap.N_s)
    return {"chains": ch.n, "max_chain": int(ch.sizes.max()) if ch.n else 0,
            "high": int(high.sum()), "cv_absN": float(absn.std() / absn.mean()) if absn.mean() > 0
            else float("nan"), "frac_attractive": float(np.mean(snap.N_s < 0)),
            "mean_absN_Fs": float(absn.mean() / physics.sintering_force(radius))}


def _draw_snapshot(ax, snap: Snapshot, radii: np.ndarray, title: str) -> None:
    from sinternet import plots

    fs = physics.sintering_force(float(np.mean(radii)))
    mean = float(np.mean(np.abs(snap.N_s))) / fs if len(snap.N_s) else float("nan")
    plots.force_network(snap.pos, radii, snap.id1, snap.id2, snap.N_s, ax=ax,
                        title=f"{title}\n<|N_s|>/F_s = {fmt(mean, 2)}")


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
        runs = {dt: simulate(x, r, mass=mass, dt=dt, times=[T], amin=AMIN, checks=4)
                for dt in (1.0, 0.1, 0.01)}
        bad = [dt for dt, res in runs.items() if not res.ok]
        if bad:
            raise RuntimeError(f"Fig. 1 {name}: explicit runs failed at dt = {bad}")
        c0 = initial_necks(x, r)
        i0, j0 = _contacts_of(x, r)
        plots.contact_network(x, r, i0, j0, ax=axes[row, 0],
                              title=f"{name}: initial state ({len(i0)} contacts)")
        for k, dt in enumerate((1.0, 0.1, 0.01)):
            s = runs[dt].at(T)
            _draw_snapshot(axes[row, k + 1], s, r,
                           f"dt = {dt:g} s: {s.step} steps, t = {s.time:g} s")
        _draw_snapshot(axes[row, 4], ref.at(T), r, f"overdamped (no inertia), t = {T:g} s")
        fine = runs[0.01].at(T)
        for dt in (1.0, 0.1, 0.01):
            s = runs[dt].at(T)
            e_fine = frame_errors(s, fine, x, R)
            e_ref = frame_errors(s, ref.at(T), x, R)
            result["rows"].append({
                "benchmark": name, "dt": dt, "steps": s.step, "mass": mass,
                "pos_median_vs_dt0.01": e_fine["pos_median"], "pos_max_vs_dt0.01": e_fine["pos_max"],
                "N_l2_vs_dt0.01": e_fine["N_l2"], "high_jaccard_vs_dt0.01": _high_jaccard(s, fine),
                "pos_rms_rel_vs_overdamped": e_ref["pos_rms_rel"],
                "N_rms_Fs_vs_overdamped": e_ref["N_rms_Fs"],
                **chain_stats(s, R)})
        result[f"{name}_overdamped"] = chain_stats(ref.at(T), R)
        result[f"{name}_mass"] = mass
        result[f"{name}_initial_c_z"] = c0
    fig1 = plots.save(fig, out / "fig1_benchmarks_98s.png")
    write_csv(out / "fig1_differences.csv", result["rows"])
    log("paper: Fig. 1 done")
    result["figure"] = fig1.name
    return result


def _contacts_of(x: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    from scipy.spatial import cKDTree

    pairs = cKDTree(x).query_pairs(2.0 * float(radii.max()), output_type="ndarray")
    if len(pairs) == 0:
        return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
    d = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
    keep = d < radii[pairs[:, 0]] + radii[pairs[:, 1]]
    return pairs[keep, 0], pairs[keep, 1]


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
            _draw_snapshot(axes[row, k], s, r, f"{name}, t = {t:g} s"
                           + (" (first step)" if t == 0 else ""))
        for method, rr in (("explicit", res), ("overdamped", ref)):
            for s in rr.snapshots:
                result["series"].append({"benchmark": name, "method": method, "time": s.time,
                                         **chain_stats(s, R)})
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
            axes[2].semilogy(t, [q["mean_absN_Fs"] for q in sel], ls, color=col,
                             label=f"{name} {method}")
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
            sum(q["chains"] > 0 for q in od) / len(od) if od else float("nan"))
        result[f"{name}_overdamped_force_max"] = float(np.nanmax(
            [q["mean_absN_Fs"] for q in od])) if od else float("nan")
    log("paper: Fig. 2 done")
    result["figures"] = [fig2.name, fig2b.name]
    return result


def _h5_frame(h5: Path, k: int) -> dict[str, Any]:
    """A frame of an analysis file as arrays with contact ends as row indices."""
    from sinternet import store

    fr = store.read_frame(h5, k)
    ids = np.asarray(fr["ids"])
    row = {int(v): q for q, v in enumerate(ids)}
    c = fr["contacts"]
    i = np.array([row[int(v)] for v in c["id1"]], dtype=int)
    j = np.array([row[int(v)] for v in c["id2"]], dtype=int)
    return {"time": fr["time"], "step": fr["step"], "pos": np.asarray(fr["pos"]),
            "radius": np.asarray(fr["radius"]), "ids": ids, "row": row, "i": i, "j": j,
            "N_s": np.asarray(c["N_s"]), "new": np.asarray(c.get("new", np.zeros(len(i), bool))),
            "high": np.asarray(c.get("high", np.zeros(len(i), bool)))}


def _nearest_frame(times: np.ndarray, t: float) -> int:
    return int(np.argmin(np.abs(np.asarray(times) - t)))


def paper_run_figures(h5: str | Path, folder: str | Path, gif_frames: int = 60
                      ) -> dict[str, Any]:
    """Fig. 3, 4, 5/6, 9 and the animation from an analysed run (``analysis HDF5``).

    Parameters
    ----------
    h5 : path
        The file written by :func:`sinternet.analyze.analyze_run` (``network.h5`` of a pipeline).
    folder : path
        Where the PNG/GIF/CSV/JSON go.
    gif_frames : int
        Largest number of frames of the animation (evenly subsampled).

    Returns
    -------
    dict
        Measured numbers (pores formed/closed, attractive fractions, rings, new contacts ...).
    """
    import h5py

    from sinternet import plots, store

    h5 = Path(h5)
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    ser = store.read_series(h5)
    times = np.asarray(ser["time"])
    nf = len(times)
    res: dict[str, Any] = {"h5": str(h5), "frames": nf, "t_end": float(times[-1]),
                           "figures": []}
    with h5py.File(h5, "r") as f:
        attrs = dict(f.attrs)
        run = json.loads(attrs["summary_json"]) if "summary_json" in attrs else {}
        tr = {k: f[f"tracking/{k}"][()] for k in f["tracking"]} if "tracking" in f else {}
        rings = {k: f[f"rings/{k}"][()] for k in f["rings"]} if "rings" in f else {}
        rtracks = {k: f[f"ring_tracks/{k}"][()] for k in f["ring_tracks"]} \
            if "ring_tracks" in f else {}
        ctracks = {k: f[f"chain_tracks/{k}"][()] for k in f["chain_tracks"]} \
            if "chain_tracks" in f else {}
    res["run"] = {k: run.get(k) for k in ("mass", "dt", "integrator", "steps", "simulated_time")
                  if k in run}
    first, last = _h5_frame(h5, 0), _h5_frame(h5, nf - 1)
    R = float(np.mean(first["radius"]))

    # ---- Fig. 3: contact networks, the eight largest tracked polygons
    P = len(tr.get("sides", []))
    polys, table = [], []
    if P:
        order = np.argsort(-np.asarray(tr["initial_pore_area"]))[:8]
        voff = tr["vertex_offsets"]
        for lab, p in enumerate(order):
            verts = tr["vertices"][voff[p]:voff[p + 1]]
            polys.append(np.array([first["row"][int(v)] for v in verts], dtype=int))
            a0 = float(tr["initial_pore_area"][p])
            a1 = float(tr["pore_area"][-1, p])
            cf = int(tr["closed_frame"][p])
            table.append({"polygon": f"P{lab + 1}", "sides": int(tr["sides"][p]),
                          "initial_pore_area_R2": a0 / R**2, "final_pore_area_R2": a1 / R**2,
                          "final_over_initial": a1 / a0 if a0 > 0 else float("nan"),
                          "inside_final": int(tr["n_inside"][-1, p]),
                          "triangles_final": int(tr["n_triangles"][-1, p]),
                          "max_sides_final": int(tr["max_sides"][-1, p]),
                          "closed_at": float(times[cf]) if cf >= 0 else float("nan"),
                          "fate": "closed" if cf >= 0 else "pore remains"})
    fig, axes = plots.plt.subplots(1, 2, figsize=(11, 5.5))
    plots.contact_network(first["pos"], first["radius"], first["i"], first["j"], ax=axes[0],
                          polygons=polys, title=f"contact network, t = {first['time']:g} s")
    plots.contact_network(last["pos"], last["radius"], last["i"], last["j"], ax=axes[1],
                          polygons=polys, title=f"t = {last['time']:.3g} s")
    res["figures"].append(plots.save(fig, out / "fig3_contact_network.png").name)
    write_csv(out / "fig3_polygons.csv", table)
    res["polygons"] = table
    if table:
        big = [q for q in table if q["fate"] == "pore remains"]
        res["pores_remaining_mean_initial_area_R2"] = float(np.mean(
            [q["initial_pore_area_R2"] for q in big])) if big else float("nan")
        closed = [q for q in table if q["fate"] == "closed"]
        res["closed_mean_initial_area_R2"] = float(np.mean(
            [q["initial_pore_area_R2"] for q in closed])) if closed else float("nan")

    # ---- Fig. 4: force networks early / late; attractive and repulsive fractions
    picks = sorted({_nearest_frame(times, t) for t in (5000.0, 25000.0)} |
                   {nf // 2, nf - 1})
    fig, axes = plots.plt.subplots(1, len(picks), figsize=(4.2 * len(picks), 4.4), squeeze=False)
    for ax, k in zip(axes[0], picks):
        fr = _h5_frame(h5, k)
        plots.force_network(fr["pos"], fr["radius"], fr["i"], fr["j"], fr["N_s"], ax=ax,
                            title=f"t = {fr['time']:.4g} s (step {fr['step']})", discs=False)
    res["figures"].append(plots.save(fig, out / "fig4_force_networks.png").name)
    fig, ax = plots.plt.subplots(figsize=(6, 3.8))
    fa = np.asarray(ser["frac_attractive"])
    fr_ = np.asarray(ser.get("frac_repulsive", 1 - fa))
    ax.plot(times, fa, color=plots.ATTRACTIVE, label="attractive (N_s < 0, 'compressive')")
    ax.plot(times, fr_, color=plots.REPULSIVE, label="repulsive (N_s > 0, 'tensile')")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("fraction of contacts")
    ax.set_xscale("symlog", linthresh=max(times[1] if nf > 1 else 1.0, 1.0))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    res["figures"].append(plots.save(fig, out / "fig4_attractive_fraction.png").name)
    res["frac_attractive_first"] = float(fa[0])
    res["frac_attractive_last"] = float(fa[-1])
    k5, k25 = _nearest_frame(times, 5000.0), _nearest_frame(times, 25000.0)
    res["frac_attractive_5000"], res["frac_attractive_25000"] = float(fa[k5]), float(fa[k25])
    res["t_frac_5000"], res["t_frac_25000"] = float(times[k5]), float(times[k25])
    res["frac_attractive_max"] = float(fa.max())
    res["t_frac_attractive_max"] = float(times[int(np.argmax(fa))])
    # ---- Fig. 5/6: force rings, F_in / F_on, lifetimes
    nr = np.asarray(ser.get("rings", np.zeros(nf)))
    res["max_rings"] = int(nr.max()) if nf else 0
    res["ring_tracks"] = int(len(rtracks.get("id", [])))
    if res["max_rings"] > 0:
        k = int(np.argmax(nr))
        fr = _h5_frame(h5, k)
        fig, ax = plots.plt.subplots(figsize=(6, 6))
        plots.force_network(fr["pos"], fr["radius"], fr["i"], fr["j"], fr["N_s"], ax=ax,
                            title=f"force rings at t = {fr['time']:.4g} s ({int(nr[k])} rings)",
                            discs=False)
        roff = rings["offsets"]
        moff = rings["member_offsets"]
        for q in range(int(roff[k]), int(roff[k + 1])):
            mem = rings["members"][moff[q]:moff[q + 1]]
            nb = int(rings["n_boundary"][q])
            b = np.array([fr["row"][int(v)] for v in mem[:nb]], dtype=int)
            ax.fill(fr["pos"][b, 0], fr["pos"][b, 1], alpha=0.2, color="#1f77b4")
            c = fr["pos"][b].mean(axis=0)
            ax.text(c[0], c[1], f"R{q - int(roff[k]) + 1}", fontsize=7, ha="center")
        res["figures"].append(plots.save(fig, out / "fig5_force_rings.png").name)
    fig, axes = plots.plt.subplots(1, 2, figsize=(10, 3.8))
    if len(rings.get("ratio", [])):
        roff = rings["offsets"]
        frame_of = np.repeat(np.arange(nf), np.diff(roff))
        for tid in np.unique(rings["track"])[:12]:
            sel = rings["track"] == tid
            axes[0].plot(times[frame_of[sel]], rings["ratio"][sel], "o-", ms=3, label=f"track {tid}")
        axes[0].axhline(1.0, color="k", lw=0.5)
        res["ring_ratio_median"] = float(np.median(rings["ratio"]))
    axes[0].set_xlabel("time (s)")
    axes[0].set_ylabel("F_in / F_on")
    axes[0].set_title("Fig. 6: force rings", fontsize=9)
    lr = np.asarray(rtracks.get("lifetime", []), dtype=float)
    lc = np.asarray(ctracks.get("lifetime", []), dtype=float)
    res["ring_lifetime_median"] = float(np.median(lr)) if len(lr) else float("nan")
    res["chain_lifetime_median"] = float(np.median(lc)) if len(lc) else float("nan")
    res["chain_tracks"] = int(len(lc))
    bins = np.logspace(0, np.log10(max(float(times[-1]), 10.0)), 25)
    if len(lc):
        axes[1].hist(np.maximum(lc, 1.0), bins=bins, alpha=0.6, label=f"chains ({len(lc)})")
    if len(lr):
        axes[1].hist(np.maximum(lr, 1.0), bins=bins, alpha=0.6, label=f"rings ({len(lr)})")
    axes[1].set_xscale("log")
    axes[1].set_xlabel("lifetime (s)")
    axes[1].set_ylabel("tracks")
    axes[1].legend(fontsize=7)
    res["figures"].append(plots.save(fig, out / "fig6_rings_lifetimes.png").name)

    # ---- Fig. 9: new contacts vs new contacts with high force
    nc = np.asarray(ser["new_contacts"])
    nh = np.asarray(ser["new_contacts_high"])
    res["new_contacts_total"] = int(nc.sum())
    res["new_contacts_high_total"] = int(nh.sum())
    res["new_high_repulsive"] = int(np.sum(ser.get("new_contacts_high_repulsive", [0])))
    res["new_high_attractive"] = int(np.sum(ser.get("new_contacts_high_attractive", [0])))
    fig, ax = plots.plt.subplots(figsize=(6.5, 3.8))
    ax.plot(times, nc, "o-", ms=3, label=f"new contacts (total {res['new_contacts_total']})")
    ax.plot(times, nh, "x--", ms=4, label=f"new contacts with high force "
            f"(total {res['new_contacts_high_total']})")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("per analysed frame")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    res["figures"].append(plots.save(fig, out / "fig9_new_contacts.png").name)

    # ---- series summary and the animation
    fig, axes = plots.plt.subplots(1, 3, figsize=(13, 3.6))
    axes[0].plot(times, ser["coordination"])
    axes[0].set_ylabel("mean coordination")
    axes[1].plot(times, np.asarray(ser["pore_area"]) / R**2)
    axes[1].set_ylabel("pore area / R^2")
    axes[2].plot(times, ser["high_force_chains"], label="high-force chains")
    axes[2].plot(times, nr, label="force rings")
    axes[2].legend(fontsize=7)
    for ax in axes:
        ax.set_xlabel("time (s)")
        ax.grid(True, alpha=0.3)
    res["figures"].append(plots.save(fig, out / "run_series.png").name)
    write_csv(out / "run_series.csv", [{k: float(np.asarray(v)[q]) for k, v in ser.items()
                                        if np.ndim(v) == 1 and len(v) == nf}
                                       for q in range(nf)])
    ks = np.unique(np.linspace(0, nf - 1, min(gif_frames, nf)).round().astype(int))

    def frames():
        for k in ks:
            fr = _h5_frame(h5, int(k))
            yield {"pos": fr["pos"], "radius": fr["radius"], "i": fr["i"], "j": fr["j"],
                   "N_s": fr["N_s"], "title": f"t = {fr['time']:.4g} s"}

    res["figures"].append(plots.animate_force_network(frames(), out / "force_network.gif").name)
    res["gif_frames"] = int(len(ks))
    write_json(out / "run_summary.json", res)
    return res


def pipeline_figures(h5: str | Path, folder: str | Path) -> dict[str, Any]:
    """The hook of ``sinternet pipeline``: the run's figures into ``folder``."""
    return paper_run_figures(h5, folder)


def _find_h5(run_dir: Path) -> Path:
    for name in ("network.h5", "analysis.h5"):
        if (run_dir / name).exists():
            return run_dir / name
    found = sorted(run_dir.glob("*.h5"))
    if not found:
        from sinternet.errors import UserError

        raise UserError(f"no analysis HDF5 in {run_dir}: run 'sinternet analyze {run_dir} "
                        f"--output {run_dir}/network.h5' (or make run) first")
    return found[0]


def _event_figures(run_dir: Path, folder: Path) -> dict[str, Any]:
    """Fig. 7/8 of a run refined by ``sinternet refine`` (its ``events/index.json``), drawn into
    ``folder``; without refined events, a note of the command that makes them."""
    from sinternet import refine

    if not (run_dir / refine.EVENTS_DIR / refine.INDEX_NAME).is_file():
        return {"figures": {}, "events": {},
                "note": f"no refined events: run `sinternet refine {run_dir}` first"}
    folder.mkdir(parents=True, exist_ok=True)
    res = refine.event_figures(run_dir, folder=folder)
    return {"figures": {k: Path(v).name for k, v in res["figures"].items()},
            "events": res["events"], "note": ""}


def study_paper(output: str | Path = "report", fast: bool = False,
                run: str | Path | None = None, run_overdamped: str | Path | None = None,
                log: Callable[[str], None] = print) -> dict[str, Any]:
    """Study 3: the paper's figures and the claims table.

    Parameters
    ----------
    output : path
        Report folder (writes ``<output>/paper/``).
    fast : bool
        Coarser series for Fig. 2.
    run : path, optional
        A run folder of the 500-particle layer with its analysis (``network.h5``, from
        ``make run``): adds Fig. 3-9, the animation and the explicit column of the Fig. 3-9
        claims.
    run_overdamped : path, optional
        The same layer run with the overdamped integrator: its figures and the overdamped column
        of the Fig. 3-9 claims (``not run`` without it).
    log : callable
        Progress messages.
    """
    out = Path(output) / "paper"
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    f1 = _paper_fig1(out, fast, log)
    f2 = _paper_fig2(out, fast, log)
    runs: dict[str, Any] = {}
    for key, rd in (("explicit", run), ("overdamped", run_overdamped)):
        if rd is not None:
            rd = Path(rd)
            runs[key] = paper_run_figures(_find_h5(rd), out / f"run_{key}")
            runs[key]["run_dir"] = str(rd)
            runs[key]["events"] = _event_figures(rd, out / f"run_{key}" / "events")
            log(f"paper: run figures ({key}) done")
    claims = claims_table(f1, f2, runs)
    write_csv(out / "claims.csv", claims)
    summary = {"fig1": {k: v for k, v in f1.items() if k != "rows"}, "fig1_rows": f1["rows"],
               "fig2": {k: v for k, v in f2.items() if k != "series"},
               "runs": runs, "claims": claims, "fast": fast,
               "seconds": time.perf_counter() - t0}
    write_json(out / "summary.json", summary)
    (out / "section.md").write_text(_section_paper(f1, f2, runs, claims, fast))
    write_index(output)
    return summary


def _section_paper(f1: Mapping, f2: Mapping, runs: Mapping, claims: Sequence[Mapping],
                   fast: bool) -> str:
    L = ["## The paper reproduced", ""]
    if fast:
        L += ["*Fast mode: coarse Fig. 2 series.*", ""]
    L += ["Force networks in the paper's convention: red = attractive (N_s < 0, the paper's "
          "'compressive'), black = repulsive (N_s > 0, 'tensile'), line width ∝ |N_s| / <|N_s|>.",
          "", "### Fig. 1: the 50-particle benchmarks at t = 98 s", "",
          f"One mass for all three steps: the stability rule for dt = 1 s with the necks at 98 s "
          f"(random50 {fmt(f1['random50_mass'], 2)} kg, regular50 {fmt(f1['regular50_mass'], 2)} "
          "kg), as the paper changes only dt. Last column: the inertia-free (overdamped) answer.",
          "", f"![Fig. 1](paper/{f1['figure']})", ""]
    hdr = ["benchmark", "dt (s)", "steps", "median |dx|/R vs dt=0.01", "max |dx|/R",
           "N_s rel. L2 vs dt=0.01", "high-force Jaccard", "RMS |dx| rel. vs overdamped",
           "<|N_s|>/F_s", "attractive fraction", "chains"]
    L += [md_table(hdr, [[q["benchmark"], fmt(q["dt"]), q["steps"], fmt(q["pos_median_vs_dt0.01"]),
                          fmt(q["pos_max_vs_dt0.01"]), fmt(q["N_l2_vs_dt0.01"]),
                          fmt(q["high_jaccard_vs_dt0.01"]), fmt(q["pos_rms_rel_vs_overdamped"]),
                          fmt(q["mean_absN_Fs"]), fmt(q["frac_attractive"]), q["chains"]]
                         for q in f1["rows"]]), "",
          "Overdamped at 98 s: <|N_s|>/F_s = " + ", ".join(
              f"{n} {fmt(f1[f'{n}_overdamped']['mean_absN_Fs'])}" for n in ("random50", "regular50"))
          + " - with equal initial necks the inertia-free layer contracts uniformly and every "
          "neck is balanced, so the force network of explicit DEM at this time is inertia.", "",
          "### Fig. 2: random vs regular, dt = 1 s", "",
          f"Mass by the stability rule for dt = 1 s with the necks at 1e4 s (random50 "
          f"{fmt(f2['random50_mass'], 2)} kg, regular50 {fmt(f2['regular50_mass'], 2)} kg).", "",
          f"![Fig. 2](paper/{f2['figures'][0]})", f"![chains](paper/{f2['figures'][1]})", "",
          f"- random50: high-force chains in {f2['random50_chain_fraction']:.0%} of the frames; "
          f"regular50: {f2['regular50_chain_fraction']:.0%} (first {fmt(f2['regular50_first_chain'])}"
          f" s, last {fmt(f2['regular50_last_chain'])} s). Late coefficient of variation of |N_s|: "
          f"random {fmt(f2['random50_cv_late'])}, regular {fmt(f2['regular50_cv_late'])}.", ""]
    for key, r in runs.items():
        d = f"paper/run_{key}"
        L += [f"### The 500-particle layer ({key}: `{r['run_dir']}`)", "",
              f"{r['frames']} analysed frames up to t = {r['t_end']:.4g} s; run: " +
              ", ".join(f"{k} {fmt(v) if not isinstance(v, str) else v}"
                        for k, v in r["run"].items()) + ".", "",
              f"![Fig. 3]({d}/fig3_contact_network.png)", ""]
        if r.get("polygons"):
            L += [md_table(["polygon", "sides", "initial pore / R^2", "final pore / R^2",
                            "final/initial", "particles inside", "triangles inside",
                            "largest sub-polygon", "closed at (s)", "fate"],
                           [[q["polygon"], q["sides"], fmt(q["initial_pore_area_R2"]),
                             fmt(q["final_pore_area_R2"]), fmt(q["final_over_initial"]),
                             q["inside_final"], q["triangles_final"], q["max_sides_final"],
                             fmt(q["closed_at"]), q["fate"]] for q in r["polygons"]]), ""]
        else:
            L += ["No closed polygon of >= 4 sides in the first frame (nothing to track).", ""]
        for fig, cap in (("fig4_force_networks.png", "Fig. 4: force networks"),
                         ("fig4_attractive_fraction.png", "attractive/repulsive fractions"),
                         ("fig5_force_rings.png", "Fig. 5: force rings"),
                         ("fig6_rings_lifetimes.png", "Fig. 6: F_in/F_on and lifetimes"),
                         ("fig9_new_contacts.png", "Fig. 9: new contacts"),
                         ("run_series.png", "series"), ("force_network.gif", "animation")):
            if fig in r["figures"]:
                L += [f"![{cap}]({d}/{fig})", ""]
        ev = r.get("events") or {}
        L += ["#### Fig. 7/8: a new high force, a decaying high-force chain (dense re-runs)", ""]
        if not ev.get("figures"):
            L += [f"({ev.get('note') or 'no refined events'}.)", ""]
        else:
            L += ["Each event was re-run from the run's last restart file before it with dense "
                  "output over its window (`sinternet refine`): the event is bracketed by the "
                  "dense frames instead of the coarse ones.", "",
                  md_table(["event", "kind", "window (s)", "coarse interval (s)",
                            "dense interval (s)", "event between (s)"],
                           [[name, e.get("kind", ""),
                             f"{fmt(e['window'][0])} - {fmt(e['window'][1])}"
                             if e.get("window") else "",
                             fmt(e.get("coarse_interval")), fmt(e.get("dense_interval")),
                             f"{fmt(e['bracket'][0])} - {fmt(e['bracket'][1])}"
                             if e.get("bracket") else ""]
                            for name, e in ev["events"].items()]), ""]
            for name, fig in ev["figures"].items():
                L += [f"![{name}]({d}/events/{fig})", ""]
    L += ["### Claims of the paper", "",
          "One row per claim. Explicit DEM: the 50-particle runs above and `--run`; overdamped: "
          "the overdamped reference of the same packings and `--run-overdamped`. The last column "
          "is computed from the two verdicts: yes when one holds and the other does not, no when "
          "they agree, cannot tell when a run is missing or cannot decide the claim.", "",
          claims_markdown(claims), ""]
    if not runs:
        L += ["(The 500-particle rows need a run: `make run`, then `sinternet report paper --run "
              "runs/paper500`.)", ""]
    return "\n".join(L) + "\n"
