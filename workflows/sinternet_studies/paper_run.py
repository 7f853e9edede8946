"""Fig. 3-9 and the animation of an analysed 500-particle run (:func:`paper_run_figures`).

The numbers come from :func:`sinternet_studies.claim_measures.run_measures` (the claims table's
measures); this module only draws them and the run's frames.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from sinternet_studies.common import write_csv, write_json

#: Polygons highlighted in Fig. 3: this many of the largest and as many of the smallest.
HIGHLIGHT_EACH = 4


def h5_frame(h5: Path, k: int) -> dict[str, Any]:
    """A frame of an analysis file as arrays with contact ends as row indices."""
    from sinternet import store

    fr = store.read_frame(h5, k)
    ids = np.asarray(fr["ids"])
    row = {int(v): q for q, v in enumerate(ids)}
    c = fr["contacts"]
    i = np.array([row[int(v)] for v in c["id1"]], dtype=int)
    j = np.array([row[int(v)] for v in c["id2"]], dtype=int)
    return {
        "time": fr["time"],
        "step": fr["step"],
        "pos": np.asarray(fr["pos"]),
        "radius": np.asarray(fr["radius"]),
        "ids": ids,
        "row": row,
        "i": i,
        "j": j,
        "N_s": np.asarray(c["N_s"]),
        "new": np.asarray(c.get("new", np.zeros(len(i), bool))),
        "high": np.asarray(c.get("high", np.zeros(len(i), bool))),
    }


def nearest_frame(times: np.ndarray, t: float) -> int:
    """Index of the frame nearest time ``t``."""
    return int(np.argmin(np.abs(np.asarray(times) - t)))


def _read_groups(h5: Path) -> dict[str, dict[str, np.ndarray]]:
    import h5py

    with h5py.File(h5, "r") as f:
        out = {g: {k: f[f"{g}/{k}"][()] for k in f[g]} for g in ("tracking", "rings") if g in f}
        out["attrs"] = dict(f.attrs)
    return out


def _fig3(
    h5: Path, out: Path, m: Mapping[str, Any], tr: Mapping[str, np.ndarray], res: dict[str, Any]
) -> None:
    """Fig. 3: contact networks with large and small tracked polygons; fate against size."""
    from sinternet import plots

    nf = m["frames"]
    first, last = h5_frame(h5, 0), h5_frame(h5, nf - 1)
    R = m["R"]
    f3 = m["fig3"]
    P = int(f3.get("polygons", 0))
    polys, table = [], []
    if P:
        order = np.argsort(-np.asarray(tr["initial_pore_area"]))
        pick = (
            list(order[:HIGHLIGHT_EACH]) + list(order[-HIGHLIGHT_EACH:][::-1])
            if P > 2 * HIGHLIGHT_EACH
            else list(order)
        )
        voff = tr["vertex_offsets"]
        for lab, p in enumerate(pick):
            verts = tr["vertices"][voff[p] : voff[p + 1]]
            polys.append(np.array([first["row"][int(v)] for v in verts], dtype=int))
            a0 = float(tr["initial_pore_area"][p])
            a1 = float(tr["pore_area"][-1, p])
            table.append(
                {
                    "polygon": f"P{lab + 1}",
                    "sides": int(tr["sides"][p]),
                    "initial_pore_area_R2": a0 / R**2,
                    "final_pore_area_R2": a1 / R**2,
                    "final_over_initial": a1 / a0 if a0 > 0 else float("nan"),
                    "inside_final": int(tr["n_inside"][-1, p]),
                    "triangles_final": int(tr["n_triangles"][-1, p]),
                    "max_sides_final": int(tr["max_sides"][-1, p]),
                    "fate": f3["fates"][p],
                }
            )
    fig, axes = plots.plt.subplots(1, 3, figsize=(16, 5.5))
    plots.contact_network(
        first["pos"],
        first["radius"],
        first["i"],
        first["j"],
        ax=axes[0],
        polygons=polys,
        title=f"contact network, t = {first['time']:g} s "
        f"(P1-P{min(HIGHLIGHT_EACH, len(polys))} largest, the rest smallest)",
    )
    plots.contact_network(
        last["pos"],
        last["radius"],
        last["i"],
        last["j"],
        ax=axes[1],
        polygons=polys,
        title=f"t = {last['time']:.3g} s",
    )
    if P:
        plots.pore_fates(
            axes[2],
            f3["initial_pore_area_R2"],
            f3["fates"],
            f3["sides"],
            title=f"fate of all {P} polygons (>= 4 sides); Mann-Whitney p = {f3['p']:.2g}",
        )
    res["figures"].append(plots.save(fig, out / "fig3_contact_network.png").name)
    write_csv(out / "fig3_polygons.csv", table)
    write_csv(
        out / "fig3_fates.csv",
        [
            {"sides": s, "initial_pore_area_R2": a, "fate": f}
            for s, a, f in zip(
                f3.get("sides", []), f3.get("initial_pore_area_R2", []), f3.get("fates", [])
            )
        ],
    )
    res["polygons"] = table


def _fig4(
    h5: Path, out: Path, ser: Mapping[str, np.ndarray], m: Mapping[str, Any], res: dict[str, Any]
) -> None:
    """Fig. 4: force networks at 5000, 25000 s, mid and end; fractions and CV over time."""
    from sinternet import plots

    times = np.asarray(ser["time"])
    nf = len(times)
    picks = sorted({nearest_frame(times, t) for t in (5000.0, 25000.0)} | {nf // 2, nf - 1})
    fig, axes = plots.plt.subplots(1, len(picks), figsize=(4.2 * len(picks), 4.4), squeeze=False)
    for ax, k in zip(axes[0], picks):
        fr = h5_frame(h5, k)
        plots.force_network(
            fr["pos"],
            fr["radius"],
            fr["i"],
            fr["j"],
            fr["N_s"],
            ax=ax,
            title=f"t = {fr['time']:.4g} s (step {fr['step']})",
            discs=False,
        )
    res["figures"].append(plots.save(fig, out / "fig4_force_networks.png").name)
    fig, axes = plots.plt.subplots(1, 2, figsize=(11, 3.8))
    fa = np.asarray(ser["frac_attractive"])
    fr_ = np.asarray(ser.get("frac_repulsive", 1 - fa))
    axes[0].plot(times, fa, color=plots.ATTRACTIVE, label="attractive (N_s < 0, 'compressive')")
    axes[0].plot(times, fr_, color=plots.REPULSIVE, label="repulsive (N_s > 0, 'tensile')")
    axes[0].set_ylabel("fraction of contacts")
    axes[1].plot(times, m["cv_series"], color="C0")
    axes[1].set_ylabel("coefficient of variation of |N_s|")
    for ax in axes:
        ax.set_xlabel("time (s)")
        ax.set_xscale("symlog", linthresh=max(times[1] if nf > 1 else 1.0, 1.0))
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    res["figures"].append(plots.save(fig, out / "fig4_attractive_fraction.png").name)
    for k in (
        "frac_attractive_first",
        "frac_attractive_last",
        "frac_attractive_5000",
        "frac_attractive_25000",
        "t_frac_5000",
        "t_frac_25000",
    ):
        res[k] = m["fig4"][k]


def _fig56(
    h5: Path,
    out: Path,
    ser: Mapping[str, np.ndarray],
    m: Mapping[str, Any],
    rings: Mapping[str, np.ndarray],
    res: dict[str, Any],
) -> None:
    """Fig. 5: the frame with the most rings; Fig. 6: F_in/F_on and survival curves."""
    from sinternet import plots
    from sinternet.network.events import survival_curve

    times = np.asarray(ser["time"])
    nf = len(times)
    nr = np.asarray(ser.get("rings", np.zeros(nf)))
    res["max_rings"] = int(nr.max()) if nf else 0
    if res["max_rings"] > 0:
        k = int(np.argmax(nr))
        fr = h5_frame(h5, k)
        fig, ax = plots.plt.subplots(figsize=(6, 6))
        plots.force_network(
            fr["pos"],
            fr["radius"],
            fr["i"],
            fr["j"],
            fr["N_s"],
            ax=ax,
            title=f"force rings at t = {fr['time']:.4g} s ({int(nr[k])} rings)",
            discs=False,
        )
        roff, moff = rings["offsets"], rings["member_offsets"]
        for q in range(int(roff[k]), int(roff[k + 1])):
            mem = rings["members"][moff[q] : moff[q + 1]]
            b = np.array([fr["row"][int(v)] for v in mem[: int(rings["n_boundary"][q])]])
            ax.fill(fr["pos"][b, 0], fr["pos"][b, 1], alpha=0.2, color="#1f77b4")
            c = fr["pos"][b].mean(axis=0)
            ax.text(c[0], c[1], f"R{q - int(roff[k]) + 1}", fontsize=7, ha="center")
        res["figures"].append(plots.save(fig, out / "fig5_force_rings.png").name)
    fig, axes = plots.plt.subplots(1, 2, figsize=(11, 3.8))
    if len(rings.get("ratio", [])):
        size = np.asarray(rings["n_boundary"]) + np.asarray(rings["n_inside"])
        axes[0].plot(
            size + np.random.default_rng(0).uniform(-0.2, 0.2, len(size)),
            rings["ratio"],
            ".",
            ms=3,
            alpha=0.5,
        )
        axes[0].axhline(1.0, color="k", lw=0.5)
        axes[0].set_yscale("log")
    axes[0].set_xlabel("particles in the ring")
    axes[0].set_ylabel("F_in / F_on")
    axes[0].set_title("Fig. 6: force rings", fontsize=9)
    curves = {"rings": survival_curve(m["ring_durations"], m["ring_censored"])}
    for f, t in m["thresholds"].items():
        curves[f"chains > {f} <|N_s|>"] = survival_curve(t["chain_durations"], t["chain_censored"])
    plots.survival(axes[1], curves, title="lifetimes (Kaplan-Meier, censored at the end)")
    res["figures"].append(plots.save(fig, out / "fig6_rings_lifetimes.png").name)
    res["ring_tracks"] = len(m["ring_durations"])
    res["ring_ratio_median"] = m["rings"]["ratio_median"]


def _fig9(out: Path, ser: Mapping[str, np.ndarray], res: dict[str, Any]) -> None:
    """Fig. 9: new contacts and new contacts with a high force per frame."""
    from sinternet import plots

    times = np.asarray(ser["time"])
    nc, nh = np.asarray(ser["new_contacts"]), np.asarray(ser["new_contacts_high"])
    res["new_contacts_total"] = int(nc.sum())
    res["new_contacts_high_total"] = int(nh.sum())
    res["new_high_repulsive"] = int(np.sum(ser.get("new_contacts_high_repulsive", [0])))
    res["new_high_attractive"] = int(np.sum(ser.get("new_contacts_high_attractive", [0])))
    fig, ax = plots.plt.subplots(figsize=(6.5, 3.8))
    ax.plot(times, np.cumsum(nc), "-", label=f"new contacts (total {res['new_contacts_total']})")
    ax.plot(
        times,
        np.cumsum(nh),
        "--",
        label=f"new contacts with high force (total {res['new_contacts_high_total']})",
    )
    ax.set_xlabel("time (s)")
    ax.set_ylabel("cumulative count")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    res["figures"].append(plots.save(fig, out / "fig9_new_contacts.png").name)


def _series_and_gif(
    h5: Path,
    out: Path,
    ser: Mapping[str, np.ndarray],
    R: float,
    gif_frames: int,
    res: dict[str, Any],
) -> None:
    from sinternet import plots

    times = np.asarray(ser["time"])
    nf = len(times)
    fig, axes = plots.plt.subplots(1, 3, figsize=(13, 3.6))
    axes[0].plot(times, ser["coordination"])
    axes[0].set_ylabel("mean coordination")
    axes[1].plot(times, np.asarray(ser["pore_area"]) / R**2)
    axes[1].set_ylabel("pore area / R^2")
    axes[2].plot(times, ser["high_force_chains"], label="high-force chains")
    axes[2].plot(times, ser.get("rings", np.zeros(nf)), label="force rings")
    axes[2].legend(fontsize=7)
    for ax in axes:
        ax.set_xlabel("time (s)")
        ax.grid(True, alpha=0.3)
    res["figures"].append(plots.save(fig, out / "run_series.png").name)
    write_csv(
        out / "run_series.csv",
        [
            {k: float(np.asarray(v)[q]) for k, v in ser.items() if np.ndim(v) == 1 and len(v) == nf}
            for q in range(nf)
        ],
    )
    ks = np.unique(np.linspace(0, nf - 1, min(gif_frames, nf)).round().astype(int))

    def frames():
        for k in ks:
            fr = h5_frame(h5, int(k))
            yield {
                "pos": fr["pos"],
                "radius": fr["radius"],
                "i": fr["i"],
                "j": fr["j"],
                "N_s": fr["N_s"],
                "title": f"t = {fr['time']:.4g} s",
            }

    res["figures"].append(plots.animate_force_network(frames(), out / "force_network.gif").name)
    res["gif_frames"] = int(len(ks))


def paper_run_figures(
    h5: str | Path,
    folder: str | Path,
    gif_frames: int = 60,
    measures: Mapping[str, Any] | None = None,
    run_dir: str | Path | None = None,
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
    measures : mapping, optional
        :func:`~sinternet_studies.claim_measures.run_measures` of the run, if already made.
    run_dir : path, optional
        The run folder (its refined ``events/`` enter the measures); default: the HDF5's folder.

    Returns
    -------
    dict
        ``measures`` (the claim measures) and the figure numbers (``polygons``: the highlighted
        polygons; attractive fractions, rings, new contacts ...), ``figures`` (file names).
    """
    from sinternet import store
    from sinternet_studies.claims import measures_of

    h5 = Path(h5)
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    m = measures if measures is not None else measures_of(Path(run_dir) if run_dir else h5)
    ser = store.read_series(h5)
    g = _read_groups(h5)
    attrs = g.pop("attrs")
    run = json.loads(attrs["summary_json"]) if "summary_json" in attrs else {}
    res: dict[str, Any] = {
        "h5": str(h5),
        "frames": m["frames"],
        "t_end": m["t_end"],
        "figures": [],
        "measures": m,
    }
    res["run"] = {
        k: run.get(k) for k in ("mass", "dt", "integrator", "steps", "simulated_time") if k in run
    }
    _fig3(h5, out, m, g.get("tracking", {}), res)
    _fig4(h5, out, ser, m, res)
    _fig56(h5, out, ser, m, g.get("rings", {}), res)
    _fig9(out, ser, res)
    _series_and_gif(h5, out, ser, m["R"], gif_frames, res)
    write_json(out / "run_summary.json", res)
    return res
