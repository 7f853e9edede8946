"""The measures of the claims table on hand-built data with known answers: pore fates and the
Mann-Whitney test, CV, rise/decay times, nearest high-force distances, survival curves and the
log-rank test, and :func:`run_measures` on a hand-made run (dumps -> analysis -> measures)."""

from __future__ import annotations

import math
from pathlib import Path

import dumpfactory
import numpy as np
import pytest

from sinternet import physics
from sinternet.network import events as ev
from sinternet.network import fates
from sinternet.network.forces import coefficient_of_variation
from sinternet_studies import claims as cl
from sinternet_studies.claim_measures import decay_time, run_measures


def test_pore_fates_by_the_faces_inside():
    got = fates.pore_fates(
        n_inside=[1, 2, 2, 0, 3],
        max_sides=[5, 4, 3, 0, 6],
        pore_area=[1.0, 0.5, 0.2, np.nan, 0.001],
        initial_pore=[1.0, 1.0, 1.0, 1.0, 1.0],
    )
    # a face of >= 4 sides inside keeps the pore; triangles only, or a pore at <= 1 %,
    # is annihilated; no face inside is a merge
    assert got.tolist() == [
        fates.KEEPS_PORE,
        fates.KEEPS_PORE,
        fates.ANNIHILATED,
        fates.MERGED,
        fates.ANNIHILATED,
    ]


def test_fate_rank_test_is_the_exact_mann_whitney():
    f = np.array([fates.KEEPS_PORE] * 3 + [fates.ANNIHILATED] * 2 + [fates.MERGED])
    res = fates.fate_rank_test([3.0, 4.0, 5.0, 1.0, 2.0, 100.0], f)
    # every kept pore is larger than every annihilated one: U = 3 x 2 = 6, and the exact
    # one-sided p is the chance that the 2 smallest of 5 ranks go to the second group: 1/10
    assert res["U"] == 6.0 and res["p"] == pytest.approx(0.1)
    assert (res["n_pore"], res["n_annihilated"], res["n_merged"]) == (3, 2, 1)
    assert res["median_pore"] == 4.0 and res["median_annihilated"] == 1.5
    res = fates.fate_rank_test([1.0, 2.0, 3.0, 4.0, 5.0, 0.0], f)  # reversed: kept smaller
    assert res["U"] == 0.0 and res["p"] == pytest.approx(1.0)
    res = fates.fate_rank_test([1.0, 2.0], np.array([fates.KEEPS_PORE] * 2))
    assert math.isnan(res["p"]) and res["n_annihilated"] == 0


def test_coefficient_of_variation():
    assert coefficient_of_variation(np.array([-2.0, 2.0, 2.0])) == 0.0
    assert coefficient_of_variation(np.array([-1.0, 3.0])) == pytest.approx(0.5)
    assert math.isnan(coefficient_of_variation(np.zeros(0)))


def test_rise_and_decay_of_a_piecewise_linear_peak():
    t = np.arange(11.0)
    y = np.interp(t, [0, 2, 3, 8, 10], [0, 0, 1, 0, 0])
    r = ev.rise_decay_times(t, y)
    assert r["t_peak"] == 3.0 and r["amplitude"] == 1.0
    assert r["rise"] == pytest.approx(0.8)  # 2.1 -> 2.9
    assert r["decay"] == pytest.approx(4.0)  # 3.5 -> 7.5
    assert r["decay_censored"] == 0.0
    # no decay by the end: censored, the decay at least the time since the peak
    y = np.interp(t, [0, 2, 3, 10], [0, 0, 1, 1])
    r = ev.rise_decay_times(t, y)
    assert r["decay_censored"] == 1.0 and r["decay"] == pytest.approx(7.0)
    # falls below 90 % but not to 10 %: lower bound from the 90 % crossing (t = 3.5)
    y = np.interp(t, [0, 2, 3, 8, 10], [0, 0, 1, 0.5, 0.5])
    r = ev.rise_decay_times(t, y)
    assert r["decay_censored"] == 1.0 and r["decay"] == pytest.approx(10.0 - 4.0)
    # a series that starts at its peak shows no rise
    assert math.isnan(ev.rise_decay_times(t, 10.0 - t)["rise"])


