"""New contacts between frames and the tracking of chains and rings."""

from __future__ import annotations

import numpy as np

from sinternet.network.events import OverlapTracker, contact_keys, in_sorted, new_contacts, overlaps


def test_contact_appearing_between_frames():
    base = 100
    k0 = np.sort(contact_keys([1, 2, 3], [2, 3, 4], base))
    k1 = contact_keys([1, 1, 2, 3], [2, 4, 3, 4], base)  # 1-4 is new
    assert new_contacts(None, k1).tolist() == [False] * 4
    assert new_contacts(k0, k1).tolist() == [False, True, False, False]
    assert in_sorted(k1, np.zeros(0, dtype=np.int64)).tolist() == [False] * 4


def test_overlaps():
    p, c, n = overlaps(
        [np.array([1, 2, 3]), np.array([7, 8])],
        [np.array([3, 2, 9]), np.array([8]), np.array([50])],
    )
    assert sorted(zip(p.tolist(), c.tolist(), n.tolist())) == [(0, 0, 2), (1, 1, 1)]


def test_tracker_lifetime_birth_split_and_death():
    tr = OverlapTracker()
    a = np.array([1, 2, 3, 4])
    ids0 = tr.update(0, 0, 0.0, [a])
    ids1 = tr.update(1, 10, 1.0, [np.array([2, 3, 4, 5]), np.array([20, 21, 22])])
    assert ids1[0] == ids0[0] and ids1[1] != ids0[0]
    # the first splits in two: the larger overlap keeps the id, the other is born with a parent
    ids2 = tr.update(2, 20, 2.0, [np.array([2]), np.array([3, 4, 5])])
    assert ids2[1] == ids0[0] and ids2[0] not in (ids0[0], ids1[1])
    ids3 = tr.update(3, 30, 3.0, [])
    assert len(ids3) == 0
    t = tr.table(last_frame=3)
    first = int(np.flatnonzero(t["id"] == ids0[0])[0])
    assert t["lifetime_frames"][first] == 3 and t["lifetime"][first] == 2.0
    born = int(np.flatnonzero(t["id"] == ids2[0])[0])
    assert t["parent"][born] == ids0[0] and t["first_frame"][born] == 2
    other = int(np.flatnonzero(t["id"] == ids1[1])[0])
    assert t["lifetime_frames"][other] == 1 and not t["censored"].any()


def test_tracker_signs_do_not_match():
    tr = OverlapTracker()
    m = np.array([1, 2, 3])
    i0 = tr.update(0, 0, 0.0, [m * 2 + 1], signs=np.array([1]))
    i1 = tr.update(1, 1, 1.0, [m * 2 + 0], signs=np.array([-1]))
    assert i0[0] != i1[0]
