"""Contacts of a layer of discs, and keys that name a contact: one finder, one encoding.

Every part of sinternet that needs the contacts of a set of positions (the packer, the stability
guard of the driver, the studies, the analysis) calls :func:`contact_pairs`; every part that
matches contacts between frames or runs names them with :func:`contact_keys`.

Conventions: overlap ``h = R_i + R_j - r`` (> 0 in contact), reduced radius
``R_p = 2 R_i R_j / (R_i + R_j)``.

Examples
--------
Three discs of radius 1 in a row, the first two overlapping by 0.1:

>>> import numpy as np
>>> from sinternet.geometry import contact_pairs, contact_keys
>>> x = np.array([[0.0, 0.0], [1.9, 0.0], [4.0, 0.0]])
>>> c = contact_pairs(x, np.ones(3))
>>> c.i.tolist(), c.j.tolist(), np.round(c.h, 12).tolist(), c.r_p.tolist()
([0], [1], [0.1], [1.0])
>>> len(contact_pairs(x, np.ones(3), gap=0.2))  # pairs closer than a gap of 0.2 as well
2
>>> contact_keys([2, 5], [1, 3], base=10).tolist()  # the order of the two ids does not matter
[12, 35]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree


@dataclass(frozen=True)
class Contacts:
    """Index pairs of discs closer than a gap, sorted by ``(i, j)``.

    Attributes
    ----------
    i, j : numpy.ndarray
        (M,) int64 indices into the positions, ``i < j``.
    h : numpy.ndarray
        (M,) overlaps ``R_i + R_j - r`` in the units of the positions (negative: a gap).
    r_p : numpy.ndarray
        (M,) reduced radii ``2 R_i R_j / (R_i + R_j)``.
    """

    i: np.ndarray
    j: np.ndarray
    h: np.ndarray
    r_p: np.ndarray

    def __len__(self) -> int:
        return len(self.i)

    @property
    def pairs(self) -> np.ndarray:
        """(M, 2) int64 index pairs."""
        return np.stack([self.i, self.j], axis=1)

    def degree(self, n: int) -> np.ndarray:
        """Number of contacts of each of ``n`` discs."""
        return np.bincount(np.concatenate([self.i, self.j]), minlength=n)


def contact_pairs(positions: np.ndarray, radii: np.ndarray, gap: float = 0.0) -> Contacts:
    """The pairs with ``h > -gap``: in contact (``gap = 0``), or closer than a gap.

    Parameters
    ----------
    positions : numpy.ndarray
        (N, 2) or (N, 3) positions; only the first two columns are used (the layer is planar).
    radii : numpy.ndarray
        (N,) radii.
    gap : float
        Also report pairs whose surfaces are less than ``gap`` apart (``h > -gap``).

    Returns
    -------
    Contacts
        Sorted by ``(i, j)``. Cost O(N log N) for a layer (a k-d tree and the pairs within the
        largest contact distance).
    """
    x = np.ascontiguousarray(np.asarray(positions, dtype=float)[:, :2])
    radii = np.asarray(radii, dtype=float)
    if gap < 0:
        raise ValueError(f"gap must be >= 0, not {gap}")
    if len(x) < 2:
        empty = np.zeros(0)
        return Contacts(empty.astype(np.int64), empty.astype(np.int64), empty, empty)
    cutoff = 2.0 * float(radii.max()) + gap
    pairs = cKDTree(x).query_pairs(cutoff, output_type="ndarray")
    pairs = pairs.astype(np.int64).reshape(-1, 2)
    i, j = pairs[:, 0], pairs[:, 1]
    h = radii[i] + radii[j] - np.linalg.norm(x[i] - x[j], axis=1)
    keep = h > -gap
    i, j, h = i[keep], j[keep], h[keep]
    order = np.lexsort((j, i))
    i, j, h = i[order], j[order], h[order]
    r_p = 2.0 * radii[i] * radii[j] / (radii[i] + radii[j])
    return Contacts(i, j, h, r_p)


def contact_keys(id1, id2, base: int) -> np.ndarray:
    """One int64 per unordered pair of ids: ``min(id1, id2) * base + max(id1, id2)``.

    ``base`` must exceed every id (e.g. the largest id + 1), so that different pairs get
    different keys.
    """
    a = np.asarray(id1, dtype=np.int64)
    b = np.asarray(id2, dtype=np.int64)
    return np.minimum(a, b) * np.int64(base) + np.maximum(a, b)


def key_base(*ids) -> int:
    """The smallest valid ``base`` of :func:`contact_keys` for the given id arrays."""
    top = max((int(np.max(a)) for a in ids if np.size(a)), default=0)
    return top + 1
