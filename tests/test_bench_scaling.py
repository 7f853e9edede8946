"""workflows/bench_scaling.py --fast: 150 and 400 discs to 1e3 s on 1 rank, every case; the
numbers it reports are checked against the logs and against independent answers."""

from __future__ import annotations

import json

import numpy as np
import pytest
from runtools import load_workflow


@pytest.fixture(scope="module")
def fast(tmp_path_factory):
    out = tmp_path_factory.mktemp("scaling") / "scaling.json"
    bench = load_workflow("bench_scaling")
    res = bench.main(
        [
            "--fast",
            "--cases",
            "driver,positions,implicit,explicit,reference,reference_check",
            "--output",
            str(out),
        ]
    )
    return bench, res, out


def rows_of(res, case):
    return {r["n"]: r for r in res["rows"] if r["case"] == case}


def test_outputs_written(fast):
    _, res, out = fast
    assert json.loads(out.read_text())["rows"] == json.loads(json.dumps(res["rows"]))
    assert out.with_name(out.stem + "_cost.png").stat().st_size > 1000
    md = out.with_suffix(".md").read_text()
    # one table row per case run (6 cases x 2 sizes)
    assert (
        sum(1 for ln in md.splitlines() if ln.startswith("| 150 ") or ln.startswith("| 400 ")) == 12
    )


def test_every_run_reaches_the_end_time(fast):
    _, res, _ = fast
    for r in res["rows"]:
        assert r["time"] == pytest.approx(1e3, rel=1e-9)
    # explicit: exactly t / dt = 1e3 / 0.5 steps
    for r in rows_of(res, "explicit").values():
        assert r["steps"] == 2000


def test_steps_and_limits_match_the_log(fast):
    _, res, _ = fast
    for r in res["rows"]:
        if r["case"] == "explicit":
            continue
        # the last thermo row (every step) is the final step, and every step has one limit
        assert r["logged_steps"] == r["steps"]
        assert sum(r["limit_counts"].values()) == r["steps"]
        assert r["cg_per_step"] == pytest.approx(r["cg_iterations"] / r["steps"])
        assert r["steps_per_simulated_s"] == pytest.approx(r["steps"] / 1e3)
        assert r["wall_per_disc_per_simulated_s"] == pytest.approx(
            r["loop_seconds"] / (r["n"] * 1e3)
        )


def test_passes_and_rounds_are_those_of_the_young_contacts(fast):
    """The passes, rounds for closing gaps and retried steps per step come from the young
    contacts' Newton passes: none without young contacts, and with them (the implicit case:
    every growing contact young) at least one pass per step; a pass is a CG solve that starts
    above tol, so the CG iterations are at least the passes."""
    _, res, _ = fast
    for r in res["rows"]:
        if r["case"] == "explicit":
            assert "passes_per_step" not in r
            continue
        counts = (r["passes_per_step"], r["gap_rounds_per_step"], r["retries_per_step"])
        if r["case"] == "implicit":
            assert counts[0] >= 1.0
            assert r["cg_per_step"] >= counts[0]
        else:
            assert counts == (0.0, 0.0, 0.0)


def test_reference_is_converged_and_orders_the_settings(fast):
    """Finer settings land closer to the reference: its check (twice its step control), then
    the driver's setting, then the positions setting; and finer settings take more steps."""
    _, res, _ = fast
    for n in (150, 400):
        err = {c: rows_of(res, c)[n]["error"] for c in ("reference_check", "driver", "positions")}
        rms = [
            err[c]["rms_dx_over_rms_displacement"]
            for c in ("reference_check", "driver", "positions")
        ]
        assert rms[0] < rms[1] < rms[2]
        assert err["reference_check"]["max_dx_over_R"] < 1e-3
        assert (
            rows_of(res, "reference")[n]["steps"]
            > rows_of(res, "reference_check")[n]["steps"]
            > rows_of(res, "driver")[n]["steps"]
            > rows_of(res, "positions")[n]["steps"]
        )


def test_derived_ratios_are_the_rows_ratios(fast):
    _, res, _ = fast
    by = {(r["n"], r["case"]): r for r in res["rows"]}
    for w in res["derived"]["wall_over_explicit"]:
        assert w["ratio"] == pytest.approx(
            by[(w["n"], w["case"])]["loop_seconds"] / by[(w["n"], "explicit")]["loop_seconds"]
        )
    ratios = {w["case"]: w["ratio"] for w in res["derived"]["steps_over_smallest"]}
    assert ratios["positions"] == pytest.approx(
        by[(400, "positions")]["steps"] / by[(150, "positions")]["steps"]
    )


def test_displacement_is_the_reference_against_the_packing(fast):
    bench, res, _ = fast
    x, _ = bench.packing(150)
    ref = rows_of(res, "reference")[150]
    # the sintering layer shrinks: every run moves the discs by a fraction of R, not more
    assert 1e-4 < ref["rms_displacement_over_R"] < 0.1
    assert len(x) == 150


