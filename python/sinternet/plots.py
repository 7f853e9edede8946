"""Figures in the paper's conventions (matplotlib, Agg backend: no display needed).

Force network (Wang & Chen, Sec. 3)
    A line between the centres of every pair of contacting particles; **red** for attractive
    contacts (``N_s < 0``, the paper's "compressive"), **black** for repulsive ones (``N_s > 0``,
    the paper's "tensile"); line width proportional to ``|N_s| / <|N_s|>`` (the mean over all
    contacts of the frame), so a line of width ``LINE_WIDTH_PER_MEAN`` carries the mean force.
Contact network (Sec. 4.1)
    A grey line between the centres of every pair in contact; chosen polygons (lists of particle
    ids along their boundary) filled in distinct colours and labelled.

All functions draw into a given :class:`matplotlib.axes.Axes` (or make a figure when none is
given) and return it; :func:`save` writes a PNG and closes the figure.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PatchCollection  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

#: Colour of attractive (N_s < 0, "compressive") contacts.
ATTRACTIVE = "#d62728"
#: Colour of repulsive (N_s > 0, "tensile") contacts.
REPULSIVE = "black"
#: Line width (points) of a contact carrying the mean |N_s|.
LINE_WIDTH_PER_MEAN = 1.2
#: Colours of highlighted polygons (P1-P8 ...).
POLYGON_COLOURS = (
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#17becf",
    "#bcbd22",
    "#7f7f7f",
    "#d62728",
)


def _axes(ax=None, size: float = 5.0):
    if ax is None:
        _, ax = plt.subplots(figsize=(size, size))
    return ax


def force_line_widths(
    N_s: np.ndarray, per_mean: float = LINE_WIDTH_PER_MEAN, max_width: float = 8.0
) -> np.ndarray:
    """Line widths ``per_mean * |N_s| / <|N_s|>`` (capped at ``max_width`` points)."""
    N_s = np.asarray(N_s, dtype=float)
    if len(N_s) == 0:
        return np.zeros(0)
    mean = float(np.mean(np.abs(N_s)))
    if not mean > 0:
        return np.full(len(N_s), 0.3)
    return np.minimum(per_mean * np.abs(N_s) / mean, max_width)


def force_colours(N_s: np.ndarray) -> list[str]:
    """Red for attractive (``N_s < 0``), black for repulsive (``N_s >= 0``)."""
    return [ATTRACTIVE if v < 0 else REPULSIVE for v in np.asarray(N_s)]


def draw_discs(
    ax,
    pos: np.ndarray,
    radius: np.ndarray,
    colour: str = "#bbbbbb",
    lw: float = 0.4,
    fill: str = "none",
) -> None:
    """Disc outlines (the particles) under a network."""
    patches = [Circle((float(p[0]), float(p[1])), float(r)) for p, r in zip(pos, radius)]
    ax.add_collection(PatchCollection(patches, facecolor=fill, edgecolor=colour, linewidths=lw))


def _finish(ax, pos: np.ndarray, radius: np.ndarray, title: str | None) -> None:
    pad = float(np.max(radius)) * 1.5 if len(radius) else 0.0
    ax.set_xlim(pos[:, 0].min() - pad, pos[:, 0].max() + pad)
    ax.set_ylim(pos[:, 1].min() - pad, pos[:, 1].max() + pad)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title, fontsize=9)


def force_network(
    pos: np.ndarray,
    radius: np.ndarray,
    i: np.ndarray,
    j: np.ndarray,
    N_s: np.ndarray,
    ax=None,
    title: str | None = None,
    discs: bool = True,
    highlight: np.ndarray | None = None,
):
    """Draw the force network of one frame.

    Parameters
    ----------
    pos : numpy.ndarray
        (N, 2) centres.
    radius : numpy.ndarray
        (N,) radii.
    i, j : numpy.ndarray
        (M,) contact ends as row indices into ``pos``.
    N_s : numpy.ndarray
        (M,) signed normal forces (> 0 repulsive).
    ax : matplotlib.axes.Axes, optional
    title : str, optional
    discs : bool
        Draw the particle outlines.
    highlight : numpy.ndarray, optional
        (M,) bool: contacts to mark (e.g. new contacts) with a blue dot at mid-contact.

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = _axes(ax)
    pos = np.asarray(pos, dtype=float)
    if discs:
        draw_discs(ax, pos, radius)
    if len(i):
        segs = np.stack([pos[i], pos[j]], axis=1)
        ax.add_collection(
            LineCollection(
                segs, colors=force_colours(N_s), linewidths=force_line_widths(N_s), capstyle="round"
            )
        )
        if highlight is not None and np.any(highlight):
            mid = 0.5 * (pos[i[highlight]] + pos[j[highlight]])
            ax.plot(mid[:, 0], mid[:, 1], "o", ms=3, color="#1f77b4", zorder=5)
    _finish(ax, pos, radius, title)
    return ax


