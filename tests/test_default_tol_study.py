"""workflows/default_tol_study.py: the default-tol study's table and counts, on a fresh run
(--fast: one 150-disc layer to 1e3 s) and on hand-made benchmark outputs."""

from __future__ import annotations

import json

import pytest
from runtools import load_workflow


def test_fast_run_compares_both_tols_with_the_reference(tmp_path):
    """Both tols are measured against the tol 1e-8 run of the same layer: the tighter one is
    closer to it, and costs more CG iterations; the outputs are written."""
    out = tmp_path / "study.json"
    res = load_workflow("default_tol_study").main(
        ["--fast", "--work", str(tmp_path / "runs"), "--output", str(out)]
    )
    (row,) = res["rows"]
    assert (row["n"], row["seed"], row["tend_s"]) == (150, 1, 1e3)
    loose, tight = row["0.0001"], row["1e-05"]
    assert 0 < tight["rms"] < loose["rms"]
    cg = row["cg_per_step"]
    assert cg["0.0001"] < cg["1e-05"] < cg["1e-08"]
    assert json.loads(out.read_text())["rows"] == json.loads(json.dumps(res["rows"]))
    assert "| 150 | 1 | 1000 |" in out.with_suffix(".md").read_text()


def _bench(n: int, seed: int, errors: dict | None) -> dict:
    """A bench_scaling output with the cases' RMS / max errors (None: the reference failed)."""
    rows = []
    for case in ("implicit", "tol5", "reference"):
        if errors is None and case == "reference":
            continue
        rms, mx = errors[case] if errors and case in errors else (0.0, 0.0)
        error = {
            "rms_dx_over_rms_displacement": rms,
            "max_dx_over_R": mx,
            "discs_over_0.01R": int(mx > 0.01),
        }
        rows.append({"case": case, "n": n, "tend_s": 1e4, "cg_per_step": 1.0, "error": error})
    failed = [] if errors else [{"case": "reference", "error": "ERROR: rounding"}]
    return {"seed": seed, "rows": rows, "failed": failed}


def test_counts_follow_the_goal():
    """A layer is beyond the goal when its RMS exceeds 1 % or its max 0.01 R; a layer whose
    reference failed is named and left out of the counts."""
    study = load_workflow("default_tol_study")
    benches = [
        _bench(500, 1, {"implicit": (0.02, 0.001), "tol5": (0.005, 0.001)}),  # RMS
        _bench(500, 2, {"implicit": (0.005, 0.02), "tol5": (0.001, 0.009)}),  # max
        _bench(500, 3, {"implicit": (0.004, 0.001), "tol5": (0.001, 0.001)}),
        _bench(500, 4, None),
    ]
    rows = [study.layer_row(b) for b in benches]
    assert study.summary(rows) == {"500": {"0.0001": [3, 2], "1e-05": [3, 0]}}
    assert "reference failed: ERROR: rounding" in study.table(rows)
    assert [r["0.0001"]["within_goal"] for r in rows[:3]] == [False, False, True]


@pytest.mark.parametrize("missing", ["implicit", "tol5"])
def test_a_missing_case_is_an_error(missing):
    study = load_workflow("default_tol_study")
    bench = _bench(500, 1, {"implicit": (0.0, 0.0), "tol5": (0.0, 0.0)})
    bench["rows"] = [r for r in bench["rows"] if r["case"] != missing]
    with pytest.raises(ValueError, match=f"no {missing} row"):
        study.layer_row(bench)
