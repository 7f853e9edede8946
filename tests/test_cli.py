"""The sinternet command line: help with defaults, pack, one-line errors, report hook, pipeline."""

from __future__ import annotations

import json

import pytest

from runtools import no_traceback, sinternet
from sinternet import cli


@pytest.mark.parametrize("command,default", [
    ("pack", "default: paper500"), ("run", "--resume"), ("analyze", "default: 1.0"),
    ("pipeline", "default: 2"),
])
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
    assert meta  # the packing's own metadata (seed, N, radii, contacts, coordination)


@pytest.mark.parametrize("argv,message", [
    (["run"], "give CONFIG.toml and --output DIR"),
    (["run", "--resume", "/nonexistent/run"], "not a sinternet run directory"),
    (["analyze", "/nonexistent/run", "--output", "x.h5"], "run directory not found"),
    (["pack", "--n", "0", "--output", "x.data"], "must be >= 1"),
    (["pack", "--diameter", "1e-3", "--area-fraction", "0.5", "--output", "x.data"],
     "not allowed with argument"),
    (["frobnicate"], "invalid choice"),
])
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


def test_pipeline_small(tmp_path):
    """The make-run pipeline end to end on the 50-disc benchmark (pack, 2-rank run, analyze)."""
    pytest.importorskip("sinternet.analyze")
    out = tmp_path / "pipe"
    proc = sinternet("pipeline", "--output", out, "--preset", "random50", "--tend", "3000",
                     "--frames", "10", "--np", "2")
    assert "pipeline done" in proc.stdout
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "complete" and s["ranks"] == 2 and s["mass_mode"] == "auto"
    assert (out / "network.h5").exists()
    for name in ("packing.data", "packing.json", "input.toml", "config.toml", "atoms.dump",
                 "contacts.dump", "thermo.dat", "log.lammps"):
        assert (out / name).exists(), name
    # step 4: the dense re-runs around events, with their index and figures
    assert "[4/4] refine" in proc.stdout
    index = json.loads((out / "events" / "index.json").read_text())
    assert index["events"], "no event refined"
    assert all((out / "events" / e["name"]).is_dir() for e in index["events"])
    # a second call reuses the finished run
    proc = sinternet("pipeline", "--output", out, "--preset", "random50", "--tend", "3000",
                     "--frames", "10", "--np", "2", "--no-refine")
    assert "reusing the finished run" in proc.stdout and "refine: skipped" in proc.stdout
