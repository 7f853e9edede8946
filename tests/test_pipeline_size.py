"""sinternet pipeline --n N (make run N=...): a random layer of N discs at the preset's area
fraction, the circle grown with sqrt(N) (issue #11, item 5)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from sinternet import cli
from sinternet.packing import PRESETS


def test_pipeline_packing_keeps_the_area_fraction():
    assert cli.pipeline_packing("paper500") == {}
    opts = cli.pipeline_packing("paper500", 32000)
    # the paper's layer: 500 discs of 127 um in a circle of 6.35 mm
    assert opts["n"] == 32000 and opts["area_fraction"] == pytest.approx(
        500 * 127e-6**2 / (0.5 * 6.35e-3) ** 2
    )
    assert opts["area_fraction"] == pytest.approx(0.80, abs=1e-9)
    p = PRESETS["random50"]
    assert cli.pipeline_packing("random50", 60)["area_fraction"] == pytest.approx(
        p["n"] * p["radius"] ** 2 / (0.5 * p["circle_diameter"]) ** 2
    )


def test_pipeline_config_names_the_size():
    text = cli.pipeline_config(1e4, 10, "paper500", 1, "overdamped", 8000)
    assert "a layer of 8000 discs" in text and "n 8000 (area fraction 0.8)" in text
    assert 'integrator = "overdamped"' in text
    # without --n: the paper's case, as before
    assert "the paper's layer" in cli.pipeline_config(1e4, 10)
    assert cli.pipeline_config(1e4, 10) != cli.pipeline_config(1e4, 10, n=500)
    # the fix's step rule unless told (make run N=... asks for implicit events)
    assert 'od_events = "step"' in text
    assert 'od_events = "implicit"' in cli.pipeline_config(
        1e4, 10, integrator="overdamped", n=8000, od_events="implicit"
    )
    assert "od_events" not in cli.pipeline_config(1e4, 10, n=8000)  # (explicit DEM)
    # the CG tolerance only when asked for (--od-tol)
    assert "od_tol" not in text
    assert "od_tol = 1e-08" in cli.pipeline_config(1e4, 10, integrator="overdamped", od_tol=1e-8)
    # the preconditioner only when it is not the default (--od-precond)
    assert "od_precond" not in text
    assert 'od_precond = "factor"' in cli.pipeline_config(
        1e4, 10, integrator="overdamped", od_precond="factor"
    )


@pytest.mark.parametrize("tol,precond,ranks", [(1e-6, "globalmass", 1), (1e-8, "factor", 2)])
def test_pipeline_n_end_to_end(tmp_path, tol, precond, ranks):
    """60 discs at random50's area fraction through pack, run (overdamped) and analyse: the
    packing has 60 discs in a circle sqrt(60/50) times the preset's; the run takes --od-tol
    and --od-precond (the factor on 2 ranks), and its end-of-run check checks that solver."""
    pytest.importorskip("sinternet.analyze")
    out = tmp_path / "pipe"
    cmd = [
        sys.executable,
        "-m",
        "sinternet.cli",
        "pipeline",
        "--output",
        str(out),
        "--preset",
        "random50",
        "--n",
        "60",
        "--tend",
        "200",
        "--frames",
        "2",
        "--np",
        str(ranks),
        "--integrator",
        "overdamped",
        "--od-tol",
        repr(tol),
        "--od-precond",
        precond,
        "--no-refine",
        "--quiet",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    # the run took --od-tol, and its end-of-run check checked that tol
    summaries = list(out.rglob("summary.json"))
    checks = [json.loads(p.read_text()).get("solve_check") for p in summaries]
    assert [(c["tol"], c["precond"]) for c in checks if c] == [(tol, precond)]
    assert checks[0]["resolved"]
    meta = json.loads((out / "packing.json").read_text())
    assert meta.get("N", meta.get("n")) == 60
    diameter = PRESETS["random50"]["circle_diameter"] * math.sqrt(60 / 50)
    assert any(abs(v - diameter) < 1e-9 * diameter for v in _numbers(meta))
    assert json.loads((out / "pack.json").read_text()) == {"preset": "random50", "seed": 0, "n": 60}
    assert (out / "network.h5").exists()


def _numbers(obj):
    if isinstance(obj, dict):
        for v in obj.values():
            yield from _numbers(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from _numbers(v)
    elif isinstance(obj, (int, float)) and not isinstance(obj, bool):
        yield float(obj)


def test_pack_n_keeps_the_presets_area_fraction(tmp_path):
    """sinternet pack --n N alone: N discs at the preset's area fraction (random50: 50 discs of
    40 um in a circle of 0.64 mm, 0.78125), the circle grown with sqrt(N); --diameter keeps the
    preset's circle (and so refuses 200 discs in it: above the densest random packing)."""
    import json

    from sinternet.packing import PRESETS

    p = PRESETS["random50"]
    expect = p["n"] * p["radius"] ** 2 / (0.5 * p["circle_diameter"]) ** 2
    assert cli.main(["pack", "--preset", "random50", "--n", "200", "--output",
                     str(tmp_path / "p.data")]) == 0  # fmt: skip
    meta = json.loads((tmp_path / "p.json").read_text())
    assert meta["area_fraction"] == pytest.approx(expect, rel=1e-12)
    assert meta["circle_diameter"] == pytest.approx(p["circle_diameter"] * 2.0, rel=1e-12)
    assert cli.main(["pack", "--preset", "random50", "--n", "200", "--diameter",
                     str(p["circle_diameter"]), "--output", str(tmp_path / "q.data")]) == 2  # fmt: skip
