"""The high-force threshold of each analysed frame is that frame's own mean |N_s|.

Hand-built run (``dumpfactory``): a 4 x 4 square patch whose contact forces change from frame to
frame so that the mean moves and the contacts above it are counted by hand.  (Of the older
tests only test_analyze.py::test_high_factor_changes_high_contacts sees a threshold taken one
frame late, through its high_factor 2; this one does at the default factor.)
"""

from __future__ import annotations

import dumpfactory as df
import numpy as np

from sinternet.analyze import analyze_run
from sinternet.store import read_series

R = 1.0e-4


def test_threshold_follows_each_frames_mean(tmp_path):
    pos = df.square_patch(4, 4, R)
    pairs = df.touching_pairs(pos, R, 1e-12)
    assert len(pairs) == 24
    strong = np.arange(24) % 3 == 0  # 8 contacts
    n0 = np.full(24, 1e-6)  # mean 1 uN: none above it
    n1 = np.where(strong, -3e-6, 1.5e-6)  # mean 2 uN: the 8 strong ones
    n2 = np.full(24, 1e-6)  # mean 1 uN again: none
    n3 = np.where(strong, -1.2e-6, 0.9e-6)  # mean 1 uN: the 8 strong ones
    frames = [df.frame(10 * k, pos, R, pairs, n) for k, n in enumerate((n0, n1, n2, n3))]
    df.write_run(tmp_path / "run", frames, dt=0.1)
    analyze_run(tmp_path / "run", tmp_path / "a.h5", progress=False)
    s = read_series(tmp_path / "a.h5")
    np.testing.assert_allclose(s["mean_abs_N"], [1e-6, 2e-6, 1e-6, 1e-6], rtol=1e-12)
    # (frame 1 against the previous frame's mean, 1 uN, would count all 24)
    assert s["high_contacts"].tolist() == [0, 8, 0, 8]
