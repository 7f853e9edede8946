"""Tracking of the contact polygons of a first frame through later frames (Fig. 3).

The closed polygons (>= ``min_sides`` sides) of the first analysed frame are followed by the
faces whose centroids lie inside them (:func:`sinternet.network.polygons.points_in_polygons`).
"""

from __future__ import annotations

import numpy as np

from sinternet.network.polygons import Faces, points_in_polygons


class PolygonTracker:
    """Follow the closed polygons (>= ``min_sides`` sides) of a first frame through later frames.

    Parameters
    ----------
    faces : Faces
        Faces of the first frame.
    ids : numpy.ndarray
        Atom ids of the particle rows of the first frame.
    pore : numpy.ndarray
        Pore area of each face of the first frame.
    min_sides : int
        Smallest polygon followed (4).
    close_fraction : float
        A polygon has *closed* when the pore area inside it is at most this fraction of its
        initial pore area.  ``closed_frame`` is the first frame of the final closed stretch: a
        polygon that reopens (a neck breaks, a face merges) is not counted as closed.
    merged : numpy.ndarray
        Per frame, polygons with no closed face inside (the region became part of a larger face,
        e.g. the outer face, because a contact in its boundary broke): their pore area inside is
        unknown (NaN), never taken for closed.
    """

    def __init__(
        self,
        faces: Faces,
        ids: np.ndarray,
        pore: np.ndarray,
        min_sides: int = 4,
        close_fraction: float = 0.01,
    ) -> None:
        sel = np.flatnonzero(faces.closed & (faces.sides >= min_sides))
        self.face_index = sel
        self.sides = faces.sides[sel]
        self.start = np.zeros(len(sel) + 1, dtype=np.int64)
        np.cumsum(self.sides, out=self.start[1:])
        self.vertex_ids = (
            np.concatenate([ids[faces.vertices(f)] for f in sel])
            if len(sel)
            else np.zeros(0, dtype=np.int64)
        )
        self.initial_pore = pore[sel]
        self.close_fraction = close_fraction
        self.closed_frame = np.full(len(sel), -1, dtype=np.int64)
        self.frame = -1

    @property
    def n(self) -> int:
        """Number of polygons followed."""
        return len(self.face_index)

    def update(
        self, ids: np.ndarray, pos: np.ndarray, faces: Faces, pore: np.ndarray
    ) -> dict[str, np.ndarray]:
        """Locate the closed faces of a new frame in the moved initial polygons.

        Returns
        -------
        dict
            Per followed polygon: ``n_inside`` (closed faces inside), ``n_triangles``,
            ``max_sides`` (largest face inside), ``pore_area`` (their total pore area),
            ``area`` (area of the moved polygon).
        """
        self.frame += 1
        n = self.n
        out = {
            "n_inside": np.zeros(n, dtype=np.int64),
            "n_triangles": np.zeros(n, dtype=np.int64),
            "max_sides": np.zeros(n, dtype=np.int64),
            "pore_area": np.zeros(n),
            "area": np.zeros(n),
        }
        if n == 0:
            return out
        row = np.searchsorted(ids, self.vertex_ids)
        row = np.clip(row, 0, len(ids) - 1)
        vxy = pos[row]
        x, y = vxy[:, 0], vxy[:, 1]
        cross = x * np.roll(y, -1) - np.roll(x, -1) * y
        # the roll wraps across polygons: fix each polygon's last term
        last = self.start[1:] - 1
        cross[last] = x[last] * y[self.start[:-1]] - x[self.start[:-1]] * y[last]
        out["area"] = 0.5 * np.add.reduceat(cross, self.start[:-1])
        closed = np.flatnonzero(faces.closed)
        q, p = points_in_polygons(faces.centroid[closed], x, y, self.start)
        f = closed[q]
        out["n_inside"] = np.bincount(p, minlength=n)
        out["n_triangles"] = np.bincount(p, weights=faces.sides[f] == 3, minlength=n).astype(
            np.int64
        )
        np.maximum.at(out["max_sides"], p, faces.sides[f])
        out["pore_area"] = np.bincount(p, weights=pore[f], minlength=n).astype(float)
        # no closed face inside: the polygon is covered by a larger face, its pore is unknown
        merged = out["n_inside"] == 0
        out["pore_area"][merged] = np.nan
        shut = ~merged & (out["pore_area"] <= self.close_fraction * self.initial_pore)
        self.closed_frame[shut & (self.closed_frame < 0)] = self.frame
        self.closed_frame[~shut] = -1  # reopened or merged: not closed (yet)
        return out
