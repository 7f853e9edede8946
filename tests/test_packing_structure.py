"""Randomness and isotropy of the packings, checked independently of the packer (issue #14).

Every figure here is computed by code of this file from the positions alone (brute force over
all pairs, no cKDTree, none of ``sinternet.packing.structure``): bond-orientational order
psi6, the fabric tensor of the contacts, the radial distribution g(r).  The bounds are the
measured values of the presets with a margin, and each test also shows that the measure
does tell a crystal from the random layer (the lattice preset fails the random bound).

The 100 000-disc smoke test runs only with ``SINTERNET_BIG_PACKING=1`` (about a minute on an
idle machine; ``workflows/bench_packing.py`` times it).
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from sinternet.packing import Packing, make_preset, random_packing, regular_packing

SHELL = 1.05  # neighbours closer than 1.05 (R_i + R_j)


def _pairs(p: Packing) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All pairs i < j with their separation vectors and distances (brute force)."""
    i, j = np.triu_indices(p.n, 1)
    d = p.positions[j] - p.positions[i]
    return i, j, d


def psi6(p: Packing) -> tuple[np.ndarray, np.ndarray]:
    """|psi6| of each disc over its neighbours in the shell, and the neighbour counts."""
    i, j, d = _pairs(p)
    r = np.hypot(d[:, 0], d[:, 1])
    near = r < SHELL * (p.radii[i] + p.radii[j])
    i, j, d = i[near], j[near], d[near]
    angle = np.arctan2(d[:, 1], d[:, 0])
    z = np.zeros(p.n, complex)
    np.add.at(z, i, np.exp(6j * angle))
    np.add.at(z, j, np.exp(6j * (angle + math.pi)))
    count = np.bincount(np.concatenate((i, j)), minlength=p.n)
    return np.abs(z) / np.maximum(count, 1), count


def crystalline(p: Packing) -> np.ndarray:
    """Discs in a local triangular crystal: >= 5 shell neighbours and |psi6| > 0.9."""
    a, count = psi6(p)
    return (count >= 5) & (a > 0.9)


def fabric_anisotropy(p: Packing) -> float:
    """(l1 - l2) / (l1 + l2) of the fabric tensor <n n> of the touching pairs."""
    i, j, d = _pairs(p)
    r = np.hypot(d[:, 0], d[:, 1])
    touch = r < p.radii[i] + p.radii[j]
    c = np.cos(np.arctan2(d[touch, 1], d[touch, 0]))
    s = np.sin(np.arctan2(d[touch, 1], d[touch, 0]))
    fabric = np.array([[np.mean(c * c), np.mean(c * s)], [np.mean(c * s), np.mean(s * s)]])
    l2, l1 = np.linalg.eigvalsh(fabric)
    return float((l1 - l2) / (l1 + l2))


def g_of_r(p: Packing, edges: np.ndarray) -> np.ndarray:
    """g(r), r in units of 2R, normalised by the ideal pair count in the layer's area."""
    i, j, d = _pairs(p)
    r = np.hypot(d[:, 0], d[:, 1]) / (2 * p.radii.mean())
    area = math.pi * (np.max(np.hypot(*p.positions.T)) / (2 * p.radii.mean())) ** 2
    ideal = 0.5 * p.n * (p.n - 1) * math.pi * np.diff(edges**2) / area
    return np.histogram(r, edges)[0] / ideal


@pytest.fixture(scope="module")
def layers() -> list[Packing]:
    """The paper's layer for three seeds (the preset that the studies use)."""
    return [make_preset("paper500", seed=s) for s in (0, 1, 2)]


@pytest.fixture(scope="module")
def lattice() -> Packing:
    """A 500-disc triangular patch at the paper's area fraction, for contrast."""
    return regular_packing(n=500, radius=127e-6, circle_diameter=6.35e-3)


# --- bond-orientational order ----------------------------------------------------------------
def test_random_presets_are_amorphous(layers: list[Packing]) -> None:
    # the old protocol (quench from far above jamming) gave 48 % for paper500 seed 0
    fractions = [float(np.mean(crystalline(p))) for p in layers]
    assert max(fractions) <= 0.20, fractions
    r50 = [float(np.mean(crystalline(make_preset("random50", seed=s)))) for s in (0, 1)]
    assert max(r50) <= 0.20, r50


