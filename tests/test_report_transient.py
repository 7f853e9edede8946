"""Study ``transient`` (sinternet_studies.transient) in fast mode: its outputs checked for content.

The study runs once (a module fixture, a few seconds) into a temporary report folder.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import sinternet_studies as report
from sinternet import physics
from sinternet_studies import transient


@pytest.fixture(scope="module")
def out(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("report_transient")


@pytest.fixture(scope="module")
def tr(out):
    return report.study_transient(out, fast=True, log=lambda m: None)


def _runs(summary, integrator=None, series=None):
    return [
        q
        for q in summary["runs"]
        if (integrator is None or q["integrator"] == integrator)
        and (series is None or q.get("series") == series)
    ]


def test_universal_transient_is_the_inertia_free_growth_late_and_one_swing():
    u = report.universal_transient(tau_max=200.0)
    # y' + y^3/3 = tau: late, y -> (3 tau)^(1/3) and the force -> 0 (balanced)
    assert u["y"][-1] == pytest.approx(u["y_qs"][-1], rel=1e-3)
    assert abs(u["N"][-1]) < 1e-3 and u["N"][0] == pytest.approx(-1.0)
    # the neck stops accelerating (N = 0), then the force overshoots once, repulsive
    assert 0 < u["tau_release"] < u["tau_peak"] and 0.3 < u["N_peak"] < 1.0
    assert u["sign_changes"] == 1 and u["lag_max"] > 0


def test_inertial_scales_follow_the_derived_exponents():
    x, _ = report.three_discs()
    a = report.inertial_scales(report.closing_mode_mass(x, 1e4))
    b = report.inertial_scales(report.closing_mode_mass(x, 1e6))
    assert math.log(b["T"] / a["T"]) / math.log(100.0) == pytest.approx(0.6, rel=1e-9)
    assert math.log(b["H"] / a["H"]) / math.log(100.0) == pytest.approx(0.2, rel=1e-9)
    # the naive amin-floor time is far longer than the transient's time
    assert a["tau_floor"] > 10 * a["T"]


def test_three_discs_geometry():
    x, r = report.three_discs(gap_over_R=5e-3)
    R = r[0]
    assert 2 * R - np.linalg.norm(x[0] - x[1]) == pytest.approx(1e-3 * R, rel=1e-9)
    assert np.linalg.norm(x[0] - x[2]) - 2 * R == pytest.approx(5e-3 * R, rel=1e-9)


def test_explicit_deviation_shrinks_monotonically_with_mass(tr):
    rule = sorted(
        [q for q in _runs(tr, "explicit", "rule mass") if q["status"] == "ok"],
        key=lambda q: q["mass"],
    )
    assert len(rule) >= 3
    devs = [q["dev_max"] for q in rule]
    assert all(b > a for a, b in zip(devs, devs[1:])), devs
    # the lag scales as H ∝ m^(1/5) and the transient's times as T ∝ m^(3/5)
    assert 0.1 < tr["slopes"]["dev_max"] < 0.3
    for key in ("s_release", "s_peak", "decay"):
        assert 0.45 < tr["slopes"][key] < 0.75, key
    for q in rule:
        # the new neck starts under the full attraction, then N_s swings repulsive once
        assert q["N_min"] < -0.95 and q["N_peak"] > 0.3 and q["sign_changes"] == 1
        assert 0.7 < q["s_release_over_T"] / tr["universal"]["tau_release"] < 1.3
        # every run is stable by the bound of the old necks: the transient is inertia
        assert q["dt_over_bound_contact"] < 1.0 and q["dt_over_T"] < 0.1


def test_explicit_transient_is_set_by_mass_not_step(tr):
    fixed = next(q for q in _runs(tr, "explicit", "fixed mass"))
    same = next(q for q in _runs(tr, "explicit", "rule mass") if q["mass"] == fixed["mass"])
    assert fixed["dt"] < same["dt"] / 10
    assert fixed["dev_max"] == pytest.approx(same["dev_max"], rel=0.05)
    lighter = min(q["dev_max"] for q in _runs(tr, "explicit", "rule mass"))
    assert fixed["dev_max"] > 2 * lighter


def test_overdamped_has_no_overshoot_against_its_tighter_run(tr):
    ref, check = _runs(tr, "overdamped", "reference")
    explicit = min(q["dev_max"] for q in _runs(tr, "explicit") if q["status"] == "ok")
    for q in (ref, check):
        assert q["status"] == "ok"
        # balanced at every step: no force on the new contact beyond round-off
        assert q["N_abs_max"] < 1e-9
        # the two agree far better than the lightest explicit run does with either
        assert q["dev_max"] < 0.02 * explicit
    # the reference never runs ahead of the tighter run (no overshoot of the overlap)
    assert ref["lead_max"] <= 1e-3 * explicit
    assert tr["reference_check"]["dev_max"] == ref["dev_max"]


def test_transient_outputs(tr, out):
    d = out / "transient"
    for name in tr["figures"]:
        assert (d / name).stat().st_size > 10000
    summary = json.loads((d / "summary.json").read_text())
    assert summary["fast"] is True and len(summary["runs"]) == len(tr["runs"])
    rows = report.read_csv(d / "transient_runs.csv")
    assert [q["label"] for q in rows] == [q["label"] for q in tr["runs"]]
    traces = report.read_csv(d / "transient_traces.csv")
    labels = {q["label"] for q in traces}
    assert labels == {q["label"] for q in tr["runs"]}
    # N_s is recorded only while 1-3 touch
    for q in traces[:2000]:
        if q["h13"] <= 0:
            assert not isinstance(q["N13"], float) or math.isnan(q["N13"])
    text = (d / "section.md").read_text()
    assert "## The new-contact transient" in text and "transient_curves.png" in text
    rule = [q for q in _runs(tr, "explicit", "rule mass")]
    assert f"{tr['slopes']['dev_max']:.3g}" in text and "**yes**" in text
    assert f"{tr['universal']['N_peak']:.3g}" in text
    assert len(rule) == len(transient.MASS_DIVISORS[True])
    assert "New-contact transient" in (out / "index.md").read_text()


def test_free_chain_hinge_is_reported(tr):
    fc = tr["free_chain"]
    ex = [q for q in fc["rows"] if q["integrator"] == "explicit" and q["status"] == "ok"]
    gaps = [q["gap13_over_R"] for q in ex]
    # explicit DEM converges as the mass falls (differences shrink) ...
    assert abs(gaps[2] - gaps[1]) < abs(gaps[1] - gaps[0])
    # ... to a limit (extrapolated from the three lightest runs) that the overdamped fix takes:
    # it is closer to the limit than the lightest explicit run (measured: 2.0e-6 R against
    # 3.7e-6 R) and does not move with its step control (3.5e-7 R between adaptive 1e-2 and
    # 3e-3)
    lim, od = fc["explicit_limit_gap13_over_R"], fc["overdamped_gap13_over_R"]
    d2 = gaps[2] - gaps[1]
    assert lim == pytest.approx(
        gaps[2] + d2 * (d2 / (gaps[1] - gaps[0])) / (1 - d2 / (gaps[1] - gaps[0])), rel=1e-12
    )
    assert abs(od - lim) < abs(gaps[2] - lim) and abs(od - lim) < 3e-6
    assert fc["overdamped_change_with_A"] < 1e-6


def test_run_three_discs_detects_an_unstable_explicit_step():
    x, r = report.three_discs()
    R = r[0]
    c = physics.normal_viscosity(1e-3 * R, R)
    # bound 2 m / (z c) = 1e-3 s, run at 1 s
    tr_ = report.run_three_discs(
        x, r, integrator="explicit", mass=1e-3 * c, dt=1.0, window=10.0, t_max=50.0
    )
    assert tr_.status == "unstable" and tr_.message


def test_cli_runs_the_transient_study(tmp_path, monkeypatch):
    called = {}

    def fake(output, fast):
        called["args"] = (output, fast)
        return {}

    monkeypatch.setattr(report, "study_transient", fake)
    assert report.main(["transient", "--fast", "--output", str(tmp_path)]) == 0
    assert called["args"] == (str(tmp_path), True)
    assert "transient" in report.STUDIES
