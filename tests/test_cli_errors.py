"""The command line's error paths and warnings, as a user reaches them, and the overdamped
pipeline end to end (its outputs checked against each other and against the positions)."""

from __future__ import annotations

import json

import dumpfactory
import numpy as np
import pytest
from runtools import frames, no_traceback, sinternet, write_config, write_preset

from sinternet import cli

MASS = 6e7  # kg: stable for the 50-disc benchmark at dt = 1 s up to t ~ 1e4 s


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return write_preset("random50", tmp_path_factory.mktemp("cli_err") / "random50.data")


def one_line_error(capsys, argv, *parts):
    """``sinternet ARGV`` (in process) exits 2 with one line ``sinternet: error: ...`` that
    holds every one of ``parts``; returns that line."""
    assert cli.main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("sinternet: error: ") and err.count("\n") == 1, err
    for part in parts:
        assert part in err, (part, err)
    return err


# ---------------------------------------------------------------------------------- run


@pytest.mark.parametrize(
    "extra", [["CONFIG"], ["--output", "OUT"], ["--force"], ["CONFIG", "--output", "OUT"]]
)
def test_resume_takes_no_config_output_or_force(capsys, tmp_path, data, extra):
    cfg = write_config(tmp_path / "c.toml", data, tend=10.0, mass=MASS)
    argv = ["run", "--resume", tmp_path / "run"]
    argv += [{"CONFIG": cfg, "OUT": tmp_path / "out"}.get(a, a) for a in extra]
    one_line_error(capsys, argv, "--resume DIR takes no config, --output or --force")
    # refused before anything is written
    assert not (tmp_path / "out").exists() and not (tmp_path / "run").exists()


def test_tend_without_resume_is_refused(capsys, tmp_path, data):
    cfg = write_config(tmp_path / "c.toml", data, tend=10.0, mass=MASS)
    one_line_error(
        capsys,
        ["run", cfg, "--output", tmp_path / "out", "--tend", "20"],
        "--tend goes with --resume",
        "run.tend in the config",
    )
    assert not (tmp_path / "out").exists()


