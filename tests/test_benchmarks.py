"""Fast modes of the pair and run benchmarks: same code path, tiny sizes, outputs checked."""

from __future__ import annotations

import json

import numpy as np
import pytest
from runtools import load_workflow


def test_bench_pair_fast(tmp_path):
    out = tmp_path / "pair.json"
    assert load_workflow("bench_pair").main(["--fast", "--output", str(out)]) == 0
    rows = json.loads(out.read_text())["results"]
    assert len(rows) == 1
    row = rows[0]
    assert (row["atoms"], row["ranks"], row["steps"]) == (200, 1, 200)
    for style, name in (("sinter", "sinter/coble"), ("granular", "granular")):
        c = row[style]
        # the run LAMMPS reports (its "Loop time ... for S steps with N atoms" line) is the
        # one asked for: the 200-disc patch, 200 steps, 1 rank, this style
        assert (c["style"], c["ranks"], c["atoms"], c["steps"]) == (name, 1, 200, 200)
        # the Pair section is a part of the loop (both from the timing table of one run)
        assert 0 < c["pair_s"] <= c["loop_s"]
        # the throughputs are what the raw times say (particle-steps per second)
        assert c["Matom_step_per_s"] == pytest.approx(200 * 200 / c["loop_s"] / 1e6, rel=1e-12)
        assert c["pair_Matom_step_per_s"] == pytest.approx(200 * 200 / c["pair_s"] / 1e6, rel=1e-12)
    # the ratios recomputed from the raw loop and pair times, not from the throughput fields
    s, g = row["sinter"], row["granular"]
    assert row["ratio_total"] == pytest.approx(g["loop_s"] / s["loop_s"], rel=1e-12)
    assert row["ratio_pair"] == pytest.approx(g["pair_s"] / s["pair_s"], rel=1e-12)


def test_bench_pair_data_is_a_contact_rich_patch(tmp_path):
    bench = load_workflow("bench_pair")
    bench.write_data(tmp_path / "b.data", 300)
    lines = (tmp_path / "b.data").read_text().splitlines()
    start = lines.index("Atoms # sphere") + 2
    rows = np.array([[float(v) for v in ln.split()] for ln in lines[start : start + 300]])
    from scipy.spatial import cKDTree

    pairs = cKDTree(rows[:, 4:6]).query_pairs(2 * bench.R)
    assert 2 * len(pairs) / 300 > 4  # most discs have ~6 necks


def test_bench_run_fast(tmp_path):
    out = tmp_path / "run.json"
    assert load_workflow("bench_run").main(["--fast", "--steps", "2000", "--output", str(out)]) == 0
    data = json.loads(out.read_text())
    cases = {c["ranks"]: c for c in data["cases"]}
    assert set(cases) == {1, 2} and data["preset"] == "random50" and data["fast"] is True
    for c in cases.values():
        # the random50 preset, 2000 steps of dt = 1 s, frames = max(1, steps // 5000) = 1
        # interval: the dumps at steps 0 and 2000
        assert (c["atoms"], c["steps"], c["frames"]) == (50, 2000, 2)
        # the loop is a part of the command's wall time (start-up, set-up, dumps besides)
        assert 0 < c["wall_time_loop"] < c["wall_time_command"]
        assert c["steps_per_second"] == pytest.approx(c["steps"] / c["wall_time_loop"], rel=1e-9)
    # the speed-up recomputed from the raw steps and loop times of the two cases
    rate = {k: c["steps"] / c["wall_time_loop"] for k, c in cases.items()}
    assert cases[2]["speedup"] == pytest.approx(rate[2] / rate[1], rel=1e-9)
    assert cases[1]["speedup"] == 1.0
    # both cases ran with the mass of the default job's rule, recomputed from the packing
    from sinternet import driver, packing, physics

    p = packing.make_preset("random50", seed=0)
    st = driver.stiffness(
        p.positions,
        p.radii,
        np.ones(len(p.radii)),
        np.arange(1, len(p.radii) + 1),
        physics.COPPER,
        grow_for=2e4,
    )
    m = st.mass_for(1.0, 0.5)
    assert cases[1]["mass"] == cases[2]["mass"] and m <= cases[1]["mass"] < 1.1 * m