def contact_network(
    pos: np.ndarray,
    radius: np.ndarray,
    i: np.ndarray,
    j: np.ndarray,
    ax=None,
    title: str | None = None,
    polygons: Sequence[np.ndarray] | None = None,
    labels: Sequence[str] | None = None,
    discs: bool = True,
):
    """Draw the contact network with chosen polygons filled and labelled.

    Parameters
    ----------
    pos, radius, i, j
        As :func:`force_network`.
    polygons : sequence of numpy.ndarray, optional
        Row indices of each polygon's boundary, in order.
    labels : sequence of str, optional
        One label per polygon (``P1`` ... by default).

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = _axes(ax)
    pos = np.asarray(pos, dtype=float)
    if discs:
        draw_discs(ax, pos, radius, colour="#dddddd")
    for k, poly in enumerate(polygons or []):
        poly = np.asarray(poly, dtype=int)
        if len(poly) < 3:
            continue
        col = POLYGON_COLOURS[k % len(POLYGON_COLOURS)]
        ax.add_patch(
            Polygon(
                pos[poly], closed=True, facecolor=col, alpha=0.35, edgecolor=col, lw=1.5, zorder=1
            )
        )
        c = pos[poly].mean(axis=0)
        lab = labels[k] if labels is not None else f"P{k + 1}"
        ax.text(c[0], c[1], lab, ha="center", va="center", fontsize=7, color="black", zorder=6)
    if len(i):
        segs = np.stack([pos[i], pos[j]], axis=1)
        ax.add_collection(LineCollection(segs, colors="#444444", linewidths=0.6, zorder=2))
    _finish(ax, pos, radius, title)
    return ax


def series(
    ax,
    x: np.ndarray,
    ys: Mapping[str, np.ndarray],
    xlabel: str,
    ylabel: str,
    logx: bool = False,
    logy: bool = False,
    styles: Mapping[str, str] | None = None,
):
    """Several named series against one abscissa."""
    for name, y in ys.items():
        ax.plot(x, y, (styles or {}).get(name, "-"), label=name, lw=1.2, ms=3)
    if logx:
        ax.set_xscale("log")
    if logy:
        ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    return ax


FATE_STYLE = {
    "keeps a pore": ("o", "#1f77b4"),
    "annihilated": ("x", "#d62728"),
    "merged": ("s", "#7f7f7f"),
}


def pore_fates(
    ax,
    area: np.ndarray,
    fates: Sequence[str],
    sides: np.ndarray | None = None,
    title: str | None = None,
):
    """Fate of each tracked polygon against its initial pore area (Fig. 3's claim).

    One row per fate (keeps a pore / annihilated / merged), one marker per polygon at its
    initial pore area (log axis), jittered vertically by its number of sides when given.
    """
    area = np.asarray(area, dtype=float)
    fates = np.asarray(fates)
    names = [f for f in FATE_STYLE if np.any(fates == f)]
    for row, name in enumerate(names):
        sel = fates == name
        y = np.full(sel.sum(), float(row))
        if sides is not None:
            y = y + 0.06 * (np.asarray(sides)[sel] - 5)
        mk, col = FATE_STYLE[name]
        ax.plot(
            np.maximum(area[sel], 1e-6),
            y,
            mk,
            color=col,
            ms=4,
            alpha=0.7,
            label=f"{name} ({int(sel.sum())})",
        )
    ax.set_yticks(range(len(names)))
    ax.set_yticklabels(names)
    ax.set_xscale("log")
    ax.set_xlabel("initial pore area / R^2")
    ax.grid(True, axis="x", which="both", alpha=0.3)
    ax.legend(fontsize=7)
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def survival(
    ax,
    curves: Mapping[str, tuple[np.ndarray, np.ndarray]],
    title: str | None = None,
    xlabel: str = "lifetime (s)",
):
    """Kaplan-Meier survival curves (step plots) of named track kinds."""
    for name, (t, s) in curves.items():
        if len(t):
            ax.step(
                np.concatenate([[0.0], t]), np.concatenate([[1.0], s]), where="post", label=name
            )
    ax.set_xscale(
        "symlog", linthresh=max([float(t[0]) for t, _ in curves.values() if len(t)] or [1.0])
    )
    ax.set_ylim(0, 1.02)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("fraction still alive")
    ax.grid(True, alpha=0.3)
    if any(len(t) for t, _ in curves.values()):  # (no curve: nothing to name)
        ax.legend(fontsize=7)
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def work_precision(
    ax,
    groups: Mapping[str, tuple[np.ndarray, np.ndarray, Sequence[str]]],
    title: str | None = None,
    ylabel: str = "relative error",
):
    """Log-log error against wall time, one marker series per method.

    ``groups[name] = (wall, error, point_labels)``; non-positive errors are drawn at the floor.
    """
    markers = "osD^v<>ph*"
    for k, (name, (wall, err, labels)) in enumerate(groups.items()):
        wall = np.asarray(wall, dtype=float)
        err = np.asarray(err, dtype=float)
        ok = np.isfinite(err) & np.isfinite(wall) & (wall > 0)
        if not np.any(ok):
            continue
        e = np.maximum(err[ok], 1e-16)
        o = np.argsort(wall[ok])
        ax.plot(wall[ok][o], e[o], marker=markers[k % len(markers)], ms=4, lw=0.8, label=name)
        for w, ee, lab in zip(wall[ok], e, np.asarray(labels, dtype=object)[ok]):
            if lab:
                ax.annotate(
                    str(lab), (w, ee), fontsize=5, xytext=(2, 2), textcoords="offset points"
                )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel(ylabel)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    if title:
        ax.set_title(title, fontsize=9)
    return ax


#: Marker and colour of each stability class.
STABILITY_STYLE = {
    "stable": ("o", "#2ca02c"),
    "inertia": ("s", "#ff7f0e"),
    "unstable": ("x", "#d62728"),
    "refused": ("D", "#7f7f7f"),
}


def stability_map(
    ax,
    dt: np.ndarray,
    mass: np.ndarray,
    cls: Sequence[str],
    bounds: Mapping[str, tuple[np.ndarray, np.ndarray]],
    title: str | None = None,
):
    """Classes of (dt, mass) points with the predicted bound lines ``mass(dt)``."""
    cls = np.asarray(cls)
    for name, (mk, col) in STABILITY_STYLE.items():
        sel = cls == name
        if np.any(sel):
            label = {"inertia": "stable, inertia-dominated (>10 % off)"}.get(name, name)
            ax.plot(
                np.asarray(dt)[sel], np.asarray(mass)[sel], mk, color=col, ms=7, label=label, mew=2
            )
    for k, (name, (bx, by)) in enumerate(bounds.items()):
        ax.plot(bx, by, ["-", "--", ":", "-."][k % 4], color="k", lw=1, label=name)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("time step dt (s)")
    ax.set_ylabel("particle mass m (kg)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=6, loc="lower right")
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def save(fig, path: str | Path, dpi: int = 130) -> Path:
    """Write ``fig`` as PNG (parents created) and close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def animate_force_network(
    frames: Iterable[Mapping], path: str | Path, fps: int = 8, size: float = 5.0, dpi: int = 80
) -> Path:
    """A GIF of force networks (``PillowWriter``).

    Each frame is a mapping with ``pos``, ``radius``, ``i``, ``j``, ``N_s`` and ``title``.
    """
    from matplotlib.animation import PillowWriter

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(size, size))
    writer = PillowWriter(fps=fps)
    with writer.saving(fig, str(path), dpi):
        for fr in frames:
            ax.clear()
            force_network(
                fr["pos"],
                fr["radius"],
                fr["i"],
                fr["j"],
                fr["N_s"],
                ax=ax,
                title=fr.get("title"),
                discs=fr.get("discs", False),
            )
            writer.grab_frame()
    plt.close(fig)
    return path


