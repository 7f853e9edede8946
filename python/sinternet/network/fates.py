"""Fates of the contact polygons of a first frame (the paper's Fig. 3 claim).

Definitions
-----------
Tracked polygon
    Every closed contact polygon of >= 4 sides of the first analysed frame
    (:class:`sinternet.network.tracking.PolygonTracker`), followed to the last frame by the
    faces whose centroids lie inside its moved boundary.
Fate (at the last frame)
    * :data:`KEEPS_PORE` - a face of >= 4 sides remains inside it (``max_sides >= 4``) and
      the pore inside it has not closed geometrically;
    * :data:`ANNIHILATED` - new contacts cut it into triangles only (faces inside, none with
      >= 4 sides), or the pore inside collapsed (at most ``close_fraction`` of its initial
      pore area);
    * :data:`MERGED` - no closed face lies inside any more: a contact of its boundary broke
      and the region joined a larger face.  Its fate is undetermined and it is left out of the
      comparison.

Under Coble growth a pore cannot close geometrically within the paper's 5e6 s (h ~ 0.04 R),
so "small polygons disappear" is read as the topological fate: cut into triangles.

The claim "pores form in large polygons, small ones disappear" is tested by a one-sided
Mann-Whitney U test (:func:`scipy.stats.mannwhitneyu`) of the initial pore area of the
polygons that keep a pore against those annihilated (alternative: the first are larger).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

#: A face of >= 4 sides remains inside the polygon.
KEEPS_PORE = "keeps a pore"
#: Cut into triangles by new contacts, or its pore collapsed.
ANNIHILATED = "annihilated"
#: Merged into a larger face (a boundary contact broke): fate undetermined.
MERGED = "merged"


def pore_fates(
    n_inside: np.ndarray,
    max_sides: np.ndarray,
    pore_area: np.ndarray,
    initial_pore: np.ndarray,
    close_fraction: float = 0.01,
) -> np.ndarray:
    """The fate of each tracked polygon at the last frame.

    Parameters
    ----------
    n_inside : numpy.ndarray
        Closed faces inside each polygon at the last frame.
    max_sides : numpy.ndarray
        Sides of the largest face inside it.
    pore_area : numpy.ndarray
        Total pore area inside it (NaN when merged).
    initial_pore : numpy.ndarray
        Its pore area in the first frame.
    close_fraction : float
        A pore at most this fraction of its initial area has collapsed.

    Returns
    -------
    numpy.ndarray of str
        :data:`KEEPS_PORE`, :data:`ANNIHILATED` or :data:`MERGED` per polygon.
    """
    n_inside = np.asarray(n_inside, dtype=np.int64)
    max_sides = np.asarray(max_sides, dtype=np.int64)
    pore_area = np.asarray(pore_area, dtype=float)
    initial_pore = np.asarray(initial_pore, dtype=float)
    out = np.full(len(n_inside), KEEPS_PORE, dtype=object)
    with np.errstate(invalid="ignore"):
        collapsed = pore_area <= close_fraction * initial_pore
    out[(max_sides < 4) | collapsed] = ANNIHILATED
    out[n_inside == 0] = MERGED
    return out.astype(str)


def fate_rank_test(initial_area: np.ndarray, fates: np.ndarray) -> dict[str, Any]:
    """Mann-Whitney U test: do the polygons that keep a pore start larger than the annihilated?

    Parameters
    ----------
    initial_area : numpy.ndarray
        Initial pore area of each tracked polygon (any unit).
    fates : numpy.ndarray of str
        Output of :func:`pore_fates`.

    Returns
    -------
    dict
        ``n_pore``, ``n_annihilated``, ``n_merged``, ``median_pore``, ``median_annihilated``,
        ``U`` (the statistic of the pore group) and ``p`` (one-sided, alternative: the pore
        group is larger); ``U`` and ``p`` are NaN when either group is empty.
    """
    from scipy.stats import mannwhitneyu

    a = np.asarray(initial_area, dtype=float)
    f = np.asarray(fates)
    keep, gone = a[f == KEEPS_PORE], a[f == ANNIHILATED]
    res: dict[str, Any] = {
        "n_pore": int(len(keep)),
        "n_annihilated": int(len(gone)),
        "n_merged": int(np.sum(f == MERGED)),
        "median_pore": float(np.median(keep)) if len(keep) else math.nan,
        "median_annihilated": float(np.median(gone)) if len(gone) else math.nan,
        "U": math.nan,
        "p": math.nan,
    }
    if len(keep) and len(gone):
        t = mannwhitneyu(keep, gone, alternative="greater")
        res["U"], res["p"] = float(t.statistic), float(t.pvalue)
    return res
