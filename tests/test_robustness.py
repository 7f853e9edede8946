"""The robustness study (sinternet_studies.robustness) in fast mode, checked on its values.

The fast study (a 60-disc layer, two seeds per integrator, equal and spread necks) runs once
into a temporary folder; the checks recompute its counts and statistics from the per-seed
records, compare a re-run of one seed, and read the packings and analysis files directly.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sinternet import packing, physics, store
from sinternet.errors import UserError
from sinternet_studies import claims
from sinternet_studies import robustness as rb

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("robust")
    res = rb.study_robustness(out, fast=True, log=lambda m: None)
    return out, res


def test_every_case_ran_and_was_measured(study):
    _, res = study
    st = rb.fast_settings()
    assert len(res["records"]) == sum(len(v) for v in st.seeds.values()) * len(st.necks)
    for r in res["records"]:
        assert r["status"] == "complete", r.get("error")
        keys = [c["key"] for c in r["claims"]]
        assert keys == [
            c.key for c in claims.CLAIMS if c.key.partition("@")[0] not in rb.EXCLUDED
        ] + [f"force@{t:g}" for t in st.force_times]
        assert all(c["class"] in (rb.HOLDS, rb.FAILS, rb.NOT_TESTED) for c in r["claims"])


def test_per_seed_verdicts_are_the_claims_table_of_that_run(study):
    out, res = study
    for r in res["records"][::3]:
        folder = rb.Case(
            r["seed"],
            {"default": rb.DEFAULT_NECKS, "spread": rb.SPREAD_NECKS}[r["necks"]],
            r["integrator"],
        ).folder(out / "robustness" / "runs")
        table = {row["key"]: row for row in claims.evaluate_claims(**{r["integrator"]: folder})}
        for c in r["claims"]:
            if c["key"].startswith("force@"):
                continue
            assert c["verdict"] == table[c["key"]][f"{r['integrator']}_verdict"]


def test_measures_sit_on_the_side_of_the_threshold_their_verdict_says(study):
    _, res = study
    checked = 0
    for r in res["records"]:
        for c in r["claims"]:
            base = c["key"].partition("@")[0]
            if c["class"] == rb.NOT_TESTED or base not in ("fig3", "fig4", "fig9", "force"):
                continue
            checked += 1
            if base == "fig3":  # a p-value: holds below alpha
                assert (c["measure"] < c["threshold"]) == (c["class"] == rb.HOLDS)
            else:
                assert (c["measure"] >= c["threshold"]) == (c["class"] == rb.HOLDS)
    assert checked >= 16


def test_k_of_n_recomputed_from_the_per_seed_records(study):
    _, res = study
    st = rb.fast_settings()
    assert res["table"]
    for row in res["table"]:
        sel = [
            r
            for r in res["records"]
            if r["necks"] == row["necks"] and r["integrator"] == row["integrator"]
        ]
        cls = [next(c["class"] for c in r["claims"] if c["key"] == row["key"]) for r in sel]
        assert row["n"] == len(st.seeds[row["integrator"]]) == len(sel)
        assert row["holds"] == cls.count(rb.HOLDS)
        assert row["fails"] == cls.count(rb.FAILS)
        assert row["holds"] + row["fails"] + row["not_tested"] == row["n"]
        assert row["verdict"] == f"holds in {row['holds']} of {row['n']} seeds"
        assert sorted(row["seeds_holding"]) == sorted(
            r["seed"] for r, c in zip(sel, cls) if c == rb.HOLDS
        )


def test_spread_statistics_match_numpy(study):
    _, res = study
    checked = 0
    for row in res["table"]:
        vals = [
            next(c["measure"] for c in r["claims"] if c["key"] == row["key"])
            for r in res["records"]
            if r["necks"] == row["necks"] and r["integrator"] == row["integrator"]
        ]
        v = np.array([x for x in vals if math.isfinite(x)])
        assert row["n_finite"] == len(v)
        if len(v):
            checked += 1
            assert row["median"] == pytest.approx(np.median(v), rel=1e-12, abs=1e-300)
            assert row["q25"] == pytest.approx(np.quantile(v, 0.25), rel=1e-12, abs=1e-300)
            assert row["q75"] == pytest.approx(np.quantile(v, 0.75), rel=1e-12, abs=1e-300)
            assert (row["min"], row["max"]) == (v.min(), v.max())
    assert checked >= 8  # the force rows at least, for every neck state and integrator


def test_spread_of_hand_values():
    s = rb.spread([3.0, float("nan"), 1.0, 2.0, 10.0, None])
    assert s == {"n_finite": 4, "median": 2.5, "q25": 1.75, "q75": 4.75, "min": 1.0, "max": 10.0}
    assert rb.spread([float("nan")])["n_finite"] == 0


def test_a_seed_run_twice_gives_the_same_verdicts(study, tmp_path):
    _, res = study
    st = rb.fast_settings()
    for integ in ("overdamped", "explicit"):
        case = rb.Case(1, rb.SPREAD_NECKS, integ)
        again = rb.run_case(case, st, tmp_path / "again", log=lambda m: None)
        first = next(
            r
            for r in res["records"]
            if r["seed"] == 1 and r["necks"] == "spread" and r["integrator"] == integ
        )
        assert [c["class"] for c in again["claims"]] == [c["class"] for c in first["claims"]]
        for a, b in zip(again["claims"], first["claims"]):
            assert a["measure"] == pytest.approx(b["measure"], rel=1e-9, nan_ok=True)


def test_finished_runs_are_reused(study):
    out, res = study
    runs = out / "robustness" / "runs"
    stamps = {
        p: p.stat().st_mtime_ns
        for name in ("run.json", rb.RUN_MEASURES_NAME, "network.h5")
        for p in runs.rglob(name)
    }
    assert len(stamps) == 3 * len(res["records"])
    said = []
    again = rb.study_robustness(out, fast=True, log=said.append)
    assert said == [] and all(r["wall_measures"] == 0 for r in again["records"])

    def strip(recs):
        return json.dumps([{k: v for k, v in r.items() if k != "wall_measures"} for r in recs])

    assert strip(again["records"]) == strip(res["records"])
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps


def test_the_spread_necks_are_the_ones_asked_for(study):
    out, _ = study
    st = rb.fast_settings()
    lo = rb.SPREAD_NECKS.h0_over_R / math.sqrt(rb.SPREAD_NECKS.h0_spread)
    hi = rb.SPREAD_NECKS.h0_over_R * math.sqrt(rb.SPREAD_NECKS.h0_spread)
    tol = packing.OVERLAP_BOUND  # the packer's documented tolerance on every overlap
    for necks, (a, b) in (
        (rb.DEFAULT_NECKS, ((1 - tol) * 1e-3, (1 + tol) * 1e-3)),
        (rb.SPREAD_NECKS, ((1 - tol) * lo, (1 + tol) * hi)),
    ):
        for seed in st.seeds["overdamped"]:
            folder = rb.Case(seed, necks, "overdamped").folder(out / "robustness" / "runs")
            meta = json.loads((folder / "packing.json").read_text())
            assert meta["N"] == st.n and meta["seed"] == seed
            ov = meta["overlap_over_Rp"]
            assert a <= ov["min"] and ov["max"] <= b
            if necks is rb.SPREAD_NECKS:  # the necks really spread (60 discs: most of S)
                assert ov["max"] / ov["min"] > 0.5 * rb.SPREAD_NECKS.h0_spread


def test_force_measures_from_the_analysis_file(study):
    out, res = study
    st = rb.fast_settings()
    rec = next(
        r for r in res["records"] if r["necks"] == "spread" and r["integrator"] == "overdamped"
    )
    h5 = (
        rb.Case(rec["seed"], rb.SPREAD_NECKS, "overdamped").folder(out / "robustness" / "runs")
        / "network.h5"
    )
    t = store.read_series(h5)["time"]
    for T in st.force_times:
        fr = store.read_frame(h5, int(np.argmin(np.abs(t - T))))
        n = np.asarray(fr["contacts"]["N_s"])
        f_s = physics.sintering_force(float(np.mean(fr["radius"])))  # equal discs: R_p = R
        assert rec["force"][f"mean_absN_Fs@{T:g}"] == pytest.approx(np.abs(n).mean() / f_s)
        assert rec["force"][f"max_absN_Fs@{T:g}"] == pytest.approx(np.abs(n).max() / f_s)
        row = next(c for c in rec["claims"] if c["key"] == f"force@{T:g}")
        assert row["class"] == (rb.HOLDS if np.abs(n).mean() / f_s >= 1e-3 else rb.FAILS)


def test_outputs_written(study):
    out, res = study
    md = Path(res["paths"]["md"]).read_text()
    for row in res["table"]:
        assert row["verdict"] in md
    assert Path(res["paths"]["png"]).stat().st_size > 10_000
    saved = json.loads(Path(res["paths"]["json"]).read_text())
    assert len(saved["records"]) == len(res["records"])
    assert "Robustness" in (out / "index.md").read_text()


def test_across_necks_by_hand():
    rows = [
        {"key": "k", "integrator": "explicit", "necks": "default", "holds": 3, "n": 3},
        {"key": "k", "integrator": "explicit", "necks": "spread", "holds": 0, "n": 3},
        {"key": "k", "integrator": "overdamped", "necks": "default", "holds": 1, "n": 3},
        {"key": "k", "integrator": "overdamped", "necks": "spread", "holds": 3, "n": 3},
        {"key": "j", "integrator": "explicit", "necks": "default", "holds": 2, "n": 2},
        {
            "key": "j",
            "integrator": "overdamped",
            "necks": "default",
            "holds": 0,
            "n": 2,
            "not_tested": 1,
        },
        {
            "key": "i",
            "integrator": "explicit",
            "necks": "default",
            "holds": 0,
            "n": 2,
            "not_tested": 2,
        },
    ]
    dep = rb.across_necks([{"not_tested": 0, **r} for r in rows])
    assert dep[("k", "explicit")] == "depends on the necks: holds with default only"
    assert dep[("k", "overdamped")] == "depends on the seed"
    assert dep[("j", "explicit")] == "holds in every seed and neck state"
    assert dep[("j", "overdamped")] == "holds in no seed"
    assert dep[("i", "explicit")] == "not tested in any seed"


@pytest.mark.parametrize(
    "kwargs, word",
    [
        ({"tend": -1.0}, "tend"),
        ({"np": 0}, "--np"),
        ({"n": 2}, "--n"),
        ({"seeds": {"explicit": (1, 1)}}, "distinct"),
        ({"necks": ()}, "neck state"),
        ({"necks": (rb.NeckState("s", 1e-3, 0.5),)}, "spread"),
    ],
)
def test_bad_settings_are_refused(kwargs, word):
    with pytest.raises(UserError, match=word):
        rb.Settings(**kwargs).check()


def test_workflow_refuses_bad_input_in_one_line(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "workflows" / "robustness.py"),
            "--fast",
            "--necks",
            "wide",
            "--output",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        env=os.environ.copy(),
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().startswith("sinternet: error: --necks")
    assert len(proc.stderr.strip().splitlines()) == 1