def event_figure(view, zoom: float = 6.0):
    """Fig. 7 / Fig. 8 of one refined event (:class:`sinternet.refine.figures.EventView`).

    A row of force-network panels of dense frames (:func:`force_network`), zoomed on the
    event's particles (``zoom`` mean radii around them), the event contacts marked; below, the
    plotted force against time from the dense frames with the coarse frames and the high-force
    threshold overlaid, and the dense interval in which the event happens shaded.
    """
    from sinternet.store import read_frame

    ev, picks, t = view.event, view.panels, view.time
    fig = plt.figure(figsize=(3.2 * len(picks), 6.6))
    gs = fig.add_gridspec(2, len(picks), height_ratios=(1.25, 1.0))
    keys = set(ev.contacts)
    centre = half = None
    for col, k in enumerate(picks):
        fr = read_frame(view.dense_h5, k)
        row = {int(v): q for q, v in enumerate(np.asarray(fr["ids"]))}
        c = fr["contacts"]
        i = np.array([row[int(v)] for v in c["id1"]], dtype=int)
        j = np.array([row[int(v)] for v in c["id2"]], dtype=int)
        mark = np.array([(int(p), int(q)) in keys for p, q in zip(c["id1"], c["id2"])], dtype=bool)
        pos, rad = np.asarray(fr["pos"], dtype=float), np.asarray(fr["radius"], dtype=float)
        ax = fig.add_subplot(gs[0, col])
        force_network(
            pos,
            rad,
            i,
            j,
            np.asarray(c["N_s"]),
            ax=ax,
            highlight=mark,
            title=f"({chr(ord('a') + col)}) t = {fr['time']:.6g} s, step {fr['step']}",
        )
        mine = np.array([row[p] for p in ev.particles if p in row], dtype=int)
        if centre is None:
            centre = pos[mine].mean(axis=0)
            half = float(np.max(np.linalg.norm(pos[mine] - centre, axis=1))) + zoom * float(
                np.mean(rad)
            )
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        tip = pos[mine].mean(axis=0)
        ax.annotate(
            "",
            xy=(tip[0], tip[1]),
            xytext=(tip[0] + 0.55 * half, tip[1] + 0.55 * half),
            arrowprops={"arrowstyle": "->", "color": "#1f77b4", "lw": 1.5},
        )
    ax = fig.add_subplot(gs[1, :])
    y, thr, b = view.value, view.threshold, view.bracket
    ax.plot(t, y, "o-", ms=3, lw=1, color="#1f77b4", label=f"dense re-run ({len(t)} frames)")
    ax.plot(
        view.coarse_time,
        view.coarse_value,
        "s",
        ms=9,
        mfc="none",
        mew=1.5,
        color="k",
        label=f"coarse run ({len(view.coarse_value)} frames)",
    )
    ax.plot(
        t,
        thr,
        "--",
        lw=1,
        color="#7f7f7f",
        label=f"high-force threshold {view.high_factor:g} <|N_s|>",
    )
    ax.plot(
        view.coarse_time,
        view.coarse_threshold,
        "x",
        ms=7,
        color="#7f7f7f",
        label="threshold in the coarse frames",
    )
    for k in picks:
        ax.axvline(t[k], color="#bbbbbb", lw=0.6, zorder=0)
    if np.isfinite(b[0]):
        ax.axvspan(
            b[0],
            b[1],
            color="#ff7f0e",
            alpha=0.2,
            label=f"event between {b[0]:.6g} and {b[1]:.6g} s",
        )
    ax.set_xlabel("time (s)")
    ax.set_ylabel(view.ylabel)
    if np.nanmin(np.concatenate([y, thr])) > 0:
        ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    title = (
        "Fig. 7: a new high force appears"
        if ev.kind == "new_high"
        else "Fig. 8: a high-force chain decays"
    )
    ax.set_title(
        f"{title} ({ev.name}, coarse frame {ev.frame} at t = {ev.time:.4g} s; "
        "panels: red attractive, black repulsive, width |N_s|/<|N_s|>, dots = "
        "event contacts)",
        fontsize=9,
    )
    return fig
