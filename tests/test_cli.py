"""The sinternet command line: help with defaults, pack, one-line errors, report hook, pipeline."""

from __future__ import annotations

import json

import numpy as np
import pytest
from runtools import frames, no_traceback, sinternet, thermo

from sinternet import cli

R50 = 40e-6  # the disc radius of the 50-disc presets


@pytest.mark.parametrize(
    "command,default",
    [
        ("pack", "default: paper500"),
        ("run", "--resume"),
        ("analyze", "default: 1.0"),
        ("pipeline", "default: 2"),
    ],
)
def test_help_shows_defaults(capsys, command, default):
    with pytest.raises(SystemExit) as exc:
        cli.main([command, "--help"])
    assert exc.value.code == 0
    assert default in capsys.readouterr().out


def test_top_level_help_lists_the_commands():
    out = sinternet("--help").stdout
    for command in ("pack", "run", "analyze", "pipeline", "report"):
        assert command in out


def test_pack_writes_data_and_metadata(tmp_path, capsys):
    out = tmp_path / "bench.data"
    assert cli.main(["pack", "--preset", "regular50", "--output", str(out)]) == 0
    text = capsys.readouterr().out
    assert "50 discs" in text and "contacts" in text
    assert out.exists() and out.with_suffix(".json").exists()
    meta = json.loads(out.with_suffix(".json").read_text())
    # the metadata against the data file, parsed here (columns id type diameter density x y z)
    lines = out.read_text().splitlines()
    start = lines.index("Atoms # sphere") + 2
    rows = np.array([[float(v) for v in ln.split()] for ln in lines[start : start + 50]])
    assert len(rows) == 50 and int(lines[2].split()[0]) == 50
    x, radius = rows[:, 4:6], rows[:, 2] / 2
    d = np.hypot(*(x[:, None, :] - x[None, :, :]).transpose(2, 0, 1))
    h = (radius[:, None] + radius[None, :] - d)[np.triu_indices(50, 1)]
    rp = R50  # equal discs: R_p = 2 R R / (R + R) = R
    assert meta["N"] == 50 and meta["method"] == "regular"
    assert meta["radii"]["mean"] == pytest.approx(R50, rel=1e-12) and meta["radii"]["std"] == 0
    assert meta["contacts"] == int(np.sum(h > 0))
    assert meta["mean_coordination"] == pytest.approx(2 * np.sum(h > 0) / 50, rel=1e-12)
    assert meta["area_fraction"] == pytest.approx(50 * R50**2 / (320e-6) ** 2, rel=1e-12)
    # every contact starts at the preset's overlap h0 = 1e-3 R (to the data file's digits)
    assert meta["h0_over_R"] == pytest.approx(1e-3, rel=1e-12)
    assert meta["overlap_over_Rp"]["min"] == pytest.approx(float(h[h > 0].min() / rp), rel=1e-6)
    assert meta["overlap_over_Rp"]["max"] == pytest.approx(float(h[h > 0].max() / rp), rel=1e-6)