def test_lattice_interior_is_crystalline(lattice: Packing) -> None:
    a = make_preset("regular50")
    for p in (a, lattice):
        rim = np.max(np.hypot(*p.positions.T))
        interior = np.hypot(*p.positions.T) < rim - 3 * p.radii[0]
        assert interior.sum() >= 19
        assert np.mean(crystalline(p)[interior]) >= 0.9
    assert np.mean(crystalline(lattice)) > 0.8  # fails the random bound by far


def test_reported_order_matches_the_independent_one(layers: list[Packing]) -> None:
    p = layers[0]
    order = p.stats()["order"]
    assert order["crystalline_fraction"] == pytest.approx(np.mean(crystalline(p)), abs=1e-12)
    _, count = psi6(p)
    assert order["six_neighbour_fraction"] == pytest.approx(np.mean(count == 6), abs=1e-12)


# --- isotropy --------------------------------------------------------------------------------
def test_contact_network_is_isotropic(layers: list[Packing]) -> None:
    # measured 0.023..0.033 for seeds 0-2: the sampling noise of ~850 isotropic contacts,
    # E|<exp(2i theta)>| = sqrt(pi / 4M) = 0.03; P(> 0.08) = exp(-M 0.08^2) < 0.5 %
    values = [fabric_anisotropy(p) for p in layers]
    assert max(values) < 0.08, values
    assert layers[0].stats()["fabric_anisotropy"] == pytest.approx(values[0], abs=1e-12)
    # an anisotropic network shows up: stretch x by 1 % (the contacts along x open) and
    # squeeze y by 3 % (near pairs along y touch)
    p = layers[0]
    strained = Packing(
        p.positions * [1.01, 0.97], p.radii, p.circle_diameter, None, "test", p.h0_over_R
    )
    assert fabric_anisotropy(strained) > 0.3


# --- radial distribution ---------------------------------------------------------------------
def test_g_of_r_is_amorphous(layers: list[Packing], lattice: Packing) -> None:
    edges = np.linspace(0.5, 5.0, 91)
    mid = 0.5 * (edges[1:] + edges[:-1])
    between = (mid > 1.15) & (mid < 1.6)  # between the lattice's first and second shells
    far = (mid > 3.0) & (mid < 5.0)
    g_lat = g_of_r(lattice, edges)
    assert g_lat[between].max() == 0.0  # the triangular lattice has no pair there
    for p in layers:
        g = g_of_r(p, edges)
        first = mid[np.argmax(g)]
        assert 0.95 <= first <= 1.05  # contact peak at 2R (bins of 0.05)
        assert g[between].mean() > 0.25  # a continuum between the shells (measured ~0.4)
        # the order decays: beyond 3 diameters g stays near 1 (the lattice keeps its peaks)
        assert np.abs(g[far] - np.mean(g[far])).max() < 0.6
    assert np.abs(g_lat[far] - np.mean(g_lat[far])).max() > 2.0


# --- area fraction, necks, reproducibility ---------------------------------------------------
def test_area_fraction_necks_and_seed(layers: list[Packing]) -> None:
    for p in layers:
        assert p.area_fraction == pytest.approx(0.80, rel=1e-12)
        i, j, d = _pairs(p)
        h = p.radii[i] + p.radii[j] - np.hypot(d[:, 0], d[:, 1])
        x = h[h > 0] / p.radii[0] / 1e-3  # R_p = R for equal discs
        assert 0.9 <= x.min() and x.max() <= 1.1
        assert np.all(np.hypot(*p.positions.T) + p.radii <= p.circle_radius)
    again = make_preset("paper500", seed=1)
    assert np.array_equal(again.positions, layers[1].positions)
    assert not np.allclose(layers[0].positions, layers[1].positions)


@pytest.mark.skipif(
    os.environ.get("SINTERNET_BIG_PACKING") != "1",
    reason="100 000-disc smoke test: set SINTERNET_BIG_PACKING=1",
)
def test_hundred_thousand_discs() -> None:
    p = random_packing(n=100_000, radius=127e-6, area_fraction=0.80, seed=0)
    s = p.stats()
    assert s["N"] == 100_000 and s["area_fraction"] == pytest.approx(0.80, rel=1e-12)
    # the documented bound (measured 0.91..1.18 h0 from 2 000 to 30 000 discs)
    assert 0.5 <= s["overlap_over_Rp"]["min"] / 1e-3 <= s["overlap_over_Rp"]["max"] / 1e-3 <= 1.5
    assert s["order"]["crystalline_fraction"] <= 0.20
    assert s["fabric_anisotropy"] < 0.01
    assert s["largest_cluster_fraction"] >= 0.9