def test_decay_time_of_a_falling_chain_force():
    t = np.arange(11.0)
    y = 1.0 - 0.08 * t  # from 1 to 0.2: 90 % of the drop at t = 1, 10 % at t = 9
    assert decay_time(t, y) == pytest.approx(8.0)
    assert math.isnan(decay_time(t, t))  # peak at the end: no fall seen


def test_nearest_distances():
    d = ev.nearest_distances(np.array([[0.0, 0.0], [3.0, 4.0]]), np.array([[0.0, 1.0]]))
    assert d[0] == pytest.approx(1.0) and d[1] == pytest.approx(np.hypot(3.0, 3.0))
    assert np.all(np.isinf(ev.nearest_distances(np.zeros((2, 2)), np.zeros((0, 2)))))


def test_kaplan_meier_by_hand():
    # deaths at 1, 2 and 4, one censored at 3: S = 3/4, 3/4 x 2/3, ..., 0
    t, s = ev.survival_curve(np.array([1.0, 2.0, 3.0, 4.0]), np.array([False, False, True, False]))
    assert s[t == 1.0][0] == pytest.approx(0.75)
    assert s[t == 2.0][0] == pytest.approx(0.5)
    assert s[t == 4.0][0] == pytest.approx(0.0)
    assert (
        ev.median_survival(np.array([1.0, 2.0, 3.0, 4.0]), np.array([False, False, True, False]))
        == 2.0
    )
    assert ev.track_durations(np.array([1, 3]), 5000.0).tolist() == [5000.0, 15000.0]


def test_log_rank_direction():
    rng = np.random.default_rng(0)
    long, short = rng.exponential(10.0, 40), rng.exponential(1.0, 40)
    none = np.zeros(40, dtype=bool)
    res = ev.compare_lifetimes(long, none, short, none)
    assert res["p"] < 1e-6 and res["median_a"] > res["median_b"]
    assert ev.compare_lifetimes(short, none, long, none)["p"] > 0.99
    assert math.isnan(ev.compare_lifetimes(long, none, short[:0], none[:0])["p"])


# ---------------------------------------------------------------------------- a hand-made run

R = 40e-6


@pytest.fixture(scope="module")
def made_run(tmp_path_factory):
    """A 6 x 6 square patch (25 square polygons).  At 5000 s six diagonals appear, repulsive
    and strong (3 F_s), then turn attractive; at 15000 s four weak diagonals: ten squares end
    cut into triangles, fifteen keep their pore."""
    from sinternet.analyze import analyze_run

    x = dumpfactory.square_patch(6, 6, R, overlap=1e-3 * R)
    lattice = [tuple(p) for p in dumpfactory.touching_pairs(x, R)]
    fs = physics.sintering_force(R)
    rng = np.random.default_rng(5)

    def diagonals(corners):
        return [(ix + 6 * iy, ix + 6 * iy + 7) for ix, iy in corners]

    strong = diagonals([(0, 0), (2, 0), (4, 0), (1, 2), (3, 2), (0, 4)])
    weak = diagonals([(2, 4), (4, 4), (1, 1), (3, 3)])
    frames, arrays = [], []
    for k, step in enumerate((0, 5000, 10000, 15000, 20000, 25000)):
        pp = list(lattice)
        n_s = list(-fs * (1.0 + 0.1 * rng.random(len(lattice))))
        if k >= 1:
            pp += strong
            n_s += [(3.0 if k == 1 else -3.0) * fs] * len(strong)
        if k >= 3:
            pp += weak
            n_s += [-fs] * len(weak)
        frames.append(dumpfactory.frame(step, x, R, pp, np.array(n_s)))
        arrays.append(np.array(n_s))
    run = tmp_path_factory.mktemp("made") / "run"
    dumpfactory.write_run(run, frames, time=False, dt=1.0)
    analyze_run(run, run / "network.h5", progress=False, dt=1.0)
    return run, arrays, len(lattice)


