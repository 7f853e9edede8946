"""Readers of the per-atom and local dumps: values, formats and every bad input."""

from __future__ import annotations

import gzip
import warnings

import dumpfactory as df
import numpy as np
import pytest

from sinternet.dumps import (
    AtomDumpReader,
    LocalDumpReader,
    TruncatedFrameWarning,
    find_dumps,
    paired_frames,
    run_timestep,
)
from sinternet.errors import UserError

R = 1.0e-4


def small_frames(n_frames=3, rng=None):
    rng = np.random.default_rng(1) if rng is None else rng
    pos = df.triangular_patch(4, 3, R)
    pairs = df.touching_pairs(pos, R, 1e-12)
    frames = []
    for k in range(n_frames):
        p = pos + rng.normal(scale=1e-3 * R, size=pos.shape)
        frames.append(
            df.frame(
                100 * k,
                p,
                R,
                pairs,
                rng.normal(size=len(pairs)) * 1e-6,
                rng=rng,
                vel=rng.normal(size=p.shape) * 1e-6,
                force=rng.normal(size=p.shape) * 1e-5,
                omegaz=rng.normal(size=len(p)),
            )
        )
    return frames


@pytest.mark.parametrize("gz", [False, True])
def test_round_trip_values(tmp_path, gz):
    frames = small_frames()
    a, c = df.write_run(tmp_path, frames, gz=gz, dt=2e-3, rng=np.random.default_rng(5))
    got = list(paired_frames(a, c))
    assert [fa.step for fa, _ in got] == [0, 100, 200]
    for (fa, fc), fr in zip(got, frames):
        assert fa.step == fc.step == fr["step"]
        assert fa.ids.tolist() == list(range(1, 13))
        np.testing.assert_allclose(fa.pos, fr["pos"], atol=2e-9)  # float32 + shift
        np.testing.assert_allclose(fa.radius, R, rtol=1e-9)
        np.testing.assert_allclose(fa.vel, fr["vel"], rtol=1e-6)
        np.testing.assert_allclose(fa.force, fr["force"], rtol=1e-6)
        np.testing.assert_allclose(fa.omegaz, fr["omegaz"], rtol=1e-9)
        assert fc.time == pytest.approx(fr["step"] * 2e-3)
        # canonical (min, max) keys, sorted, whatever the order and orientation of the rows
        c0 = fr["contacts"]
        lo, hi = np.minimum(c0["id1"], c0["id2"]), np.maximum(c0["id1"], c0["id2"])
        order = np.lexsort((hi, lo))
        assert np.all(fc.id1 < fc.id2)
        assert fc.id1.tolist() == lo[order].tolist() and fc.id2.tolist() == hi[order].tolist()
        np.testing.assert_allclose(fc.N_s, c0["N_s"][order], rtol=1e-9)
        np.testing.assert_allclose(fc.h, c0["h"][order], rtol=1e-9, atol=1e-30)


def test_raw_column_names_and_missing_time(tmp_path):
    frames = small_frames(2)
    a, c = df.write_run(tmp_path, frames, raw_columns=True, time=False)
    reader = LocalDumpReader(c, dt=0.5)
    fr = list(reader)
    assert [f.time for f in fr] == [0.0, 50.0] and reader.has_time is False
    np.testing.assert_allclose(np.sort(fr[1].r), np.sort(frames[1]["contacts"]["r"]), rtol=1e-9)
    with pytest.warns(UserWarning, match="time is NaN"):
        got = list(paired_frames(a, c))
    assert np.isnan(got[0][1].time)


def test_run_timestep_from_json(tmp_path):
    assert run_timestep(tmp_path) is None
    (tmp_path / "run.json").write_text('{"dt": 0.25, "steps": 10}')
    assert run_timestep(tmp_path) == 0.25


def test_restart_duplicate_step_keeps_later(tmp_path):
    frames = small_frames(3)
    dup = dict(frames[1])
    dup["contacts"] = dict(dup["contacts"], N_s=dup["contacts"]["N_s"] * 0 + 7e-6)
    dup["pos"] = dup["pos"] + 1e-6
    a, c = df.write_run(tmp_path, [frames[0], frames[1], dup, frames[2]])
    got = list(paired_frames(a, c))
    assert [fa.step for fa, _ in got] == [0, 100, 200]
    np.testing.assert_allclose(got[1][1].N_s, 7e-6)
    np.testing.assert_allclose(got[1][0].pos, dup["pos"], atol=2e-9)


def test_step_going_backwards_is_an_error(tmp_path):
    frames = small_frames(3)
    a, c = df.write_run(tmp_path, [frames[0], frames[2], frames[1]])
    with pytest.raises(UserError, match="backwards from 200 to 100"):
        list(LocalDumpReader(c))


