"""Faces, pores, open polygons and lineage on hand-built configurations with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from dumpfactory import square_patch, touching_pairs, triangular_patch

from sinternet.network.polygons import (
    find_crossings,
    lens_area,
    open_polygons,
    planar_faces,
    planarize,
    pore_areas,
)
from sinternet.network.tracking import PolygonTracker

R = 1.0e-4  # m: realistic size, so tolerances are tested at the scale of the runs


def analyse(pos, pairs, radius=R):
    pos = np.asarray(pos, dtype=float)
    radius = np.broadcast_to(np.asarray(radius, dtype=float), (len(pos),)).copy()
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    i, j = pairs[:, 0], pairs[:, 1]
    keep = planarize(pos, radius, i, j)
    faces = planar_faces(pos, i[keep], j[keep])
    deg = np.bincount(np.concatenate([i[keep], j[keep]]), minlength=len(pos))
    pore = pore_areas(faces, pos, radius, deg)
    return faces, pore, keep, radius


def hexagon(side=2 * R, centre=False):
    t = np.arange(6) * np.pi / 3
    pos = side * np.stack([np.cos(t), np.sin(t)], axis=1)
    if centre:
        pos = np.vstack([pos, [0.0, 0.0]])
    ring = [(k, (k + 1) % 6) for k in range(6)]
    return pos, ring


def grid_void(poly, discs, radius, n=1500):
    """Void area inside a convex polygon by counting grid points (independent of the formula)."""
    poly = np.asarray(poly)
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    xs = np.linspace(lo[0], hi[0], n)
    ys = np.linspace(lo[1], hi[1], n)
    X, Y = np.meshgrid(xs, ys)
    inside = np.ones(X.shape, dtype=bool)
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):  # convex, counter-clockwise
        inside &= (b[0] - a[0]) * (Y - a[1]) - (b[1] - a[1]) * (X - a[0]) >= 0
    for c in discs:
        inside &= (X - c[0]) ** 2 + (Y - c[1]) ** 2 > radius**2
    cell = (xs[1] - xs[0]) * (ys[1] - ys[0])
    return inside.sum() * cell


def test_triangular_patch_only_triangles():
    pos = triangular_patch(5, 4, R)
    faces, pore, keep, _ = analyse(pos, touching_pairs(pos, R, 1e-12))
    assert keep.all()
    closed = faces.sides[faces.closed]
    # 3 strips between 4 rows of 5, each a zigzag of 8 triangles
    assert len(closed) == 24 and np.all(closed == 3)
    assert np.sum(~faces.closed) == 1  # one outer face, never a pore
    each = (math.sqrt(3) - math.pi / 2) * R**2  # touching discs on an equilateral triangle
    np.testing.assert_allclose(pore[faces.closed], each, rtol=1e-9)
    assert np.all(pore[~faces.closed] == 0)


def test_square_patch_only_squares_and_pore():
    pos = square_patch(4, 4, R)
    faces, pore, _, _ = analyse(pos, touching_pairs(pos, R, 1e-12))
    assert np.all(faces.sides[faces.closed] == 4) and faces.closed.sum() == 9
    np.testing.assert_allclose(pore[faces.closed], (4 - math.pi) * R**2, rtol=1e-9)
    np.testing.assert_allclose(faces.area[faces.closed], 4 * R**2, rtol=1e-9)
    # open polygons: a convex patch has none
    assert open_polygons(faces, pos, np.full(len(pos), R), *touching_pairs(pos, R, 1e-12).T).n == 0


def test_square_pore_against_grid_count():
    pos = square_patch(2, 2, R)
    faces, pore, _, _ = analyse(pos, [(0, 1), (1, 3), (3, 2), (2, 0)])
    (f,) = np.flatnonzero(faces.closed)
    poly = pos[[0, 1, 3, 2]]
    assert pore[f] == pytest.approx(grid_void(poly, pos, R), rel=2e-3)
    assert pore[f] == pytest.approx((4 - math.pi) * R**2, rel=1e-12)


def test_overlapping_triangle_pore_against_grid_count():
    d = 1.8 * R  # strong overlap (lens halves matter) but no point is in all three discs
    pos = np.array([[0, 0], [d, 0], [d / 2, d * math.sqrt(3) / 2]])
    faces, pore, _, _ = analyse(pos, [(0, 1), (1, 2), (2, 0)])
    (f,) = np.flatnonzero(faces.closed)
    expect = grid_void(pos, pos, R, n=2500)
    assert pore[f] == pytest.approx(expect, rel=5e-3)
    # and the closed form: triangle - 3 sixth-discs + 3 half lenses
    lens = 2 * R**2 * math.acos(d / (2 * R)) - d / 2 * math.sqrt(4 * R**2 - d**2)
    closed_form = math.sqrt(3) / 4 * d**2 - math.pi * R**2 / 2 + 1.5 * lens
    assert pore[f] == pytest.approx(closed_form, rel=1e-9)


def test_lens_area_limits():
    assert lens_area(np.array([3.0]), 1.0, 1.0)[0] == 0.0
    assert lens_area(np.array([0.1]), 1.0, 0.5)[0] == pytest.approx(math.pi * 0.25)
    # d = R: grid count of the intersection of two unit discs
    xs = np.linspace(-1, 2, 3001)
    X, Y = np.meshgrid(xs, np.linspace(-1.5, 1.5, 3001))
    both = (X**2 + Y**2 < 1) & ((X - 1) ** 2 + Y**2 < 1)
    assert lens_area(np.array([1.0]), 1.0, 1.0)[0] == pytest.approx(
        both.sum() * (xs[1] - xs[0]) ** 2, rel=2e-3
    )


def test_hexagon_pore_and_rattler():
    pos, ring = hexagon()
    faces, pore, _, _ = analyse(pos, ring)
    assert faces.sides[faces.closed].tolist() == [6]
    hexa = 6 * math.sqrt(3) * R**2 - 2 * math.pi * R**2  # area - 6 sectors of 120 degrees
    assert pore[faces.closed][0] == pytest.approx(hexa, rel=1e-9)
    # a particle without contact in the middle fills pi R^2 of it
    pos7, _ = hexagon(centre=True)
    faces, pore, _, _ = analyse(pos7, ring)
    assert pore[faces.closed][0] == pytest.approx(hexa - math.pi * R**2, rel=1e-9)


def test_nested_component_is_removed_from_pore():
    # a big square ring of 12 touching discs with a touching pair floating inside
    side = 4
    pts = (
        [(x, 0) for x in range(side)]
        + [(side, y) for y in range(side)]
        + [(side - x, side) for x in range(side)]
        + [(0, side - y) for y in range(side)]
    )
    pos = 2 * R * np.array(pts, dtype=float)
    ring = [(k, (k + 1) % len(pos)) for k in range(len(pos))]
    faces, pore0, _, _ = analyse(pos, ring)
    inner = np.array([[3.0 * R, 4.0 * R], [5.0 * R, 4.0 * R]])
    pos2 = np.vstack([pos, inner])
    faces2, pore2, _, _ = analyse(pos2, ring + [(16, 17)])
    big = np.flatnonzero(faces2.closed)
    assert len(big) == 1
    assert pore0[faces.closed][0] - pore2[big][0] == pytest.approx(2 * math.pi * R**2, rel=1e-9)


def test_dangling_particle_inside_face():
    pos, ring = hexagon()
    # a particle hanging from vertex 0 into the hexagon (counts twice in the face degree)
    pos = np.vstack([pos, [0.0, 0.0]])
    faces, pore, _, _ = analyse(pos, ring + [(0, 6)])
    assert faces.sides[faces.closed].tolist() == [8]
    hexa = 6 * math.sqrt(3) * R**2 - 2 * math.pi * R**2
    assert pore[faces.closed][0] == pytest.approx(hexa - math.pi * R**2, rel=1e-9)


def test_crossing_edges_dropped_weaker():
    # rhombus with both diagonals in contact: they cross; the longer (less overlap) goes
    pos = np.array([[0, 0], [1.3 * R, 0], [0, 1.2 * R], [1.3 * R, 1.2 * R]])
    pairs = [(0, 1), (1, 3), (3, 2), (2, 0), (0, 3), (1, 2)]
    i, j = np.array(pairs).T
    assert find_crossings(pos, i, j).tolist() == [[4, 5]]
    pos[3] += [0.05 * R, 0.05 * R]  # now 0-3 is the longer diagonal
    faces, _, keep, _ = analyse(pos, pairs)
    assert keep.tolist() == [True, True, True, True, False, True]
    assert sorted(faces.sides[faces.closed].tolist()) == [3, 3]


def test_open_polygon_ring_missing_a_contact():
    pos, ring = hexagon()
    ring = ring[:-1]  # 5-0 is not in contact: an open hexagon
    faces, pore, keep, radius = analyse(pos, ring)
    assert faces.closed.sum() == 0 and pore.sum() == 0
    i, j = np.array(ring).T
    op = open_polygons(faces, pos, radius, i, j)
    assert op.n == 1 and op.sides.tolist() == [6]
    hexa = 6 * math.sqrt(3) * R**2 - 2 * math.pi * R**2
    assert op.pore_area[0] == pytest.approx(hexa, rel=1e-9)


def test_open_polygon_notch_of_triangular_patch():
    pos = triangular_patch(5, 4, R)
    pairs = touching_pairs(pos, R, 1e-12)
    faces, _, _, radius = analyse(pos, pairs)
    op = open_polygons(faces, pos, radius, *pairs.T)
    assert sorted(op.sides.tolist()) == [3, 3]  # the two notches of the offset rows


def square(s):
    """Centres of four discs on a square of side s (ids 1..4 in order around it)."""
    return np.array([[0, 0], [s, 0], [s, s], [0, s]], dtype=float)


def test_tracking_split_and_close():
    # frame 0: a square of 4 touching discs; then it shrinks until the pore closes
    ids = np.arange(1, 5)
    ring = [(0, 1), (1, 2), (2, 3), (3, 0)]
    faces, pore, _, _ = analyse(square(2 * R), ring)
    tr = PolygonTracker(faces, ids, pore)
    assert tr.n == 1 and tr.sides.tolist() == [4]
    for k, s in enumerate([2 * R, 1.7 * R, math.sqrt(2) * R * 1.00001]):
        f, p, _, _ = analyse(square(s), ring)
        out = tr.update(ids, square(s), f, p)
        assert out["n_inside"].tolist() == [1]
        if k == 0:
            assert out["pore_area"][0] == pytest.approx((4 - math.pi) * R**2)
    assert out["pore_area"][0] < 1e-3 * tr.initial_pore[0]
    assert tr.closed_frame.tolist() == [2]


def test_tracking_broken_neck_is_merged_not_closed():
    """A polygon whose boundary contact breaks has no face inside: pore unknown, not closed;
    a polygon that closes and reopens is not counted as closed."""
    ids = np.arange(1, 5)
    ring = [(0, 1), (1, 2), (2, 3), (3, 0)]
    faces, pore, _, _ = analyse(square(2 * R), ring)
    tr = PolygonTracker(faces, ids, pore)
    # one neck broken: the four discs form an open chain, no closed face at all
    f, p, _, _ = analyse(square(2 * R), ring[:3])
    out = tr.update(ids, square(2 * R), f, p)
    assert out["n_inside"].tolist() == [0] and math.isnan(out["pore_area"][0])
    assert tr.closed_frame.tolist() == [-1]
    # closed, then open again: the final state decides
    shut = math.sqrt(2) * R * 1.00001
    f, p, _, _ = analyse(square(shut), ring)
    tr.update(ids, square(shut), f, p)
    assert tr.closed_frame.tolist() == [1]
    f, p, _, _ = analyse(square(1.7 * R), ring)
    tr.update(ids, square(1.7 * R), f, p)
    assert tr.closed_frame.tolist() == [-1]


def test_tracking_hexagon_splits_into_six_triangles():
    pos, ring = hexagon(centre=True)
    ids = np.arange(1, 8)
    faces, pore, _, _ = analyse(pos, ring)  # centre particle without contact
    tr = PolygonTracker(faces, ids, pore)
    spokes = [(k, 6) for k in range(6)]
    f1, p1, _, _ = analyse(pos, ring + spokes)
    out = tr.update(ids, pos, f1, p1)
    assert out["n_inside"].tolist() == [6] and out["n_triangles"].tolist() == [6]
    # void is conserved: the rattler's disc is now the six sectors
    assert out["pore_area"][0] == pytest.approx(tr.initial_pore[0], rel=1e-9)
    assert out["pore_area"][0] == pytest.approx(6 * (math.sqrt(3) - math.pi / 2) * R**2)


def test_random_packing_faces_are_consistent():
    rng = np.random.default_rng(3)
    from dumpfactory import jittered_packing

    pos, pairs = jittered_packing(300, R, rng, jitter=0.05, overlap=0.03)
    faces, pore, keep, radius = analyse(pos, pairs)
    i, j = pairs[keep].T
    # Euler for a planar graph: V - E + F = 1 + C (components with >= 1 edge, plus isolated)
    n_comp = len(np.unique(faces.component))
    used = len(np.unique(np.concatenate([i, j])))
    assert used - len(i) + faces.n == 1 + n_comp
    # every edge has two sides; the closed areas tile the union of the components' interiors
    assert faces.sides.sum() == 2 * len(i)
    assert np.all(pore >= 0)
