"""The one contact finder and the one contact-key encoding, against brute force."""

import doctest

import numpy as np

import sinternet.geometry as geometry
from sinternet.geometry import contact_keys, contact_pairs, key_base


def _brute_force(x, radii, gap):
    rows = []
    for i in range(len(x)):
        for j in range(i + 1, len(x)):
            h = radii[i] + radii[j] - np.hypot(*(x[i, :2] - x[j, :2]))
            if h > -gap:
                rows.append((i, j, h, 2 * radii[i] * radii[j] / (radii[i] + radii[j])))
    return rows


def test_contact_pairs_equals_brute_force_on_random_polydisperse_discs():
    rng = np.random.default_rng(3)
    x = rng.uniform(0, 10, size=(300, 3))
    radii = rng.uniform(0.2, 0.5, size=300)
    for gap in (0.0, 0.1):
        c = contact_pairs(x, radii, gap=gap)
        ref = _brute_force(x, radii, gap)
        assert len(ref) > 50
        assert c.i.tolist() == [r[0] for r in ref] and c.j.tolist() == [r[1] for r in ref]
        np.testing.assert_allclose(c.h, [r[2] for r in ref], rtol=0, atol=1e-12)
        np.testing.assert_allclose(c.r_p, [r[3] for r in ref], rtol=1e-15)
        deg = np.zeros(300, int)
        for i, j, *_ in ref:
            deg[i] += 1
            deg[j] += 1
        assert c.degree(300).tolist() == deg.tolist()


def test_contact_pairs_of_fewer_than_two_discs_is_empty():
    assert len(contact_pairs(np.zeros((1, 2)), np.ones(1))) == 0
    assert contact_pairs(np.zeros((0, 2)), np.ones(0)).pairs.shape == (0, 2)


def test_contact_keys_are_unique_and_symmetric():
    ids = np.arange(1, 60)
    a, b = np.meshgrid(ids, ids)
    a, b = a.ravel(), b.ravel()
    upper = a < b
    base = key_base(a, b)
    assert base == 60
    keys = contact_keys(a[upper], b[upper], base)
    assert len(np.unique(keys)) == upper.sum()
    assert np.array_equal(contact_keys(b[upper], a[upper], base), keys)


def test_module_examples():
    failures, tried = doctest.testmod(geometry)
    assert tried >= 4 and failures == 0
