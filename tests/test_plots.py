"""Figures in the paper's convention: colours, widths, files (sinternet.plots)."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.colors import to_rgba

from sinternet import plots


def _square():
    pos = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], dtype=float) * 1e-4
    radius = np.full(4, 1.0e-4)
    i, j = np.array([0, 1, 2, 0]), np.array([1, 2, 3, 3])
    N_s = np.array([-2.0, 1.0, -1.0, 4.0])
    return pos, radius, i, j, N_s


def test_colours_follow_the_paper_convention():
    cols = plots.force_colours(np.array([-1.0, 2.0, -3.0]))
    assert cols == [plots.ATTRACTIVE, plots.REPULSIVE, plots.ATTRACTIVE]
    assert to_rgba(plots.ATTRACTIVE)[0] > 0.8 and to_rgba(plots.REPULSIVE)[:3] == (0, 0, 0)


def test_widths_are_proportional_to_force_over_mean():
    N_s = np.array([-2.0, 1.0, -1.0, 4.0])
    w = plots.force_line_widths(N_s)
    np.testing.assert_allclose(w, plots.LINE_WIDTH_PER_MEAN * np.abs(N_s) / 2.0)
    assert plots.force_line_widths(np.array([])).size == 0


def test_force_network_draws_one_line_per_contact(tmp_path):
    pos, radius, i, j, N_s = _square()
    fig, ax = plots.plt.subplots()
    plots.force_network(pos, radius, i, j, N_s, ax=ax, title="t")
    lines = [c for c in ax.collections if isinstance(c, plots.LineCollection)]
    assert len(lines) == 1
    segs = lines[0].get_segments()
    assert len(segs) == 4
    np.testing.assert_allclose(segs[1], [pos[1], pos[2]])  # centre to centre
    np.testing.assert_allclose(lines[0].get_linewidths(), plots.force_line_widths(N_s))
    reds = [tuple(c) for c in lines[0].get_colors()]
    assert reds[0] == to_rgba(plots.ATTRACTIVE) and reds[1] == to_rgba(plots.REPULSIVE)
    path = plots.save(fig, tmp_path / "f.png")
    assert path.stat().st_size > 1000


def test_contact_network_fills_polygons(tmp_path):
    pos, radius, i, j, _ = _square()
    fig, ax = plots.plt.subplots()
    plots.contact_network(pos, radius, i, j, ax=ax, polygons=[np.array([0, 1, 2, 3])])
    assert len(ax.patches) == 1
    assert [t.get_text() for t in ax.texts] == ["P1"]
    plots.save(fig, tmp_path / "c.png")


def test_animation_writes_a_gif(tmp_path):
    pos, radius, i, j, N_s = _square()
    frames = [
        {"pos": pos, "radius": radius, "i": i, "j": j, "N_s": N_s * s, "title": str(s)}
        for s in (1.0, -1.0, 2.0)
    ]
    path = plots.animate_force_network(frames, tmp_path / "a.gif", dpi=40)
    PIL = pytest.importorskip("PIL.Image")
    with PIL.open(path) as im:
        assert im.n_frames == 3
