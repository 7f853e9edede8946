"""Contact polygons: faces of the planar contact network, their pores, and their lineage.

Definitions
-----------
Embedding
    The contact network is drawn with a straight segment between the centres of every pair of
    particles in contact.  Large overlaps (or odd packings) can make two segments cross; the
    drawing is made planar by leaving out, of every crossing pair, the contact with the smaller
    geometric overlap ``R_i + R_j - |x_i - x_j|`` (ties: the longer one; greedy, weakest first).
    Left-out contacts are counted (``crossings_dropped``) and still count everywhere else
    (coordination, forces, new contacts).
Faces
    The faces of that planar straight-line embedding, found by walking half-edges: around each
    particle its contacts are sorted by angle, and the half-edge that follows ``u -> v`` is
    ``v -> w`` with ``w`` the neighbour of ``v`` just clockwise of ``u``.  Every closed walk is a
    face.  Walks with positive signed (shoelace) area run counter-clockwise round a bounded face:
    these are the *closed contact polygons*.  Walks with zero or negative area are the outer
    boundary of a connected component (its *outer face*) and are never counted as pores.
Sides
    The number of half-edges of the face's boundary walk (the face degree of graph theory): a
    contact with the same face on both sides (a particle dangling into a pore) counts twice.
    ``/series/polygons[:, k]`` counts the closed polygons with ``k`` sides.
Pore (void) area
    For a face ``f`` with boundary walk of corners ``c`` (particle ``v_c``, interior angle
    ``theta_c``) and half-edges ``e``::

        pore(f) = A_polygon(f) - sum_c theta_c R_c^2 / 2 + sum_e lens(e) / 2

    the polygon area minus the disc sectors inside it, plus half the lens (the two-disc
    intersection) of each boundary contact, because the two sectors at its ends both cover the
    half of the lens on the face's side.  Triple overlaps are neglected.  A component nested in a
    face (or a particle with no contact, a *rattler*) also fills part of it: its outer-face value
    of the same formula (minus its footprint) is added to the face that contains it.  The result
    is clipped at 0.  ``/series/pore_area`` is the sum over the closed polygons.
Open polygons
    The pockets of a component's outer boundary.  The convex hull of each component (>= 3
    particles) is closed with *chords* between successive hull particles not in contact (a
    chord that would cross a contact is left out); the faces of contacts + chords that have a
    chord on their boundary are the open polygons (a ring missing one contact, a notch between
    two rows...).  Their sides count the chord(s); their pore area uses the same formula (no
    lens on a chord).  The outer face itself is never a polygon.
Lineage (tracking)
    Every closed polygon of the first analysed frame with at least 4 sides is followed: its
    boundary particles are moved with the particles, and a later face lies inside it when the
    area centroid of the face is inside that moved polygon (crossing-number test).  Reported per
    frame: how many closed faces and triangles lie inside (> 1 = it has split), their total pore
    area, and the first frame at which that pore area is at most ``close_fraction`` (1 %) of the
    polygon's initial pore area (it has *closed*).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull

# the planar embedding (defined here before; its public names are re-exported)
from .planarity import (
    _crossing_chords,
    find_crossings,  # noqa: F401  (re-exported)
    planarize,  # noqa: F401
    segment_pairs_cross,  # noqa: F401
)

TWO_PI = 2.0 * np.pi


# ----------------------------------------------------------------------------- geometry helpers


def lens_area(d: np.ndarray, r1: np.ndarray, r2: np.ndarray) -> np.ndarray:
    """Area of the intersection of two discs of radii ``r1``, ``r2`` with centres ``d`` apart.

    Zero when the discs are apart; the smaller disc when one lies inside the other.
    """
    d = np.asarray(d, dtype=float)
    r1 = np.broadcast_to(np.asarray(r1, dtype=float), d.shape)
    r2 = np.broadcast_to(np.asarray(r2, dtype=float), d.shape)
    out = np.zeros(d.shape)
    inside = d <= np.abs(r1 - r2)
    out[inside] = np.pi * np.minimum(r1, r2)[inside] ** 2
    part = (d < r1 + r2) & ~inside
    if np.any(part):
        dd, a, b = d[part], r1[part], r2[part]
        # sum of the two circular segments, r^2 (alpha - sin alpha cos alpha) with alpha the
        # half-angle: stable for tiny overlaps, where the usual form cancels catastrophically
        a1 = np.arccos(np.clip((dd * dd + a * a - b * b) / (2 * dd * a), -1.0, 1.0))
        a2 = np.arccos(np.clip((dd * dd + b * b - a * a) / (2 * dd * b), -1.0, 1.0))
        out[part] = a * a * (a1 - 0.5 * np.sin(2 * a1)) + b * b * (a2 - 0.5 * np.sin(2 * a2))
    return out


# ----------------------------------------------------------------------------- faces


@dataclass
class Faces:
    """Faces of a planar straight-line embedding, half-edges grouped by face in walk order.

    Attributes
    ----------
    he_origin, he_dest : numpy.ndarray
        (H,) particle indices of each half-edge, ``H = 2 E``; face ``f`` owns half-edges
        ``start[f]:start[f+1]`` in walk order.
    he_edge : numpy.ndarray
        (H,) index of the embedded edge (into the ``i, j`` given) each half-edge belongs to.
    he_face : numpy.ndarray
        (H,) face of each half-edge.
    he_angle : numpy.ndarray
        (H,) interior angle of the face at the corner where the half-edge *starts*.
    start : numpy.ndarray
        (F + 1,) offsets.
    sides : numpy.ndarray
        (F,) half-edges per face (face degree).
    area : numpy.ndarray
        (F,) signed shoelace area; > 0 for closed polygons.
    centroid : numpy.ndarray
        (F, 2) area centroid (vertex mean when the area is ~0).
    closed : numpy.ndarray
        (F,) bool, bounded faces (area > 0).
    component : numpy.ndarray
        (F,) connected component of the face (labels of :func:`components`).
    edge_faces : numpy.ndarray
        (E, 2) face on the left of ``i -> j`` and of ``j -> i``.
    """

    he_origin: np.ndarray
    he_dest: np.ndarray
    he_edge: np.ndarray
    he_face: np.ndarray
    he_angle: np.ndarray
    start: np.ndarray
    sides: np.ndarray
    area: np.ndarray
    centroid: np.ndarray
    closed: np.ndarray
    component: np.ndarray
    edge_faces: np.ndarray

    @property
    def n(self) -> int:
        """Number of faces (closed and outer)."""
        return len(self.sides)

    def vertices(self, f: int) -> np.ndarray:
        """Particle indices along the boundary walk of face ``f``."""
        return self.he_origin[self.start[f] : self.start[f + 1]]


def components(n: int, i: np.ndarray, j: np.ndarray) -> tuple[int, np.ndarray]:
    """Connected components of the graph with ``n`` nodes and edges ``(i, j)``."""
    g = coo_matrix((np.ones(len(i), dtype=np.int8), (i, j)), shape=(n, n))
    return connected_components(g, directed=False)


def _cycle_min_and_rank(nxt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For a permutation made of cycles: each element's cycle minimum and its walk position.

    Pointer doubling, O(H log H) vectorised: after ``k`` rounds ``label`` is the minimum over the
    next ``2**k`` elements; stop when nothing changes (then it is the cycle minimum).
    """
    h = len(nxt)
    label = np.arange(h)
    jump = nxt.copy()
    while True:
        new = np.minimum(label, label[jump])
        jump = jump[jump]
        if np.array_equal(new, label):
            break
        label = new
    # list ranking from the cycle head (its minimum): cut each cycle just before its head
    succ = nxt.copy()
    tail = np.flatnonzero(nxt == label)  # the element just before its cycle's head
    dist = np.ones(h, dtype=np.int64)
    succ[tail] = tail
    dist[tail] = 0
    while True:
        moved = succ != succ[succ]
        if not np.any(moved):
            break
        dist = dist + dist[succ] * moved
        succ = np.where(moved, succ[succ], succ)
    # `dist` = steps to the tail; the head has the largest
    return label, dist


