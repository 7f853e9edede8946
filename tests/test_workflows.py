"""The studies of sinternet.report in fast mode: their outputs checked for content.

Each study runs once (module fixtures) into a temporary report folder; together they take
well under a minute.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from sinternet import physics, report


@pytest.fixture(scope="module")
def out(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("report")


@pytest.fixture(scope="module")
def wp(out):
    return report.study_work_precision(out, fast=True, log=lambda m: None)


@pytest.fixture(scope="module")
def stab(out):
    return report.study_stability(out, fast=True, log=lambda m: None)


def _rows(path: Path):
    return report.read_csv(path)


def test_simulate_two_particles_matches_closed_form_and_lands_on_time():
    x, r, h0 = report.two_particles()
    res = report.simulate(x, r, mass=2e6, dt=0.3, times=[98.0], checks=2)
    assert res.ok and res.snapshots[0].time == pytest.approx(98.0, rel=1e-12)
    h = res.snapshots[0].h[0]
    exact = physics.two_particle_overlap(98.0, h0, report.TWO_RADIUS)
    assert abs(h - exact) / exact < 1e-3


def test_simulate_reports_instability():
    x, r, _ = report.two_particles()
    c0 = physics.normal_viscosity(report.TWO_H0_OVER_R * report.TWO_RADIUS, report.TWO_RADIUS)
    mass = 1e-3 * c0 * 10.0  # bound dt = m/c = 1e-2 s, run at 10 s
    res = report.simulate(x, r, mass=mass, dt=10.0, times=[200.0], checks=4)
    assert not res.ok and res.status in ("blowup", "nan", "apart", "lost")


def test_work_precision_error_is_first_order_in_mass(wp, out):
    # quasi-static regime: the inertial lag, hence the error, is proportional to the mass
    assert 0.9 < wp["slope_mass"] < 1.1
    assert 0.7 < wp["lag_ratio_min"] <= wp["lag_ratio_max"] < 1.3
    rows = _rows(out / "work_precision" / "two_particles.csv")
    sweep = [q for q in rows if q["series"] == "explicit, mass sweep"]
    assert len(sweep) == 5 and all(q["status"] == "ok" for q in sweep)
    errs = [q["error"] for q in sorted(sweep, key=lambda q: q["mass"])]
    assert all(b > a for a, b in zip(errs, errs[1:]))


def test_work_precision_rule_mass_and_overdamped_orders(wp):
    # stability-rule mass m ∝ dt: the error is first order in dt
    for T, p in wp["slope_dt_rule"].items():
        assert 0.85 < p < 1.15, (T, p)
    # the overdamped integrator converges in dt at least at first order
    for T, p in wp["slope_dt_overdamped"].items():
        assert p > 0.9, (T, p)


def test_work_precision_fixed_heavy_mass_is_inertia_dominated(out):
    rows = _rows(out / "work_precision" / "two_particles.csv")
    heavy = [q for q in rows if q["series"] == "explicit, fixed m = 2e+10 kg" and q["status"] == "ok"]
    assert heavy and min(q["error"] for q in heavy) > 0.1
    od = [q for q in rows if q["series"] == "overdamped, fixed dt" and q["status"] == "ok"]
    assert max(q["error"] for q in od if q["dt"] <= 1.0) < 1e-5


def test_work_precision_benchmark_reference_converged(wp, out):
    info = wp["benchmarks"]["info"]["random50"]
    rows = [q for q in _rows(out / "work_precision" / "benchmarks50.csv") if q["status"] == "ok"]
    smallest = min(q["pos_rms_rel"] for q in rows if q["pos_rms_rel"] > 0)
    for conv in info["convergence"].values():
        assert conv["pos_rms_rel"] < smallest
    fine = [q for q in rows if q["series"] == "explicit, stability-rule mass"]
    by_dt = sorted(fine, key=lambda q: q["dt"])
    assert by_dt[0]["pos_rms_rel"] < by_dt[-1]["pos_rms_rel"]


def test_work_precision_outputs(wp, out):
    d = out / "work_precision"
    for name in wp["figures"]:
        assert (d / name).stat().st_size > 5000
    summary = json.loads((d / "summary.json").read_text())
    assert summary["fast"] is True
    text = (out / "index.md").read_text()
    assert "two_particles_work_precision.png" in text and f"{wp['slope_mass']:.3f}" in text


def test_stability_map_bound(stab, out):
    case = stab["cases"][0]
    assert case["n_below"] > 0 and case["n_above"] > 0
    assert case["well_below_all_stable"] and case["well_above_all_unstable"]
    rows = [q for q in _rows(out / "stability" / "stability.csv") if q["integrator"] == "explicit"]
    assert {q["class"] for q in rows} >= {"unstable", "stable"} or \
        {q["class"] for q in rows} >= {"unstable", "inertia"}
    # the late bound falls as t^(-2/3) (c ∝ a^4 ∝ h^2, h ∝ t^(1/3))
    assert case["slope_bound_late"] == pytest.approx(-2.0 / 3.0, abs=0.05)
    assert (out / "stability" / "random50_stability_map.png").exists()


def test_features_and_performance(out):
    f = report.study_features(out, fast=True, log=lambda m: None)
    rows = {q["variant"]: q for q in f["rows"]}
    assert all(q["status"] == "ok" for q in rows.values())
    # the same spheres in 3D stay in the plane: identical to 2D up to round-off
    assert rows["3D (same spheres, no enforce2d)"]["pos_max_vs_base"] < 1e-6
    assert rows["eta = 0"]["pos_max_vs_base"] > 0
    res = tmp = out / "results"
    tmp.mkdir(exist_ok=True)
    (tmp / "bench_x.json").write_text(json.dumps({"results": [{"atoms": 5, "speed": {"x": 2.5}}]}))
    p = report.study_performance(out, results=res, log=lambda m: None)
    assert p["files"] == ["bench_x.json"]
    assert "speed.x" in (out / "performance" / "section.md").read_text()


def test_paper_figures_from_a_run(out, tmp_path):
    import dumpfactory

    from sinternet.analyze import analyze_run

    from pairtools import hex_patch

    # a triangular patch with ten vacancies: ten hexagonal contact polygons (pores) to track
    R = 40e-6
    x = hex_patch(130, R, 1e-3 * R, 0.0, seed=0)
    rng = np.random.default_rng(1)
    inner = np.flatnonzero(np.hypot(x[:, 0], x[:, 1]) < 4.5 * 2 * R)
    holes: list[int] = []
    for k in rng.permutation(inner):
        if all(np.hypot(*(x[k] - x[q])) > 4.1 * R for q in holes):
            holes.append(int(k))
        if len(holes) == 10:
            break
    x = np.delete(x, holes, axis=0)
    r = np.full(len(x), R)
    _, z = report.initial_necks(x, r)
    h_end = physics.two_particle_overlap(1000.0, 1e-3 * R, R)
    mass = report.rule_mass(1.0, physics.normal_viscosity(h_end, R), z)
    res = report.simulate(x, r, mass=mass, dt=1.0, times=list(np.arange(0, 1001, 100.0)[1:]),
                          amin=report.AMIN, checks=1)
    assert res.ok
    frames = [dumpfactory.frame(0, x, r, list(zip(*report._contacts_of(x, r))),
                                -physics.sintering_force(float(r[0])) * np.ones(
                                    len(report._contacts_of(x, r)[0])))]
    for s in res.snapshots:
        frames.append(dumpfactory.frame(s.step, s.pos, r, list(zip(s.id1, s.id2)), s.N_s))
    run = tmp_path / "run"
    dumpfactory.write_run(run, frames, time=False, dt=1.0)
    analyze_run(run, run / "network.h5", progress=False, dt=1.0)
    summ = report.study_paper(out, fast=True, run=run, log=lambda m: None)
    r500 = summ["runs"]["explicit"]
    d = out / "paper" / "run_explicit"
    for name in ("fig3_contact_network.png", "fig4_force_networks.png", "fig9_new_contacts.png",
                 "force_network.gif"):
        assert (d / name).stat().st_size > 2000
    assert len(r500["polygons"]) == 8
    assert r500["frac_attractive_first"] == 1.0  # at rest every neck only pulls
    assert r500["new_contacts_high_total"] <= r500["new_contacts_total"]
    claims = {c["figure"] for c in summ["claims"]}
    assert {"Fig. 1", "Fig. 2", "Fig. 3", "Fig. 4", "Fig. 9"} <= claims
    # Fig. 1: at fixed mass, dt = 1 s and 0.01 s give nearly the same force network
    f1 = [q for q in summ["fig1_rows"] if q["dt"] == 1.0]
    assert all(q["N_l2_vs_dt0.01"] < 0.1 for q in f1)
    assert (out / "paper" / "fig1_benchmarks_98s.png").exists()
    assert "Claims of the paper" in (out / "index.md").read_text()
