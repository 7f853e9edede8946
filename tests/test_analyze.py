"""End-to-end ``analyze_run`` on hand-built runs with known answers, and its user errors."""

from __future__ import annotations

import math

import dumpfactory as df
import h5py
import numpy as np
import pytest
from runtools import load_workflow

from sinternet.analyze import analyze_run, disc_hull_area
from sinternet.errors import UserError
from sinternet.store import read_series

R = 1.0e-4


def hexagon_frames():
    """Frame 0: 6 touching discs round a centre disc without contact (repulsive ring);
    frame 1: the 6 spokes appear, attractive and strong: a force ring of 7."""
    t = np.arange(6) * np.pi / 3
    pos = np.vstack([2 * R * np.stack([np.cos(t), np.sin(t)], axis=1), [[0.0, 0.0]]])
    ring = [(k, (k + 1) % 6) for k in range(6)]
    spokes = [(k, 6) for k in range(6)]
    f0 = df.frame(0, pos, R, ring, np.full(6, 1e-6))
    f1 = df.frame(10, pos, R, ring + spokes, [1e-6] * 6 + [-4e-6] * 6, rng=np.random.default_rng(0))
    return [f0, f1]


def test_square_patch_series(tmp_path):
    pos = df.square_patch(4, 4, R)
    pairs = df.touching_pairs(pos, R, 1e-12)
    N = np.where(np.arange(len(pairs)) % 3 == 0, -2e-6, 1e-6)
    frames = [df.frame(0, pos, R, pairs, N), df.frame(5, pos, R, pairs, N)]
    df.write_run(tmp_path / "run", frames, dt=0.1)
    out = tmp_path / "a.h5"
    summary = analyze_run(tmp_path / "run", out, progress=False)
    s = read_series(out)
    assert summary["frames"] == 2 and s["step"].tolist() == [0, 5]
    np.testing.assert_allclose(s["time"], [0.0, 0.5])
    assert s["contacts"].tolist() == [24, 24]
    assert s["coordination"][0] == pytest.approx(3.0)
    assert s["polygons"].shape[1] == 5 and s["polygons"][0].tolist() == [0, 0, 0, 0, 9]
    # positions pass through MDAnalysis's float32 (~1e-9 m here): pores to ~1e-5
    np.testing.assert_allclose(s["pore_area"], 9 * (4 - math.pi) * R**2, rtol=1e-4)
    n_att = int((N < 0).sum())
    assert s["frac_attractive"][0] == pytest.approx(n_att / 24)
    assert s["mean_abs_N"][0] == pytest.approx(np.mean(np.abs(N)))
    # attractive contacts (2 uN) are above the mean (4/3 uN): high, but never 3 in a row here
    assert s["new_contacts"].tolist() == [0, 0]
    # discs hull: (6R)^2 + perimeter * R + pi R^2
    hull = (36 + 24 + math.pi) * R**2
    assert s["hull_area"][0] == pytest.approx(hull, rel=1e-3)
    assert s["relative_density"][0] == pytest.approx(16 * math.pi / (60 + math.pi), rel=1e-3)
    assert s["shrinkage"][1] == pytest.approx(0.0, abs=1e-12)
    assert s["coordination_hist"][0].tolist() == [0, 0, 4, 8, 4]


def test_triangular_patch_only_triangles(tmp_path):
    pos = df.triangular_patch(6, 5, R)
    pairs = df.touching_pairs(pos, R, 1e-12)
    df.write_run(tmp_path, [df.frame(0, pos, R, pairs, np.full(len(pairs), 1e-6))])
    analyze_run(tmp_path, tmp_path / "a.h5", progress=False)
    s = read_series(tmp_path / "a.h5")
    assert s["polygons"][0].tolist() == [0, 0, 0, 4 * 10]
    # notches of the offset rows: 2 on the left (rows 1, 3 set in), 1 on the right (row 2)
    assert s["open_polygons"][0] == 3
    assert s["open_polygon_sides"][0].tolist() == [0, 0, 0, 3]
    assert s["rings"][0] == 0 and s["high_force_chains"][0] == 0


def test_hexagon_new_contacts_ring_and_split(tmp_path):
    df.write_run(tmp_path, hexagon_frames())
    (tmp_path / "run.json").write_text('{"dt": 1.0}')
    out = tmp_path / "hex.h5"
    summary = analyze_run(tmp_path, out, progress=False)
    s = read_series(out)
    assert s["new_contacts"].tolist() == [0, 6]
    assert s["new_contacts_high"].tolist() == [0, 6]  # 4 uN > mean 2.5 uN
    assert s["new_contacts_high_attractive"].tolist() == [0, 6]
    assert s["rings"].tolist() == [0, 1]
    assert s["ring_ratio_mean"][1] == pytest.approx(4.0)
    assert s["high_force_chains"].tolist() == [0, 1] and s["max_chain_particles"][1] == 7
    assert s["polygons"][0, 6] == 1 and s["polygons"][1, 3] == 6
    # the void is conserved when the rattler becomes six sectors
    np.testing.assert_allclose(s["pore_area"], (6 * math.sqrt(3) - 3 * math.pi) * R**2, rtol=1e-4)
    assert s["tracked_split"].tolist() == [0, 1] and s["rattlers"].tolist() == [1, 0]
    assert summary["new_contacts"] == 6 and summary["ring_tracks"] == 1
    with h5py.File(out) as f:
        assert f["tracking/n_inside"][()].tolist() == [[1], [6]]
        assert f["rings/sign"][()].tolist() == [1]  # repulsive boundary
        members = f["rings/members"][()]
        assert sorted(members[:6].tolist()) == [1, 2, 3, 4, 5, 6] and members[6] == 7
        assert f["ring_tracks/lifetime_frames"][()].tolist() == [1]
        assert f["contacts/new"][6:].sum() == 6
        assert '"dt": 1.0' in f.attrs["run_json"]
        assert f.attrs["dt"] == 1.0 and f.attrs["high_factor"] == 1.0


