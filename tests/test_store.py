"""HDF5 round trip: what analyze writes is what the readers give back."""

from __future__ import annotations

import dumpfactory as df
import h5py
import networkx as nx
import numpy as np
import pytest

from sinternet.analyze import analyze_run
from sinternet.errors import UserError
from sinternet.network.graphs import frame_graph
from sinternet.store import FIXED_SERIES, load_frame_graph, read_faces, read_frame, read_series

R = 1.0e-4


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("store")
    rng = np.random.default_rng(7)
    pos, pairs = df.jittered_packing(60, R, rng, jitter=0.03)
    frames = []
    for k in range(4):
        p = pos + rng.normal(scale=1e-3 * R, size=pos.shape)
        use = pairs[: len(pairs) - 3 + k]  # one contact appears per frame
        frames.append(
            df.frame(
                10 * k,
                p,
                R,
                use,
                rng.normal(size=len(use)) * 1e-6,
                rng=rng,
                vel=rng.normal(size=p.shape),
            )
        )
    df.write_run(tmp / "run", frames, dt=1e-3)
    (tmp / "run" / "config.toml").write_text("[run]\nsteps = 30\n")
    out = tmp / "run.h5"
    analyze_run(tmp / "run", out, progress=False, high_factor=1.5)
    return frames, out


def test_fixed_series_present(run):
    _, out = run
    s = read_series(out)
    for name in FIXED_SERIES:
        assert name in s and len(s[name]) == 4
    assert s["polygons"].ndim == 2
    assert s["new_contacts"].tolist() == [0, 1, 1, 1]


def test_graph_round_trip(run):
    frames, out = run
    for k, fr in enumerate(frames):
        g = load_frame_graph(out, k)
        ref = frame_graph(fr["ids"], fr["pos"], fr["radius"], fr["contacts"], high_factor=1.5)
        assert set(g.nodes) == set(ref.nodes)
        assert {frozenset(e) for e in g.edges} == {frozenset(e) for e in ref.edges}
        for a, b, data in ref.edges(data=True):
            got = g.edges[a, b]
            assert got["N_s"] == pytest.approx(data["N_s"], rel=1e-9)
            assert got["T_s"] == pytest.approx(data["T_s"], rel=1e-9)
            assert got["sign"] == data["sign"] and got["high"] == data["high"]
            assert got["N_norm"] == pytest.approx(data["N_norm"], rel=1e-9)
        for n, data in ref.nodes(data=True):
            assert g.nodes[n]["pos"] == pytest.approx(data["pos"], abs=2e-9)
            assert g.nodes[n]["radius"] == pytest.approx(data["radius"])
        assert g.graph["step"] == fr["step"] and g.graph["time"] == pytest.approx(k * 1e-2)
    assert isinstance(load_frame_graph(out, -1), nx.Graph)


def test_faces_and_offsets_consistent(run):
    _, out = run
    with h5py.File(out) as f:
        off = f["contacts/offsets"][()]
        assert off[0] == 0 and off[-1] == f["contacts/N_s"].shape[0] and len(off) == 5
        assert f["contacts/N_s"].compression == "gzip"
        assert f["atoms/position"].shape == (4, 60, 2) and "velocity" in f["atoms"]
        assert f["atoms/position"].attrs["units"] == "m"
        assert "steps = 30" in f.attrs["config_toml"]
        assert f.attrs["high_factor"] == 1.5 and f.attrs["format"] == "sinternet-analysis"
        assert f.attrs["sinternet_version"]
        n_closed = f["series/faces_closed"][()]
        fo = f["faces/offsets"][()]
        closed = f["faces/closed"][()]
        assert [int(closed[fo[k] : fo[k + 1]].sum()) for k in range(4)] == n_closed.tolist()
        pore = f["faces/pore_area"][()]
        np.testing.assert_allclose(
            [pore[fo[k] : fo[k + 1]].sum() for k in range(4)], f["series/pore_area"][()]
        )
        poly = f["series/polygons"][()]
        assert poly.sum(axis=1).tolist() == n_closed.tolist()
    faces = read_faces(out, 2)
    assert [len(v) for v in faces["vertices"]] == faces["sides"].tolist()
    fr = read_frame(out, 2)
    assert set(np.concatenate(faces["vertices"]).tolist()) <= set(fr["ids"].tolist())


def test_reader_errors(run, tmp_path):
    _, out = run
    with pytest.raises(UserError, match="out of range"):
        load_frame_graph(out, 9)
    (tmp_path / "x.h5").write_bytes(b"not hdf5")
    with pytest.raises(UserError, match="cannot read"):
        read_series(tmp_path / "x.h5")
    with h5py.File(tmp_path / "y.h5", "w"):
        pass
    with pytest.raises(UserError, match="not a sinternet analysis"):
        read_series(tmp_path / "y.h5")