@pytest.mark.parametrize(
    "argv,message",
    [
        (["run"], "give CONFIG.toml and --output DIR"),
        (["run", "--resume", "/nonexistent/run"], "not a sinternet run directory"),
        (["analyze", "/nonexistent/run", "--output", "x.h5"], "run directory not found"),
        (["pack", "--n", "0", "--output", "x.data"], "must be >= 1"),
        (
            ["pack", "--diameter", "1e-3", "--area-fraction", "0.5", "--output", "x.data"],
            "not allowed with argument",
        ),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_user_errors_are_one_line(capsys, argv, message):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("sinternet: error: ") and err.count("\n") == 1 and message in err


def test_errors_from_the_command_have_no_traceback(tmp_path):
    proc = sinternet("run", "--resume", tmp_path, check=False)
    assert proc.returncode == 2 and no_traceback(proc.stderr)
    assert proc.stderr.count("\n") == 1


def test_report_unknown_study_is_a_one_line_error(capsys):
    assert cli.main(["report", "anything"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("sinternet: error: unknown study 'anything'") and "\n" not in err
    assert "work_precision" in err  # it names the studies there are


def check_pipeline_outputs(out, tend: float, frames_: int, integrator: str) -> dict:
    """The outputs of a finished pipeline, checked against each other: the summary against
    thermo.dat, the dumps against the HDF5 analysis, and the HDF5 contacts against the contacts
    recomputed here from the dumped positions.  Returns the summary."""
    from sinternet.store import read_frame, read_series

    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "complete" and s["integrator"] == integrator and s["ranks"] == 2
    assert s["simulated_time"] == pytest.approx(tend, rel=1e-12)
    for name in ("packing.data", "packing.json", "input.toml", "config.toml", "log.lammps"):
        assert (out / name).exists(), name
    # thermo.dat has a line every dump_every steps of the run the summary describes, in time
    th = thermo(out)
    assert list(th[:, 0]) == list(range(0, s["steps"] + 1, s["dump_every"]))
    assert np.all(np.diff(th[:, 1]) > 0) and th[-1, 1] <= tend * (1 + 1e-12)
    atoms, contacts = frames(out / "atoms.dump"), frames(out / "contacts.dump")
    steps = [f[0] for f in atoms]
    assert len(steps) == frames_ + 1 == s["frames"] and steps[0] == 0
    assert steps[-1] == s["steps"] and [f[0] for f in contacts] == steps
    # the analysis holds every dump frame, with the dumped positions, and ends at tend
    series = read_series(out / "network.h5")
    assert list(series["step"]) == steps
    assert series["time"][-1] == pytest.approx(tend, rel=1e-12)
    for k in (0, len(steps) // 2, len(steps) - 1):
        step, rows, cols = atoms[k]
        order = np.argsort(rows[:, cols.index("id")])
        x = rows[order][:, [cols.index("x"), cols.index("y")]]
        radius = rows[order][:, cols.index("radius")]
        fr = read_frame(out / "network.h5", k)
        assert fr["step"] == step
        # (the per-atom reader, MDAnalysis, keeps positions in float32: measured 6e-11 m)
        np.testing.assert_allclose(fr["pos"], x, rtol=0, atol=1e-5 * R50)
        # contacts recomputed from the positions (h = R_i + R_j - r > 0): the analysis's and
        # the contact dump's, except pairs within the dump's 10 digits of touching
        d = np.hypot(*(x[:, None, :] - x[None, :, :]).transpose(2, 0, 1))
        h = radius[:, None] + radius[None, :] - d
        i, j = np.triu_indices(len(x), 1)
        ids = np.sort(rows[:, cols.index("id")]).astype(int)
        touching = {(ids[a], ids[b]) for a, b in zip(i, j) if h[a, b] > 1e-8 * R50}
        marginal = {(ids[a], ids[b]) for a, b in zip(i, j) if abs(h[a, b]) <= 1e-8 * R50}
        got = set(zip(fr["contacts"]["id1"].tolist(), fr["contacts"]["id2"].tolist()))
        crow, ccols = contacts[k][1], contacts[k][2]
        dumped = {
            tuple(sorted((int(a), int(b))))
            for a, b in crow[:, [ccols.index("id1"), ccols.index("id2")]]
        }
        assert got - marginal == touching and dumped - marginal == touching, step
    return s


def test_pipeline_small(tmp_path):
    """The make-run pipeline end to end on the 50-disc benchmark (pack, 2-rank run, analyze,
    refine), its outputs checked against each other."""
    pytest.importorskip("sinternet.analyze")
    out = tmp_path / "pipe"
    proc = sinternet(
        "pipeline",
        "--output",
        out,
        "--preset",
        "random50",
        "--tend",
        "3000",
        "--frames",
        "10",
        "--np",
        "2",
    )
    assert "pipeline done" in proc.stdout
    s = check_pipeline_outputs(out, 3000.0, 10, "explicit")
    # dt = 1 s: 3000 steps, a frame every 300
    assert s["steps"] == 3000 and s["mass_mode"] == "auto"
    assert [f[0] for f in frames(out / "atoms.dump")] == list(range(0, 3001, 300))
    # step 4: the dense re-runs around events; each window's dense dumps pass through the
    # coarse frames inside it, where they give the coarse run's positions again
    assert "[4/4] refine" in proc.stdout
    index = json.loads((out / "events" / "index.json").read_text())
    assert index["events"], "no event refined"
    coarse = {f[0]: f for f in frames(out / "atoms.dump")}
    for e in index["events"]:
        t0, t1 = e["window_times"]
        assert 0 <= t0 < t1 <= 3000.0
        dense = frames(out / "events" / e["name"] / "atoms.dump")
        assert len(dense) == e["dense_frames"] > 2
        common = [f for f in dense if f[0] in coarse]
        assert len(common) >= 2, e["name"]
        for step, rows, _cols in common:
            ref = coarse[step][1]
            dx = np.abs(rows[:, 2:4] - ref[:, 2:4]).max()
            # (read_restart re-evaluates the viscous forces: measured 3.3e-8 R)
            assert dx <= 1e-7 * R50, (e["name"], step, dx / R50)
    # a second call reuses the finished run
    proc = sinternet(
        "pipeline",
        "--output",
        out,
        "--preset",
        "random50",
        "--tend",
        "3000",
        "--frames",
        "10",
        "--np",
        "2",
        "--no-refine",
    )
    assert "reusing the finished run" in proc.stdout and "refine: skipped" in proc.stdout


def test_pipeline_overdamped(tmp_path):
    """sinternet pipeline --integrator overdamped end to end (2 ranks, adaptive steps): the run
    lands on tend, the frames are evenly spaced in time, the analysis matches the dumps."""
    out = tmp_path / "od"
    proc = sinternet(
        "pipeline",
        "--output",
        out,
        "--preset",
        "random50",
        "--tend",
        "3000",
        "--frames",
        "6",
        "--np",
        "2",
        "--integrator",
        "overdamped",
        "--no-refine",
    )
    assert "pipeline done" in proc.stdout and "refine: skipped" in proc.stdout
    s = check_pipeline_outputs(out, 3000.0, 6, "overdamped")
    from sinternet.store import read_series

    series = read_series(out / "network.h5")
    np.testing.assert_allclose(series["time"], np.arange(7) * 500.0, rtol=1e-12, atol=1e-9)
    # adaptive: far fewer steps than dt = 1 s would take
    assert s["steps"] < 3000
