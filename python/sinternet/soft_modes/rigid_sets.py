"""Sets of discs that the contacts make rigid, certified by rules that cannot be wrong.

Every neck of Eq. (1) resists the relative normal rate and the slip at the neck, rotations
included, with the lever arms ``l_i + l_j = r``: to the viscous matrix C a neck is a pin that
joins two rigid bodies (the discs) at one point of the neck plane. The mechanisms of the layer
(the null space of C) are the motions of this body-pin framework that no pin resists. A set of
discs is *rigid* when its own pins leave it only the three rigid motions of the plane; then
every mechanism moves the set rigidly.

:func:`rigid_sets` grows such sets by rules, each sound for any geometry:

1. three discs that touch pairwise are rigid (their pins lie inside the three sides of the
   triangle of centres, so they cannot be collinear);
2. two rigid sets that share a disc are one rigid set (a disc is a rigid body);
3. two rigid sets (or a disc and a set) joined by two or more pins are one rigid set;
4. three rigid sets joined pairwise by one pin each are one rigid set, unless the three pins
   are collinear.

The rules are sufficient, not necessary: a set that is rigid only through a longer circuit of
pins stays split (the exact answer needs a pebble game). That errs on the safe side for the
use in :mod:`sinternet_studies.coarse_space`, which needs every set it uses to be rigid.

Examples
--------
Three touching discs and a fourth hanging on one neck: the triangle is rigid, the hanging disc
(which can roll on its neck) is not part of it.

>>> import numpy as np
>>> i, j = np.array([0, 0, 1, 2]), np.array([1, 2, 2, 3])
>>> pins = np.array([[0.5, 0.0], [0.25, 0.43], [0.75, 0.43], [1.0, 1.2]])
>>> rigid_sets(4, i, j, pins).tolist()
[0, 0, 0, 1]
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

#: three pins closer to a line than this fraction of their spread count as collinear (rule 4)
COLLINEAR = 1e-6


def _triangle_sets(n: int, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Rules 1 and 2: the components of the contacts that lie on a triangle of contacts."""
    a = sp.csr_matrix((np.ones(len(i)), (i, j)), shape=(n, n))
    a = ((a + a.T) > 0).astype(np.int64)
    common = a.multiply(a @ a).tocoo()  # contact (u, v): the number of common neighbours
    on_triangle = common.data > 0
    t = sp.csr_matrix(
        (np.ones(on_triangle.sum()), (common.row[on_triangle], common.col[on_triangle])),
        shape=(n, n),
    )
    return connected_components(t, directed=False)[1]


def _collinear(p: np.ndarray, q: np.ndarray, w: np.ndarray, share: float) -> bool:
    spread = max(np.sum((q - p) ** 2), np.sum((w - p) ** 2), np.sum((w - q) ** 2))
    cross = abs((q[0] - p[0]) * (w[1] - p[1]) - (q[1] - p[1]) * (w[0] - p[0]))
    return cross <= share * spread


def _merges(lab: np.ndarray, i: np.ndarray, j: np.ndarray, pins: np.ndarray, share: float) -> list:
    """Rules 3 and 4 on the sets ``lab``: the pairs of labels to merge."""
    a, b = lab[i], lab[j]
    cross = np.flatnonzero(a != b)
    lo, hi = np.minimum(a, b)[cross], np.maximum(a, b)[cross]
    keys, first, counts = np.unique(
        np.stack([lo, hi], axis=1), axis=0, return_index=True, return_counts=True
    )
    pairs = [tuple(k) for k in keys[counts >= 2]]  # rule 3
    single = {tuple(k): cross[f] for k, f, c in zip(keys, first, counts) if c == 1}
    neighbours: dict[int, set] = {}
    for p, q in single:
        neighbours.setdefault(p, set()).add(q)
        neighbours.setdefault(q, set()).add(p)
    for (p, q), pin_pq in single.items():  # rule 4
        for w in neighbours[p] & neighbours[q]:
            pin_pw = single[(min(p, w), max(p, w))]
            pin_qw = single[(min(q, w), max(q, w))]
            if not _collinear(pins[pin_pq], pins[pin_pw], pins[pin_qw], share):
                pairs += [(p, q), (p, w)]
    return pairs


def rigid_sets(
    n: int, i: np.ndarray, j: np.ndarray, pins: np.ndarray, collinear: float = COLLINEAR
) -> np.ndarray:
    """Label the discs by the rigid set that holds them (rules 1-4 of the module).

    Parameters
    ----------
    n : int
        The number of discs.
    i, j : ndarray of int
        The two discs of every neck.
    pins : ndarray, shape (len(i), 2)
        Where each neck's pin is: the centre of its neck plane.
    collinear : float
        Rule 4 takes three pins as collinear when twice the area of their triangle is at most
        this share of the square of their spread. A body triangle whose pins are nearly
        collinear is rigid, but soft (its stiffness falls as the square of that share): a
        larger value keeps such triangles out of the rigid sets (see
        :data:`sinternet.soft_modes.check.STIFF_TRIANGLES`).

    Returns
    -------
    ndarray of int, shape (n,)
        Labels 0, 1, ...; discs that no rule joins to another disc get a label of their own.
    """
    i, j = np.asarray(i, dtype=np.int64), np.asarray(j, dtype=np.int64)
    lab = _triangle_sets(n, i, j)
    while True:
        pairs = _merges(lab, i, j, np.asarray(pins, dtype=float), collinear)
        if not pairs:
            return lab
        p, q = np.array(pairs).T
        m = lab.max() + 1
        g = sp.csr_matrix((np.ones(len(p)), (p, q)), shape=(m, m))
        lab = connected_components(g, directed=False)[1][lab]