def test_run_measures_of_a_hand_made_run(made_run):
    run, arrays, n_lattice = made_run
    m = run_measures(run / "network.h5")
    assert m["frames"] == 6 and m["interval"] == 5000.0
    # Fig. 3: 25 squares, ten cut into two triangles each, the rest keep their pore
    f3 = m["fig3"]
    assert f3["polygons"] == 25
    assert (f3["n_pore"], f3["n_annihilated"], f3["n_merged"]) == (15, 10, 0)
    # CV of |N_s| per frame: the same numbers as numpy's
    cv = [float(np.abs(a).std() / np.abs(a).mean()) for a in arrays]
    assert m["cv_series"] == pytest.approx(cv)
    assert m["fig4"]["frac_attractive_5000"] == pytest.approx(n_lattice / (n_lattice + 6))
    for f in ("1", "1.5", "2"):
        t = m["thresholds"][f]
        # the six contacts of 5000 s are new (the diagonals too, but weak), all high and
        # repulsive when first seen, all attractive one frame later
        assert t["new_contacts"] == 10
        assert (t["new_high"], t["new_high_repulsive"], t["new_high_attractive"]) == (6, 6, 0)
        assert (t["next_frame_repulsive"], t["next_frame_attractive"]) == (0, 6)
    rows = {r["key"]: r for r in cl.evaluate_claims(explicit=run / "network.h5")}
    assert rows["fig9age"]["explicit_verdict"] == cl.HOLDS  # 1.0 -> 0.0
    assert rows["fig9@1"]["explicit_verdict"] == cl.FAILS  # 6 of 10 < 90 %
    assert rows["fig9split@1"]["explicit_verdict"] == cl.HOLDS
    assert rows["fig3"]["explicit_verdict"] == cl.FAILS  # equal squares: kept ones not larger
    assert rows["fig6dense"]["explicit_verdict"].startswith(cl.NOT_TESTED)  # not refined
    # the measures are cached next to the HDF5 and reused, however the run is named
    cache = run / "claim_measures.json"
    assert cache.is_file()
    stamp = cache.stat().st_mtime_ns
    import os

    here = os.getcwd()
    try:
        os.chdir(run.parent)
        again = cl.evaluate_claims(explicit=Path(run.name))
    finally:
        os.chdir(here)
    assert cache.stat().st_mtime_ns == stamp  # not recomputed
    assert [r["explicit_verdict"] for r in again] == [r["explicit_verdict"] for r in rows.values()]