def test_bad_case_name_is_a_clear_error(capsys):
    with pytest.raises(SystemExit) as exc:
        load_workflow("bench_scaling").main(["--cases", "nonsense"])
    assert exc.value.code != 0
    assert "unknown case(s) nonsense" in capsys.readouterr().err


def test_packing_cache_round_trip(tmp_path):
    bench = load_workflow("bench_scaling")
    x1, r1 = bench.packing(60, seed=3, cache=tmp_path)
    assert len(list(tmp_path.glob("*.npz"))) == 1
    x2, r2 = bench.packing(60, seed=3, cache=tmp_path)
    np.testing.assert_array_equal(x1, x2)
    np.testing.assert_array_equal(r1, r2)
    # the paper's area fraction, the circle grown with sqrt(N)
    from sinternet.packing import random_packing

    p = random_packing(n=60, area_fraction=0.8, seed=3)
    np.testing.assert_allclose(x1, np.asarray(p.positions)[:, :2])


def test_a_failing_case_is_recorded_and_the_rest_kept(tmp_path):
    """A case that LAMMPS stops (here a CG allowed 1 iteration) is listed under "failed" with
    the fix's error line, in the JSON and the table; the other cases' rows are all there."""
    bench = load_workflow("bench_scaling")
    out = tmp_path / "s.json"
    res = bench.main(
        ["--sizes", "150", "--tends", "100", "--cases", "driver,starved",
         "--extra", "starved=tol 1e-10 maxiter 1", "--output", str(out)]
    )  # fmt: skip
    assert [r["case"] for r in res["rows"]] == ["driver"]
    (f,) = res["failed"]
    assert f["case"] == "starved" and f["n"] == 150 and "CG did not converge" in f["error"]
    saved = json.loads(out.read_text())
    assert saved["failed"] == res["failed"] and len(saved["rows"]) == 1
    assert "Cases that LAMMPS stopped" in out.with_suffix(".md").read_text()


def test_perturbed_reference_is_the_noise_floor(tmp_path):
    """--perturb EPS runs the reference once more on the layer moved by EPS R: on a small layer
    the model is continuous, so a 1e-12 R move changes the end state by a tiny, non-zero
    amount (the floor below which differences between settings mean nothing)."""
    bench = load_workflow("bench_scaling")
    res = bench.main(
        ["--sizes", "150", "--tends", "100", "--cases", "reference", "--perturb", "1e-12",
         "--output", str(tmp_path / "p.json")]
    )  # fmt: skip
    (row,) = [r for r in res["rows"] if r["case"] == "reference_perturbed"]
    e = row["error"]
    assert 0.0 < e["max_dx_over_R"] < 1e-6
    assert e["median_dx_over_R"] <= e["p90_dx_over_R"] <= e["p99_dx_over_R"] <= e["max_dx_over_R"]
    assert e["discs_over_0.01R"] == 0
    assert "| reference_perturbed |" in (tmp_path / "p.md").read_text()


def test_skin_reaches_the_input_and_must_be_positive(capsys):
    """--skin S: the cases' neighbor skin is S R (in.sinter's 0.25; the default 0.1), and a
    skin that is not positive is a one-line error."""
    bench = load_workflow("bench_scaling")
    for skin in (0.1, 0.25):
        text = bench.case_script(bench.CASES["implicit"], 1e3, skin)
        assert f"neighbor {skin * bench.R!r} bin" in text
        assert "gaps implicit" in text
    with pytest.raises(SystemExit) as exc:
        bench.main(["--skin", "0"])
    assert exc.value.code != 0
    assert "--skin 0.0: the neighbor skin must be > 0" in capsys.readouterr().err


def test_repeats_give_the_median_and_the_speedup_of_each_pair(tmp_path, capsys):
    """--repeat K runs each case K times, the rank counts interleaved: the row's loop time is
    the median of the K runs, which agree on steps and CG iterations (one layer, one setting),
    and the 2-rank speed-up is listed per repeat next to the ratio of the medians."""
    bench = load_workflow("bench_scaling")
    res = bench.main(
        ["--sizes", "150", "--tends", "100", "--cases", "driver", "--ranks", "1", "2",
         "--repeat", "3", "--output", str(tmp_path / "r.json")]
    )  # fmt: skip
    rows = {r["ranks"]: r for r in res["rows"]}
    for r in rows.values():
        assert len(r["loop_seconds_runs"]) == 3
        assert r["loop_seconds"] == sorted(r["loop_seconds_runs"])[1]
        assert "repeats_differ" not in r
    (w,) = res["derived"]["speedup_2_ranks"]
    assert w["speedup"] == pytest.approx(rows[1]["loop_seconds"] / rows[2]["loop_seconds"])
    pairs = zip(rows[1]["loop_seconds_runs"], rows[2]["loop_seconds_runs"])
    assert w["speedup_runs"] == pytest.approx([a / b for a, b in pairs])
    assert "(medians; the repeats: " in (tmp_path / "r.md").read_text()
    with pytest.raises(SystemExit) as exc:
        bench.main(["--repeat", "0"])
    assert exc.value.code != 0
    assert "--repeat 0: give at least 1 run per case" in capsys.readouterr().err
