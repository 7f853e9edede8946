"""workflows/compare_states.py: the rigid recoil and the network differences of two states,
checked on hand-built states whose answers are known."""

from __future__ import annotations

import doctest

import numpy as np
import pytest
from runtools import load_workflow


@pytest.fixture(scope="module")
def cs():
    return load_workflow("compare_states")


def grid_layer(n_side: int = 12, overlap: float = 0.01):
    """A square lattice of unit discs, each touching its 4 neighbours with the overlap."""
    d = 2.0 - overlap
    g = np.arange(n_side) * d
    x0 = np.array([(a, b) for a in g for b in g], dtype=float)
    return x0, np.ones(len(x0))


def test_examples_run(cs):
    failures, tried = doctest.testmod(cs)
    assert tried > 0 and failures == 0


def test_recoil_of_a_rolling_disc_is_found(cs):
    """One corner disc moves 0.5 R; the rest moves the other way by the momentum balance
    (-m_k D / M_rest) and rotates slightly, as a rigid body.  The fit on the other discs finds
    that recoil exactly, leaves nothing after it, and the overlaps of the shared contacts
    are unchanged (a rigid motion); the moved disc's two contacts are lost."""
    x0, r = grid_layer()
    n = len(x0)
    k = n - 1
    move = np.array([0.3, 0.4])
    rest = np.arange(n) != k
    shift = -move * r[k] ** 2 / np.sum(r[rest] ** 2)
    angle = 2e-4
    c, s = np.cos(angle), np.sin(angle)
    centre = x0[rest].mean(axis=0)
    b = x0.copy()
    b[rest] = (x0[rest] - centre) @ np.array([[c, -s], [s, c]]).T + centre + shift
    b[k] = x0[k] + move
    out = cs.compare(x0, b, x0, r, fit_share=0.99)
    assert out["recoil_angle"] == pytest.approx(angle, rel=1e-9)
    assert out["aligned"]["max"] < 1e-10
    assert out["raw"]["max"] == pytest.approx(0.5, rel=1e-6)
    assert out["contacts"] == (2 * 12 * 11, 2 * 12 * 11 - 2)
    assert out["lost"] == (0, 2) and out["new"] == (0, 0) and out["in_one_only"] == 2
    assert out["overlap_max"] < 1e-10


def test_new_contact_and_overlap_change_are_counted(cs):
    """Two lattice discs pushed together by a known amount: one new contact (the diagonal
    pair), and the overlap difference of a shared contact is the push."""
    x0, r = grid_layer(n_side=3, overlap=0.01)
    b = x0.copy()
    # disc 4 (the centre) towards disc 8 (its diagonal neighbour) by 0.9: their gap,
    # 2 sqrt(2) 1.99 - 2 = 0.814, closes
    b[4] += 0.9 * np.array([1.0, 1.0]) / np.sqrt(2.0)
    out = cs.compare(x0, b, x0, r, fit_share=1.0)
    assert out["new"][1] >= 1 and (4, 8) in cs.contact_set(b, r)
    assert (4, 8) not in cs.contact_set(x0, r)
    # the contact 4-5 stays, its overlap grows by the push's component along 4->5
    h0 = cs.overlaps(x0, r, np.array([[4, 5]]))[0]
    h1 = cs.overlaps(b, r, np.array([[4, 5]]))[0]
    assert h1 > h0 and out["overlap_max"] >= h1 - h0 - 1e-12