def _truncate(path, keep_fraction):
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep_fraction)])


@pytest.mark.parametrize("which", ["atoms", "contacts", "both"])
def test_truncated_last_frame_is_skipped(tmp_path, which):
    frames = small_frames(3)
    a, c = df.write_run(tmp_path, frames)
    if which in ("atoms", "both"):
        _truncate(a, 0.9)
    if which in ("contacts", "both"):
        _truncate(c, 0.93)
    with pytest.warns(TruncatedFrameWarning):
        got = list(paired_frames(a, c))
    assert [fa.step for fa, _ in got] == [0, 100]


def test_truncated_inside_last_line(tmp_path):
    frames = small_frames(2)
    a, c = df.write_run(tmp_path, frames)
    a.write_bytes(a.read_bytes()[:-5])  # the last line loses its tail and newline
    c.write_bytes(c.read_bytes()[:-5])
    with pytest.warns(TruncatedFrameWarning):
        got = list(paired_frames(a, c))
    assert [fa.step for fa, _ in got] == [0]


def test_mismatched_timesteps_name_the_first(tmp_path):
    frames = small_frames(4)
    a, _ = df.write_run(tmp_path / "x", frames)
    other = [frames[0], frames[1], dict(frames[2], step=250), dict(frames[3], step=300)]
    _, c = df.write_run(tmp_path / "y", other)
    with pytest.raises(UserError, match="step 200 is in atoms.dump but not in contacts.dump"):
        list(paired_frames(a, c))
    _, c2 = df.write_run(tmp_path / "z", frames[:3])
    with pytest.raises(UserError, match="timestep 300 is in atoms.dump but not in contacts"):
        list(paired_frames(a, c2))


def test_missing_columns_are_named(tmp_path):
    frames = small_frames(1)
    a, c = df.write_run(tmp_path, frames, atom_columns="id type x y z vx vy vz fx fy fz omegaz tqz")
    with pytest.raises(UserError, match="column 'radius' missing"):
        AtomDumpReader(a)
    text = c.read_text().replace(" N_s ", " Nx ")
    c.write_text(text)
    with pytest.raises(UserError, match="column 'N_s'"):
        list(LocalDumpReader(c))


def test_empty_and_missing_files(tmp_path):
    (tmp_path / "atoms.dump").write_text("")
    (tmp_path / "contacts.dump").write_text("")
    with pytest.raises(UserError, match="empty"):
        AtomDumpReader(tmp_path / "atoms.dump")
    with pytest.raises(UserError, match="empty"):
        LocalDumpReader(tmp_path / "contacts.dump")
    with pytest.raises(UserError, match="not found"):
        AtomDumpReader(tmp_path / "nope.dump")
    with pytest.raises(UserError, match="contacts.dump not found"):
        (tmp_path / "contacts.dump").unlink()
        find_dumps(tmp_path)
    with pytest.raises(UserError, match="run folder not found"):
        find_dumps(tmp_path / "missing")


def test_atoms_only_truncated_header_is_no_complete_frame(tmp_path):
    frames = small_frames(1)
    a, _ = df.write_run(tmp_path, frames)
    _truncate(a, 0.5)
    with pytest.raises(UserError, match="no complete frame"):
        AtomDumpReader(a)


def test_atoms_with_time_item_is_rejected(tmp_path):
    frames = small_frames(1)
    a, _ = df.write_run(tmp_path, frames)
    text = a.read_text().replace("ITEM: NUMBER OF ATOMS", "ITEM: TIME\n0.0\nITEM: NUMBER OF ATOMS")
    a.write_text(text)
    with pytest.raises(UserError, match="ITEM: TIME"):
        AtomDumpReader(a)


def test_gz_contacts_stream(tmp_path):
    frames = small_frames(2)
    _, c = df.write_run(tmp_path, frames, gz=True)
    with gzip.open(c, "rt") as f:
        assert f.readline().startswith("ITEM: TIME")  # gzip text, in LAMMPS's item order
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert [f.step for f in LocalDumpReader(c)] == [0, 100]


def test_changing_atom_count_is_an_error(tmp_path):
    frames = small_frames(2)
    f1 = dict(frames[1])
    for key in ("ids", "pos", "radius", "vel", "force", "omegaz"):
        f1[key] = np.asarray(f1[key])[:-1]
    f1["contacts"] = df.geometry_contacts(f1["pos"], f1["radius"], [(0, 1)], [1e-6])
    a, c = df.write_run(tmp_path, [frames[0], f1])
    with pytest.raises(UserError, match="atom"):
        list(paired_frames(a, c))
