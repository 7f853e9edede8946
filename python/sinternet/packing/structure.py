"""Structure of a packing: bond-orientational order, fabric tensor, radial distribution.

These figures say how random a packing is, independently of how it was made (issue #13):

* **Bond-orientational order** ``psi6_k = mean over the neighbours j of exp(6 i theta_kj)``,
  the neighbours of disc k being the discs whose centres are closer than
  ``shell (R_k + R_j)`` (``shell`` = 1.05 by default).  A disc is *crystalline* when it has at
  least 5 such neighbours and ``|psi6_k| > 0.9`` (a locally triangular crystal).  The
  triangular lattice has every interior disc crystalline; a random layer of discs has few.
* **Fabric tensor** of the contacts ``F = < n n^T >`` (n the unit vector along a contact);
  its anisotropy ``(lambda_1 - lambda_2) / (lambda_1 + lambda_2)`` is 0 for an isotropic
  network.
* **Radial distribution** g(r) of the centres, for a layer in a circle, normalised by the
  pair count of an ideal gas of the same density (edge effects are not corrected: g -> ~1 at
  distances well below the layer size).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from ..geometry import contact_pairs

#: Neighbour shell of the bond-orientational order, in units of R_i + R_j.
ORDER_SHELL = 1.05
#: |psi6| above which a disc with at least ORDER_MIN_NEIGHBOURS neighbours is crystalline.
ORDER_PSI6 = 0.9
ORDER_MIN_NEIGHBOURS = 5


def _shell_pairs(positions: np.ndarray, radii: np.ndarray, shell: float) -> np.ndarray:
    """Pairs (i < j) whose centres are closer than ``shell (R_i + R_j)``."""
    near = contact_pairs(positions, radii, gap=2.0 * (shell - 1.0) * float(radii.max()))
    d = radii[near.i] + radii[near.j] - near.h
    return near.pairs[d < shell * (radii[near.i] + radii[near.j])]


def bond_order(
    positions: np.ndarray, radii: np.ndarray, shell: float = ORDER_SHELL
) -> dict[str, Any]:
    """Bond-orientational order psi6 of each disc and the crystalline fraction.

    Parameters
    ----------
    positions : numpy.ndarray
        Centres (N, 2).
    radii : numpy.ndarray
        Radii (N,).
    shell : float
        Neighbours are closer than ``shell (R_i + R_j)``.

    Returns
    -------
    dict
        ``crystalline_fraction`` (>= 5 neighbours and |psi6| > 0.9),
        ``six_neighbour_fraction`` (exactly 6 neighbours), ``crystalline_six_fraction``
        (crystalline with exactly 6), ``mean_abs_psi6`` (over discs with >= 2 neighbours),
        ``global_psi6`` (|mean psi6| over those discs), ``neighbour_histogram`` and ``shell``.
    """
    positions = np.asarray(positions, np.float64).reshape(-1, 2)
    n = len(positions)
    pairs = _shell_pairs(positions, np.asarray(radii, np.float64), shell)
    i, j = pairs[:, 0], pairs[:, 1]
    d = positions[j] - positions[i]
    # exp(6 i theta) is the same seen from i or from j (theta + pi)
    w = np.exp(6j * np.arctan2(d[:, 1], d[:, 0]))
    count = np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
    total = (
        np.bincount(i, w.real, n)
        + np.bincount(j, w.real, n)
        + 1j * (np.bincount(i, w.imag, n) + np.bincount(j, w.imag, n))
    )
    psi = np.where(count > 0, total / np.maximum(count, 1), 0.0)
    crystalline = (count >= ORDER_MIN_NEIGHBOURS) & (np.abs(psi) > ORDER_PSI6)
    some = count >= 2
    return {
        "shell": shell,
        "crystalline_fraction": float(np.mean(crystalline)) if n else 0.0,
        "six_neighbour_fraction": float(np.mean(count == 6)) if n else 0.0,
        "crystalline_six_fraction": float(np.mean(crystalline & (count == 6))) if n else 0.0,
        "mean_abs_psi6": float(np.mean(np.abs(psi[some]))) if some.any() else 0.0,
        "global_psi6": float(np.abs(np.mean(psi[some]))) if some.any() else 0.0,
        "neighbour_histogram": np.bincount(count).tolist() if n else [],
    }


def fabric_anisotropy(positions: np.ndarray, pairs: np.ndarray) -> float:
    """Anisotropy ``(l1 - l2) / (l1 + l2)`` of the fabric tensor of the contacts ``pairs``."""
    pairs = np.asarray(pairs, np.int64).reshape(-1, 2)
    if not len(pairs):
        return math.nan
    d = positions[pairs[:, 1]] - positions[pairs[:, 0]]
    u = d / np.linalg.norm(d, axis=1)[:, None]
    fabric = u.T @ u / len(u)
    l1, l2 = np.linalg.eigvalsh(fabric)[::-1]
    return float((l1 - l2) / (l1 + l2))


def radial_distribution(
    positions: np.ndarray, r_max: float, bins: int, region_radius: float
) -> tuple[np.ndarray, np.ndarray]:
    """g(r) of the centres up to ``r_max`` in ``bins`` bins, for centres in a circle.

    Normalised by ``N (N - 1) / 2 x 2 pi r dr / (pi region_radius^2)``, the pair count of an
    ideal gas of the same density without edge correction.  Returns (bin centres, g).
    """
    positions = np.asarray(positions, np.float64).reshape(-1, 2)
    n = len(positions)
    edges = np.linspace(0.0, r_max, bins + 1)
    tree = cKDTree(positions)
    pairs = tree.query_pairs(r_max, output_type="ndarray")
    d = np.linalg.norm(positions[pairs[:, 1]] - positions[pairs[:, 0]], axis=1)
    hist = np.histogram(d, edges)[0].astype(float)
    ideal = (
        0.5 * n * (n - 1) * np.pi * (edges[1:] ** 2 - edges[:-1] ** 2) / (np.pi * region_radius**2)
    )
    return 0.5 * (edges[1:] + edges[:-1]), hist / ideal