def planar_faces(pos: np.ndarray, i: np.ndarray, j: np.ndarray) -> Faces:
    """Faces of the straight-line embedding with centres ``pos`` and (non-crossing) edges.

    Parameters
    ----------
    pos : numpy.ndarray
        (N, 2) centres.
    i, j : numpy.ndarray
        (E,) edge ends; the edges must not cross (see :func:`planarize`).

    Returns
    -------
    Faces
    """
    i = np.asarray(i, dtype=np.int64)
    j = np.asarray(j, dtype=np.int64)
    n_edges = len(i)
    h = 2 * n_edges
    origin = np.concatenate([i, j])
    dest = np.concatenate([j, i])
    twin = np.concatenate([np.arange(n_edges, h), np.arange(n_edges)])
    vec = pos[dest] - pos[origin]
    angle = np.arctan2(vec[:, 1], vec[:, 0])
    order = np.lexsort((angle, origin))  # around each particle, counter-clockwise
    rank = np.empty(h, dtype=np.int64)
    rank[order] = np.arange(h)
    first = np.searchsorted(origin[order], np.arange(len(pos)))
    deg = np.bincount(origin, minlength=len(pos))
    # next half-edge of the face on the left: at v, the neighbour just clockwise of u
    t = twin
    v = origin[t]
    local = rank[t] - first[v]
    nxt = order[first[v] + (local - 1) % np.maximum(deg[v], 1)]

    label, dist = _cycle_min_and_rank(nxt)
    heads, face_of = np.unique(label, return_inverse=True)
    walk = np.lexsort((-dist, face_of))  # by face, then from head along the walk
    he_face = face_of[walk]
    n_faces = len(heads)
    start = np.zeros(n_faces + 1, dtype=np.int64)
    np.cumsum(np.bincount(he_face, minlength=n_faces), out=start[1:])
    sides = np.diff(start)

    # interior angle at the corner where half-edge hh starts: arriving along prev = twin of ...
    # the corner at origin(nxt[e]) is between twin(e) (pointing back) and nxt[e]
    corner = np.empty(h)
    ang_t = angle[t]
    ang_n = angle[nxt]
    theta = np.mod(ang_t - ang_n, TWO_PI)
    theta[nxt == t] = TWO_PI  # dangling end: the whole disc is in the face
    corner[nxt] = theta  # the angle belongs to the corner where nxt[e] starts

    ref = pos.mean(axis=0) if len(pos) else np.zeros(2)
    p0 = pos[origin[walk]] - ref
    p1 = pos[dest[walk]] - ref
    cross = p0[:, 0] * p1[:, 1] - p0[:, 1] * p1[:, 0]
    area = 0.5 * np.bincount(he_face, weights=cross, minlength=n_faces)
    cx = np.bincount(he_face, weights=(p0[:, 0] + p1[:, 0]) * cross, minlength=n_faces)
    cy = np.bincount(he_face, weights=(p0[:, 1] + p1[:, 1]) * cross, minlength=n_faces)
    mx = np.bincount(he_face, weights=p0[:, 0], minlength=n_faces) / np.maximum(sides, 1)
    my = np.bincount(he_face, weights=p0[:, 1], minlength=n_faces) / np.maximum(sides, 1)
    scale = np.bincount(he_face, weights=np.abs(cross), minlength=n_faces)
    flat = np.abs(area) <= 1e-9 * np.maximum(scale, 1e-300)
    with np.errstate(divide="ignore", invalid="ignore"):
        centroid = (
            np.stack(
                [np.where(flat, mx, cx / (6 * area)), np.where(flat, my, cy / (6 * area))], axis=1
            )
            + ref
        )
    closed = (area > 0) & ~flat

    _, comp = components(len(pos), i, j)
    face_comp = comp[origin[walk][start[:-1]]] if n_faces else np.zeros(0, dtype=np.int64)
    edge_faces = np.empty((n_edges, 2), dtype=np.int64)
    face_by_he = np.empty(h, dtype=np.int64)
    face_by_he[walk] = he_face
    edge_faces[:, 0] = face_by_he[:n_edges]
    edge_faces[:, 1] = face_by_he[n_edges:]
    he_edge = np.concatenate([np.arange(n_edges), np.arange(n_edges)])
    return Faces(
        he_origin=origin[walk],
        he_dest=dest[walk],
        he_edge=he_edge[walk],
        he_face=he_face,
        he_angle=corner[walk],
        start=start,
        sides=sides,
        area=area,
        centroid=centroid,
        closed=closed,
        component=face_comp,
        edge_faces=edge_faces,
    )


