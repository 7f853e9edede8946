"""High-force contacts, chains and force rings on hand-built configurations."""

from __future__ import annotations

import numpy as np
import pytest
from dumpfactory import touching_pairs, triangular_patch

from sinternet.network.forces import force_chains, force_rings, high_force_mask, mean_abs
from sinternet.network.polygons import planar_faces, planarize

R = 1.0e-4


def flower(layers=1):
    """Hexagonal patch: a centre particle and ``layers`` rings around it (7 or 19 particles)."""
    pts = [(0.0, 0.0)]
    a1, a2 = np.array([2 * R, 0.0]), np.array([R, np.sqrt(3) * R])
    for m in range(-layers, layers + 1):
        for n in range(-layers, layers + 1):
            if (m, n) != (0, 0) and max(abs(m), abs(n), abs(m + n)) <= layers:
                pts.append(tuple(m * a1 + n * a2))
    pos = np.array(pts)
    return pos, touching_pairs(pos, R, 1e-12)


def rings_of(pos, pairs, N_s):
    i, j = pairs.T
    N_s = np.asarray(N_s, dtype=float)
    keep = planarize(pos, np.full(len(pos), R), i, j)
    faces = planar_faces(pos, i[keep], j[keep])
    return force_rings(faces, len(pos), np.sign(N_s[keep]).astype(int), np.abs(N_s[keep]))


def test_high_force_mask_and_mean():
    N = np.array([1.0, -1.0, 4.0, -0.5, 0.5])
    assert mean_abs(N) == pytest.approx(1.4)
    assert high_force_mask(N).tolist() == [False, False, True, False, False]
    assert high_force_mask(N, 0.5).tolist() == [True, True, True, False, False]
    assert high_force_mask(np.zeros(0)).size == 0


def test_chain_of_known_length():
    pos = triangular_patch(7, 5, R)
    pairs = touching_pairs(pos, R, 1e-12)
    i, j = pairs.T
    N = np.full(len(pairs), 1e-6)
    # a straight line of 5 particles along row 2 (indices 14..18) carries high forces
    line = {(14, 15), (15, 16), (16, 17), (17, 18)}
    hi = np.array([(a, b) in line for a, b in zip(i, j)])
    assert hi.sum() == 4
    N[hi] = -2e-5
    # and one isolated high contact: 2 particles are not a chain
    (lone,) = np.flatnonzero((i == 0) & (j == 1))
    N[lone] = 3e-5
    high = high_force_mask(N)
    assert high.sum() == 5
    ch = force_chains(len(pos), i, j, high)
    assert ch.n == 1
    assert ch.members[0].tolist() == [14, 15, 16, 17, 18]
    assert ch.sizes.tolist() == [5] and len(ch.contacts[0]) == 4
    assert ch.label[14] == 0 and ch.label[0] == -1
    assert force_chains(len(pos), i, j, high, min_particles=6).n == 0


def test_branched_chain_is_one_component():
    pos = triangular_patch(7, 5, R)
    pairs = touching_pairs(pos, R, 1e-12)
    i, j = pairs.T
    star = {(16, 17), (15, 16), (16, 22), (16, 23)}
    high = np.array([(a, b) in star for a, b in zip(i, j)])
    ch = force_chains(len(pos), i, j, high)
    assert ch.n == 1 and ch.sizes.tolist() == [5]


def test_ring_six_around_one():
    pos, pairs = flower(1)
    i, j = pairs.T
    spoke = (i == 0) | (j == 0)
    assert spoke.sum() == 6 and len(pairs) == 12
    # boundary repulsive 1, 2, ..., 6 (uN); spokes attractive 3 uN each
    N = np.zeros(len(pairs))
    N[~spoke] = np.arange(1, 7) * 1e-6
    N[spoke] = -3e-6
    rings = rings_of(pos, pairs, N)
    assert len(rings) == 1
    r = rings[0]
    assert r.sign == 1
    assert sorted(r.boundary.tolist()) == [1, 2, 3, 4, 5, 6] and r.inside.tolist() == [0]
    assert len(r.boundary_edges) == 6 and len(r.inside_edges) == 6
    assert r.F_on == pytest.approx(3.5e-6) and r.F_in == pytest.approx(3e-6)
    assert r.ratio == pytest.approx(3 / 3.5)
    # boundary listed in order round the ring: consecutive members are in contact
    ring_pairs = {tuple(sorted(p)) for p in pairs[~spoke].tolist()}
    b = r.boundary.tolist()
    assert all(tuple(sorted((b[k], b[(k + 1) % 6]))) in ring_pairs for k in range(6))


def test_ring_opposite_signs_and_broken_ring():
    pos, pairs = flower(1)
    i, j = pairs.T
    spoke = (i == 0) | (j == 0)
    N = np.where(spoke, 2e-6, -1e-6)  # attractive boundary, repulsive inside
    (r,) = rings_of(pos, pairs, N)
    assert r.sign == -1 and r.ratio == pytest.approx(2.0)
    # one boundary contact of the wrong sign: no ring
    N2 = N.copy()
    N2[np.flatnonzero(~spoke)[0]] *= -1
    assert rings_of(pos, pairs, N2) == []
    # one spoke of the wrong sign: no ring either
    N3 = N.copy()
    N3[np.flatnonzero(spoke)[0]] *= -1
    assert rings_of(pos, pairs, N3) == []
    # all one sign: no ring
    assert rings_of(pos, pairs, np.abs(N)) == []


def test_big_ring_twelve_around_seven():
    pos, pairs = flower(2)
    assert len(pos) == 19
    r_out = np.linalg.norm(pos, axis=1)
    outer = r_out > 3 * R
    i, j = pairs.T
    on_boundary = outer[i] & outer[j]
    N = np.where(on_boundary, -1e-6, 1e-6)
    rings = rings_of(pos, pairs, N)
    assert len(rings) == 1
    r = rings[0]
    assert r.sign == -1 and len(r.boundary) == 12 and len(r.inside) == 7
    assert r.F_in / r.F_on == pytest.approx(1.0)
