"""The planar embedding of the contact network: crossing contact segments, and the contacts
left out so that no two cross (see "Embedding" in :mod:`sinternet.network.polygons`).

Of every crossing pair the contact with the smaller geometric overlap
``R_i + R_j - |x_i - x_j|`` is left out (ties: the longer one; greedy, weakest first).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


def _orient(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


def find_crossings(pos: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Pairs of contact segments that cross properly (share no end particle).

    Parameters
    ----------
    pos : numpy.ndarray
        (N, 2) centres.
    i, j : numpy.ndarray
        (E,) end particles (row indices) of each contact.

    Returns
    -------
    numpy.ndarray
        (K, 2) int pairs of edge indices ``(e, f)``, ``e < f``.
    """
    if len(i) < 2:
        return np.zeros((0, 2), dtype=np.int64)
    a, b = pos[i], pos[j]
    mid = 0.5 * (a + b)
    length = np.linalg.norm(b - a, axis=1)
    # two crossing segments have midpoints closer than the mean of their lengths <= max length
    cand = cKDTree(mid).query_pairs(float(length.max()) * (1 + 1e-9), output_type="ndarray")
    if len(cand) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    cross = segment_pairs_cross(pos, i, j, cand[:, 0], cand[:, 1])
    out = np.stack([cand[cross, 0], cand[cross, 1]], axis=1).astype(np.int64)
    return np.sort(out, axis=1)


def segment_pairs_cross(
    pos: np.ndarray, i: np.ndarray, j: np.ndarray, e: np.ndarray, f: np.ndarray
) -> np.ndarray:
    """For candidate pairs of segments ``(e, f)``: do they cross properly?

    Segments sharing an end particle never cross; touching or collinear ones do not count.
    """
    share = (i[e] == i[f]) | (i[e] == j[f]) | (j[e] == i[f]) | (j[e] == j[f])
    p, q, r, s = pos[i[e]], pos[j[e]], pos[i[f]], pos[j[f]]
    o1 = _orient(p[:, 0], p[:, 1], q[:, 0], q[:, 1], r[:, 0], r[:, 1])
    o2 = _orient(p[:, 0], p[:, 1], q[:, 0], q[:, 1], s[:, 0], s[:, 1])
    o3 = _orient(r[:, 0], r[:, 1], s[:, 0], s[:, 1], p[:, 0], p[:, 1])
    o4 = _orient(r[:, 0], r[:, 1], s[:, 0], s[:, 1], q[:, 0], q[:, 1])
    return ~share & (o1 * o2 < 0) & (o3 * o4 < 0)


def _crossing_chords(
    pos: np.ndarray, i: np.ndarray, j: np.ndarray, ci: np.ndarray, cj: np.ndarray, chunk: int = 256
) -> np.ndarray:
    """Mask of the chords ``(ci, cj)`` that cross an edge ``(i, j)`` or another chord.

    Chords are few and long, so: bounding-box test of every chord against every segment.
    """
    si, sj = np.concatenate([i, ci]), np.concatenate([j, cj])
    lo = np.minimum(pos[si], pos[sj])
    hi = np.maximum(pos[si], pos[sj])
    n_e = len(i)
    bad = np.zeros(len(ci), dtype=bool)
    for k in range(0, len(ci), chunk):
        c = np.arange(k, min(k + chunk, len(ci))) + n_e
        hit = np.all(
            (lo[c, None, :] <= hi[None, :, :]) & (hi[c, None, :] >= lo[None, :, :]), axis=2
        )
        a, b = np.nonzero(hit)
        a = c[a]
        x = segment_pairs_cross(pos, si, sj, a, b)
        bad[a[x] - n_e] = True
    return bad


def planarize(pos: np.ndarray, radius: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Mask of the contacts kept in the planar embedding (see module docstring).

    Returns
    -------
    numpy.ndarray
        (E,) bool, False for the contacts left out because they cross a stronger one.
    """
    keep = np.ones(len(i), dtype=bool)
    cross = find_crossings(pos, i, j)
    if len(cross) == 0:
        return keep
    d = np.linalg.norm(pos[i] - pos[j], axis=1)
    overlap = radius[i] + radius[j] - d
    # strength order: larger overlap is stronger; ties broken by the shorter segment
    rank = np.empty(len(i), dtype=np.int64)
    rank[np.lexsort((d, -overlap))] = np.arange(len(i))[::-1]
    weaker = np.where(rank[cross[:, 0]] < rank[cross[:, 1]], cross[:, 0], cross[:, 1])
    stronger = np.where(weaker == cross[:, 0], cross[:, 1], cross[:, 0])
    for k in np.argsort(rank[weaker], kind="stable"):
        if keep[weaker[k]] and keep[stronger[k]]:
            keep[weaker[k]] = False
    return keep