# ----------------------------------------------------------------------------- point location


def points_in_polygons(
    points: np.ndarray, vx: np.ndarray, vy: np.ndarray, start: np.ndarray, chunk: int = 512
) -> tuple[np.ndarray, np.ndarray]:
    """All (point, polygon) pairs with the point inside the polygon (crossing-number rule).

    Parameters
    ----------
    points : numpy.ndarray
        (Q, 2) query points.
    vx, vy : numpy.ndarray
        Ragged vertex coordinates; polygon ``p`` is ``vx[start[p]:start[p+1]]`` (closed
        implicitly, last vertex back to the first).
    start : numpy.ndarray
        (P + 1,) offsets.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Query indices and polygon indices of the containing pairs.
    """
    n_poly = len(start) - 1
    if len(points) == 0 or n_poly == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    counts = np.diff(start)
    nonempty = counts > 0
    idx = np.flatnonzero(nonempty)
    xmin = np.full(n_poly, np.inf)
    xmax = np.full(n_poly, -np.inf)
    ymin = np.full(n_poly, np.inf)
    ymax = np.full(n_poly, -np.inf)
    s = start[idx]
    xmin[idx] = np.minimum.reduceat(vx, s)
    xmax[idx] = np.maximum.reduceat(vx, s)
    ymin[idx] = np.minimum.reduceat(vy, s)
    ymax[idx] = np.maximum.reduceat(vy, s)
    qs, ps = [], []
    for k in range(0, len(points), chunk):
        px = points[k : k + chunk, 0:1]
        py = points[k : k + chunk, 1:2]
        hit = (px >= xmin) & (px <= xmax) & (py >= ymin) & (py <= ymax)
        q, p = np.nonzero(hit)
        qs.append(q + k)
        ps.append(p)
    q = np.concatenate(qs)
    p = np.concatenate(ps)
    if len(q) == 0:
        return q, p
    # expand every candidate pair over its polygon's edges
    reps = counts[p]
    pair = np.repeat(np.arange(len(q)), reps)
    off = np.arange(reps.sum()) - np.repeat(np.cumsum(reps) - reps, reps)
    a = start[p][pair] + off
    b = start[p][pair] + (off + 1) % reps[pair]
    x = points[q[pair], 0]
    y = points[q[pair], 1]
    x1, y1, x2, y2 = vx[a], vy[a], vx[b], vy[b]
    straddle = (y1 > y) != (y2 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
    hits = straddle & (x < xc)
    inside = np.bincount(pair, weights=hits, minlength=len(q)) % 2 == 1
    return q[inside], p[inside]


# ----------------------------------------------------------------------------- pores


def face_pore_areas(faces: Faces, pos: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Signed pore value of every face by the formula of the module docstring (not clipped).

    For a closed polygon this is its void area; for an outer face it is minus the footprint of
    the component (discs and the polygons they enclose) outside its outer walk.
    """
    o, d = faces.he_origin, faces.he_dest
    sector = 0.5 * faces.he_angle * radius[o] ** 2
    dist = np.linalg.norm(pos[d] - pos[o], axis=1)
    half_lens = 0.5 * lens_area(dist, radius[o], radius[d])
    corr = np.bincount(faces.he_face, weights=half_lens - sector, minlength=faces.n)
    return faces.area + corr


def pore_areas(
    faces: Faces, pos: np.ndarray, radius: np.ndarray, degree: np.ndarray | None = None
) -> np.ndarray:
    """Void area of each face (0 for outer faces), nested components and rattlers removed.

    Parameters
    ----------
    faces : Faces
    pos, radius : numpy.ndarray
        Centres and radii of all particles.
    degree : numpy.ndarray, optional
        Contacts per particle in the embedding; particles with none are rattlers.

    Returns
    -------
    numpy.ndarray
        (F,) void area, >= 0, zero for outer faces.
    """
    value = face_pore_areas(faces, pos, radius)
    closed = np.flatnonzero(faces.closed)
    out = np.where(faces.closed, value, 0.0)
    if len(closed) == 0:
        return out
    # things that may sit inside a closed face: other components' outer faces and rattlers
    outer = np.flatnonzero(~faces.closed)
    q_pts = [pos[faces.he_origin[faces.start[outer]]]]
    q_val = [value[outer]]
    q_comp = [faces.component[outer]]
    if degree is not None:
        lone = np.flatnonzero(degree == 0)
        q_pts.append(pos[lone])
        q_val.append(-np.pi * radius[lone] ** 2)
        q_comp.append(np.full(len(lone), -1))
    pts = np.concatenate(q_pts)
    if len(pts) == 0:
        return out
    val = np.concatenate(q_val)
    comp = np.concatenate(q_comp)
    # polygons of the closed faces
    sel = faces.closed[faces.he_face]  # half-edges are grouped by face, in face order
    cstart = np.zeros(len(closed) + 1, dtype=np.int64)
    np.cumsum(faces.sides[closed], out=cstart[1:])
    vxy = pos[faces.he_origin[sel]]
    q, p = points_in_polygons(pts, vxy[:, 0], vxy[:, 1], cstart)
    other = faces.component[closed[p]] != comp[q]
    q, p = q[other], p[other]
    if len(q):
        # innermost containing face = the smallest one
        order = np.lexsort((faces.area[closed[p]], q))
        q, p = q[order], p[order]
        first = np.ones(len(q), dtype=bool)
        first[1:] = q[1:] != q[:-1]
        np.add.at(out, closed[p[first]], val[q[first]])
    return np.where(faces.closed, np.maximum(out, 0.0), 0.0)


# ----------------------------------------------------------------------------- open polygons


@dataclass
class OpenPolygons:
    """Open polygons of one frame (see module docstring).

    Attributes
    ----------
    vertices : list of numpy.ndarray
        Particle rows along each open polygon's walk (the hull chord closes it).
    sides : numpy.ndarray
        Sides (walk edges plus the chord(s)).
    area : numpy.ndarray
        Polygon area, m^2.
    pore_area : numpy.ndarray
        Void area by the pore formula (the chord carries no lens).
    n_chords : int
        Hull chords added.
    """

    vertices: list[np.ndarray]
    sides: np.ndarray
    area: np.ndarray
    pore_area: np.ndarray
    n_chords: int

    @property
    def n(self) -> int:
        """Number of open polygons."""
        return len(self.vertices)


def open_polygons(
    faces: Faces, pos: np.ndarray, radius: np.ndarray, i: np.ndarray, j: np.ndarray
) -> OpenPolygons:
    """Open polygons: faces closed only by chords of each component's convex hull.

    The convex hull of every component (of >= 3 particles) is drawn with *chords* between
    successive hull particles that are not in contact; a chord crossing a contact (another
    component in the pocket) is left out.  The faces of contacts + chords that have a chord on
    their boundary are the open polygons (the pockets of the boundary, e.g. a ring of particles
    missing one contact, or a notch between two rows).

    Parameters
    ----------
    faces : Faces
        Faces of the embedding of ``i, j``.
    pos, radius : numpy.ndarray
        Centres and radii.
    i, j : numpy.ndarray
        The embedded contacts.
    """
    empty = OpenPolygons([], np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0), 0)
    n_edges = len(i)
    have = set(zip(np.minimum(i, j).tolist(), np.maximum(i, j).tolist()))
    ci, cj = [], []
    for f in np.flatnonzero(~faces.closed):
        uniq = np.unique(faces.vertices(f))
        if len(uniq) < 3:
            continue
        try:
            hull = ConvexHull(pos[uniq])
        except Exception:  # noqa: BLE001 - collinear component: no pocket
            continue
        # particles exactly on a hull edge (collinear rows) are hull particles too: a chord
        # through them would not be a proper edge of the embedding
        xy = pos[uniq]
        span = float(np.ptp(xy, axis=0).max())
        on = np.abs(xy @ hull.equations[:, :2].T + hull.equations[:, 2]).min(axis=1)
        hv = np.flatnonzero(on <= 1e-9 * span)
        c = xy[hull.vertices].mean(axis=0)
        hv = uniq[hv[np.argsort(np.arctan2(xy[hv, 1] - c[1], xy[hv, 0] - c[0]))]]
        for a, b in zip(hv, np.roll(hv, -1)):
            if (min(a, b), max(a, b)) not in have:
                ci.append(a)
                cj.append(b)
    if not ci:
        return empty
    ci_, cj_ = np.array(ci, dtype=np.int64), np.array(cj, dtype=np.int64)
    good = ~_crossing_chords(pos, i, j, ci_, cj_)
    n_chords = int(good.sum())
    if n_chords == 0:
        return empty
    # a pocket is part of an outer face, so it is bounded by chords and edges of outer faces
    # only: the small embedding of those gives the same pocket faces (and corner angles)
    outer_edge = ~faces.closed[faces.edge_faces].all(axis=1)
    i, j = i[outer_edge], j[outer_edge]
    n_edges = len(i)
    ai = np.concatenate([i, ci_[good]])
    aj = np.concatenate([j, cj_[good]])
    f2 = planar_faces(pos, ai, aj)
    chord_he = f2.he_edge >= n_edges
    has_chord = np.bincount(f2.he_face, weights=chord_he, minlength=f2.n) > 0
    sel = np.flatnonzero(f2.closed & has_chord)
    value = face_pore_areas(f2, pos, radius)
    # the chord ends are not in contact: remove the lens term the formula adds for them
    o, d = f2.he_origin[chord_he], f2.he_dest[chord_he]
    dist = np.linalg.norm(pos[d] - pos[o], axis=1)
    value -= np.bincount(
        f2.he_face[chord_he], weights=0.5 * lens_area(dist, radius[o], radius[d]), minlength=f2.n
    )
    return OpenPolygons(
        vertices=[f2.vertices(f) for f in sel],
        sides=f2.sides[sel],
        area=f2.area[sel],
        pore_area=np.maximum(value[sel], 0.0),
        n_chords=n_chords,
    )