@pytest.fixture(scope="module")
def decaying_chain(tmp_path_factory):
    """A 4 x 4 square patch.  Frames 0-1: the bottom row (particles 0-3) is an attractive
    high-force chain (3 F_s); frame 2: every contact at F_s (the chain has decayed); frame 3:
    contact 1-2 carries a repulsive 3 F_s, the opposite sign at the chain's place.  Refined
    windows: a new high force rising over 1 s and decaying over 4 s, a chain falling over 8 s."""
    from sinternet.analyze import analyze_run

    x = dumpfactory.square_patch(4, 4, R, overlap=1e-3 * R)
    pairs = [tuple(p) for p in dumpfactory.touching_pairs(x, R)]
    fs = physics.sintering_force(R)
    chain = [pairs.index(p) for p in ((0, 1), (1, 2), (2, 3))]
    frames = []
    for k in range(9):
        n_s = -fs * np.ones(len(pairs))
        if k <= 1:
            n_s[chain] = -3.0 * fs
        if k == 3:
            n_s[chain[1]] = 3.0 * fs
        frames.append(dumpfactory.frame(5000 * k, x, R, pairs, n_s))
    run = tmp_path_factory.mktemp("chain") / "run"
    dumpfactory.write_run(run, frames, time=False, dt=1.0)
    analyze_run(run, run / "network.h5", progress=False, dt=1.0)
    # two dense windows and their index, as sinternet refine writes them
    t = np.arange(11.0)
    shapes = {
        "new_high_1": ("new_high", [(1, 2)], np.interp(t, [0, 2, 3, 8, 10], [0, 0, 1, 0, 0])),
        "chain_decay_1": ("chain_decay", [(1, 2), (2, 3)], 1.0 - 0.08 * t),
    }
    events = []
    for name, (kind, cont, y) in shapes.items():
        wdir = run / "events" / name
        fr = []
        for k, tk in enumerate(t):
            n_s = -fs * np.ones(len(pairs))
            for c in cont:
                n_s[pairs.index((c[0] - 1, c[1] - 1))] = -fs * (1.0 + 4.0 * y[k])
            fr.append(dumpfactory.frame(int(tk), x, R, pairs, n_s))
        dumpfactory.write_run(wdir, fr, time=False, dt=1.0)
        analyze_run(wdir, wdir / "network.h5", progress=False, dt=1.0)
        events.append(
            {
                "name": name,
                "kind": kind,
                "contacts": [list(c) for c in cont],
                "h5": str(wdir / "network.h5"),
            }
        )
    import json

    (run / "events" / "index.json").write_text(json.dumps({"events": events}))
    return run


def test_opposite_sign_after_a_decayed_chain_and_refined_times(decaying_chain):
    m = run_measures(decaying_chain / "network.h5", decaying_chain)
    for f in ("1", "1.5", "2"):
        t = m["thresholds"][f]
        assert (t["decayed_chains"], t["decayed_opposite"], t["decayed_same"]) == (1, 1, 0)
        assert t["chain_tracks"] == 1
    ref = m["refined"]
    nh = ref["new_high"][0]
    # |N_s| = F_s (1 + 4 y): the same 10-90 % times as y itself
    assert nh["rise"] == pytest.approx(0.8) and nh["decay"] == pytest.approx(4.0)
    # the rise, 4 F_s, over the window's median <|N_s|> (F_s: y = 0 in 6 of the 11 frames)
    assert nh["amplitude_rel"] == pytest.approx(4.0)
    cd = ref["chain_decay"][0]
    assert cd["fall"] == pytest.approx(8.0) and cd["fall_intervals"] == pytest.approx(8.0)


def test_smallest_rings_are_the_smallest_size_with_three_rings():
    """Fig. 6 'closest to 1 for the smallest rings': the smallest ring size that occurs at
    least three times (a lone 7-ring does not make a group), against every larger ring; the
    rank test is scipy's Mann-Whitney U on |ln F_in/F_on|, recomputed here by hand."""
    from types import SimpleNamespace

    from scipy.stats import mannwhitneyu

    from sinternet_studies.claim_measures import _rings

    n_boundary = np.array([6, 7, 7, 7, 8, 8, 9, 10])
    n_inside = np.ones(8, dtype=int)
    ratio = np.array([3.0, 1.05, 0.97, 1.1, 1.6, 0.5, 2.2, 0.4])
    run = SimpleNamespace(
        groups={
            "rings": {
                "n_boundary": n_boundary,
                "n_inside": n_inside,
                "ratio": ratio,
                "offsets": np.array([0, 8]),
            }
        }
    )
    r = _rings(run)
    assert r["small_size"] == 8 and r["n_small"] == 3 and r["n_large"] == 4
    dev = np.abs(np.log(ratio))
    assert r["dev_small"] == pytest.approx(np.median(dev[1:4]))
    assert r["dev_p"] == pytest.approx(mannwhitneyu(dev[1:4], dev[4:], alternative="less").pvalue)
    assert r["ring_size_min"] == 7 and r["largest_per_frame_median"] == 11