def test_existing_run_needs_force_and_force_replaces_it(capsys, tmp_path, data):
    out = tmp_path / "run"
    first = write_config(tmp_path / "a.toml", data, tend=40.0, mass=MASS, frames=2)
    assert cli.main(["run", str(first), "--output", str(out), "--quiet"]) == 0
    capsys.readouterr()
    s = json.loads((out / "summary.json").read_text())
    assert (s["status"], s["steps"]) == ("complete", 40)
    dump = (out / "atoms.dump").read_bytes()
    # a second run into the same directory is refused, naming both ways out
    second = write_config(tmp_path / "b.toml", data, tend=60.0, mass=MASS, frames=3)
    one_line_error(
        capsys, ["run", second, "--output", out, "--quiet"], f"--resume {out}", "--force"
    )
    assert (out / "atoms.dump").read_bytes() == dump  # untouched
    # --force replaces it: the new run's steps, frames and dumps, nothing of the old one
    assert cli.main(["run", str(second), "--output", str(out), "--quiet", "--force"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert (s["status"], s["steps"], s["frames"]) == ("complete", 60, 4)
    steps = [f[0] for f in frames(out / "atoms.dump")]
    assert steps == [0, 20, 40, 60]
    assert [f[0] for f in frames(out / "contacts.dump")] == steps


# ------------------------------------------------------------------------------ refine


def test_refine_under_mpiexec_is_one_error_line(tmp_path):
    proc = sinternet("refine", tmp_path, np_=2, check=False)
    assert proc.returncode != 0 and no_traceback(proc.stderr)
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("sinternet:")]
    # printed once (rank 0), naming the way to run it
    assert lines == [
        "sinternet: error: run 'sinternet refine' without mpiexec; --np N runs each "
        "window on N ranks"
    ], proc.stderr


# ---------------------------------------------------------------------------- pipeline


def test_pipeline_whose_run_fails_is_one_error_line(tmp_path):
    # LAMMPS splits words: sinternet run refuses an output path with a space, so the pipeline's
    # run step fails after the pack step; the pipeline names the exit status and the folder
    out = tmp_path / "with space"
    proc = sinternet(
        "pipeline",
        "--output",
        out,
        "--preset",
        "random50",
        "--tend",
        "100",
        "--frames",
        "2",
        "--np",
        "1",
        "--no-refine",
        check=False,
    )
    assert proc.returncode == 2 and no_traceback(proc.stderr)
    assert "[2/4] run:" in proc.stdout and "[3/4]" not in proc.stdout
    errors = [ln for ln in proc.stderr.splitlines() if ln.startswith("sinternet: error: ")]
    assert len(errors) == 2, proc.stderr
    assert "may not contain spaces" in errors[0]  # the run's own message
    assert errors[1] == (
        f"sinternet: error: the run failed (exit status 2); its files are in {out}"
    )
    assert (out / "packing.data").exists() and not (out / "summary.json").exists()


# ---------------------------------------------------------------------------- warnings


def test_truncated_dump_warning_is_one_sinternet_line(tmp_path):
    """A killed run leaves a half-written last frame: sinternet analyze skips it and says so
    in its own format (no Python warning with a file name and a source line)."""
    R = 40e-6
    pos = dumpfactory.triangular_patch(4, 4, R, 1e-3 * R)
    pairs = dumpfactory.touching_pairs(pos, R)
    fr = [dumpfactory.frame(100 * k, pos, R, pairs, -np.ones(len(pairs))) for k in range(3)]
    a, c = dumpfactory.write_run(tmp_path / "run", fr)
    a.write_bytes(a.read_bytes()[: int(0.9 * len(a.read_bytes()))])
    proc = sinternet("analyze", tmp_path / "run", "--output", tmp_path / "n.h5", "--quiet")
    warn = [ln for ln in proc.stderr.splitlines() if "warning" in ln.lower()]
    assert warn == [
        "sinternet: warning: atoms.dump: last frame is truncated; skipped",
        "sinternet: warning: atoms.dump ends early (truncated); 1 trailing frame(s) "
        "of contacts.dump from step 200 skipped",
    ], proc.stderr
    assert "Warning:" not in proc.stderr and ".py:" not in proc.stderr
    from sinternet.store import read_series

    assert list(read_series(tmp_path / "n.h5")["step"]) == [0, 100]


def test_warnings_of_other_libraries_keep_their_format(capsys):
    seen = []
    show = cli._warning_printer(lambda *a: seen.append((str(a[0]), a[1], a[2])))
    show(UserWarning("x"), UserWarning, "/usr/lib/python3/site-packages/foo.py", 3)
    show(UserWarning("y"), UserWarning, cli.__file__, 3)
    assert seen == [("x", UserWarning, "/usr/lib/python3/site-packages/foo.py")]
    assert capsys.readouterr().err == "sinternet: warning: y\n"


@pytest.mark.parametrize(
    "args,message", [(["--od-precond", "factor"], "--od-precond goes with --integrator overdamped")]
)
def test_pipeline_od_precond_settings_it_cannot_run(tmp_path, args, message):
    proc = sinternet("pipeline", "--output", tmp_path / "p", *args, check=False)
    assert proc.returncode == 2 and no_traceback(proc.stderr)
    assert proc.stderr.count("\n") == 1 and message in proc.stderr, proc.stderr
    assert not (tmp_path / "p").exists()


def test_pipeline_od_tol_needs_the_overdamped_integrator(tmp_path):
    proc = sinternet("pipeline", "--output", tmp_path / "p", "--od-tol", "1e-8", check=False)
    assert proc.returncode == 2 and no_traceback(proc.stderr)
    assert proc.stderr.strip() == (
        "sinternet: error: sinternet pipeline: --od-tol goes with --integrator overdamped"
    )
    assert not (tmp_path / "p").exists()