def test_high_factor_changes_high_contacts(tmp_path):
    df.write_run(tmp_path, hexagon_frames())
    analyze_run(tmp_path, tmp_path / "a.h5", progress=False, high_factor=2.0)
    s = read_series(tmp_path / "a.h5")
    assert s["new_contacts_high"].tolist() == [0, 0]  # 4 uN < 2 x 2.5 uN


def test_every_and_shrinkage(tmp_path):
    pos = df.square_patch(3, 3, R)
    pairs = df.touching_pairs(pos, R, 1e-12)
    frames = [
        df.frame(k, pos * (1 - 0.05 * k), R, pairs, np.full(len(pairs), 1e-6)) for k in range(5)
    ]
    df.write_run(tmp_path, frames)
    analyze_run(tmp_path, tmp_path / "a.h5", progress=False, every=2)
    s = read_series(tmp_path / "a.h5")
    assert s["step"].tolist() == [0, 2, 4]
    np.testing.assert_allclose(s["gyration_ratio"], [1.0, 0.9, 0.8], rtol=1e-5)
    assert np.all(np.diff(s["shrinkage"]) > 0)


def test_disc_hull_area_polydisperse():
    pos = np.array([[0.0, 0.0], [1.0, 0.0]])
    assert disc_hull_area(pos, np.array([0.5, 0.5])) == pytest.approx(1 + math.pi / 4, rel=1e-2)
    # a big disc hidden behind small centres still shapes the hull
    pos = np.array([[0, 0], [4, 0], [2, 3], [2, 1]], dtype=float)
    rad = np.array([0.1, 0.1, 0.1, 2.0])
    assert disc_hull_area(pos, rad) > math.pi * 4 * 0.99


def test_user_errors(tmp_path):
    with pytest.raises(UserError, match="run folder not found"):
        analyze_run(tmp_path / "nope", tmp_path / "a.h5", progress=False)
    with pytest.raises(UserError, match="--every"):
        analyze_run(tmp_path, tmp_path / "a.h5", progress=False, every=0)
    frames = hexagon_frames()
    bad = dict(frames[1])
    bad["contacts"] = dict(
        bad["contacts"], id2=np.where(bad["contacts"]["id2"] == 7, 99, bad["contacts"]["id2"])
    )
    df.write_run(tmp_path / "r", [frames[0], bad])
    with pytest.raises(UserError, match="atom id 99 at step 10"):
        analyze_run(tmp_path / "r", tmp_path / "b.h5", progress=False)
    assert not (tmp_path / "b.h5").exists()


def test_progress_bar_runs(tmp_path, capsys):
    df.write_run(tmp_path, hexagon_frames())
    analyze_run(tmp_path, tmp_path / "a.h5", progress=True)
    assert "frame" in capsys.readouterr().err


def test_benchmark_fast_mode(tmp_path):

    mod = load_workflow("bench_analysis")
    out = tmp_path / "bench.json"
    doc = mod.main(["--fast", "--output", str(out)])
    assert out.is_file() and len(doc["results"]) == 3
    assert all(r["frames_per_second"] > 0 and r["peak_rss_mb"] > 0 for r in doc["results"])


def test_frame_without_contacts(tmp_path):
    pos = df.square_patch(2, 2, R) * 1.5  # discs apart: no contact at all
    pairs = [(0, 1), (1, 3), (3, 2), (2, 0)]
    f0 = df.frame(0, pos, R, np.zeros((0, 2), dtype=int), [])
    f1 = df.frame(1, pos / 1.5, R, pairs, [1e-6, -1e-6, 1e-6, -1e-6])
    df.write_run(tmp_path, [f0, f1])
    analyze_run(tmp_path, tmp_path / "a.h5", progress=False)
    s = read_series(tmp_path / "a.h5")
    assert s["contacts"].tolist() == [0, 4] and s["rattlers"].tolist() == [4, 0]
    assert math.isnan(s["mean_abs_N"][0]) and s["new_contacts"].tolist() == [0, 4]
    assert s["polygons"][:, 4].tolist() == [0, 1]
    with h5py.File(tmp_path / "a.h5") as f:
        assert f["tracking/n_inside"].shape == (2, 0)  # nothing to follow from frame 0
