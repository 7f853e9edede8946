"""The studies of sinternet_studies in fast mode: their outputs checked for content.

Each study runs once (module fixtures) into a temporary report folder; together they take
well under a minute.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

import sinternet_studies as report
from sinternet import physics
from sinternet.geometry import contact_pairs


@pytest.fixture(scope="module")
def out(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("report")


@pytest.fixture(scope="module")
def wp(out):
    return report.study_work_precision(out, fast=True, log=lambda m: None, results=RESULTS)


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
    # the overdamped integrator (AB2, fixed dt) is second order in dt against the closed form
    # (measured slopes 2.02 at 98 s and 1.99 at 1000 s over dt = 0.01 .. 10 s)
    for T, p in wp["slope_dt_overdamped"].items():
        assert 1.95 < p < 2.05, (T, p)


def test_work_precision_fixed_heavy_mass_is_inertia_dominated(out):
    rows = _rows(out / "work_precision" / "two_particles.csv")
    heavy = [
        q for q in rows if q["series"] == "explicit, fixed m = 2e+10 kg" and q["status"] == "ok"
    ]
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
    rows = [
        q
        for q in _rows(out / "stability" / "stability.csv")
        if q["series"] == "explicit, scaled mass"
    ]
    assert {q["class"] for q in rows} >= {"unstable", "stable"} or {q["class"] for q in rows} >= {
        "unstable",
        "inertia",
    }
    # the late bound falls as t^(-2/3) (c ∝ a^4 ∝ h^2, h ∝ t^(1/3))
    assert case["slope_bound_late"] == pytest.approx(-2.0 / 3.0, abs=0.05)
    assert (out / "stability" / "random50_stability_map.png").exists()


def test_stability_overdamped_on_the_same_dt(stab, out):
    rows = _rows(out / "stability" / "stability.csv")
    grid = sorted({q["dt"] for q in rows if q["series"] == "explicit, scaled mass"})
    fixed = {q["dt"]: q for q in rows if q["series"] == "overdamped, fixed dt"}
    real = {q["dt"]: q for q in rows if q["series"] == "explicit, real mass"}
    assert sorted(fixed) == grid and sorted(real) == grid
    # the paper's particles (real copper mass, no scaling) are unstable at every dt of the
    # grid (their bound is ~1e-15 s); the overdamped integrator at the same steps is not
    assert all(real[dt]["class"] == "unstable" for dt in grid)
    assert all(real[dt]["dt"] > 1e6 * real[dt]["bound_dt_tend"] for dt in grid)
    # the fixed step runs where it can be accurate and is refused above that, with an error
    # that names the safe step (below the refused dt, above the accepted ones) and 'adaptive'
    # (measured: dt 0.1 and 1 s run, 10 s is refused with "a timestep below 1.62")
    refused = [dt for dt in grid if fixed[dt]["class"] == "refused"]
    assert all(
        fixed[dt]["class"] in ("stable", "inertia") and fixed[dt]["status"] == "ok"
        for dt in grid
        if dt not in refused
    )
    assert refused and refused[0] > grid[0] and refused == grid[grid.index(refused[0]) :]
    for dt in refused:
        msg = fixed[dt]["message"]
        safe = float(re.search(r"timestep below ([0-9.eE+-]+)", msg).group(1))
        assert "'adaptive'" in msg and max(d for d in grid if d not in refused) < safe < dt, msg
    adaptive = [q for q in rows if q["series"].startswith("overdamped, adaptive")]
    T = stab["cases"][0]["T"]
    assert len(adaptive) >= 4 and len({q["series"] for q in adaptive}) == 2
    for q in adaptive + [fixed[dt] for dt in grid if dt not in refused]:
        assert q["class"] == ("stable" if q["error"] <= report.INERTIA_TOL else "inertia")
    for q in adaptive:
        assert q["class"] != "unstable" and q["dt"] == pytest.approx(T / q["steps"], rel=1e-12)
    # the reference is converged far below the classification threshold
    assert stab["cases"][0]["reference_check"]["pos_rms_rel"] < 0.1 * report.INERTIA_TOL


def test_stability_largest_dt_table(stab, out):
    rows = _rows(out / "stability" / "stability.csv")
    limits = {d["method"]: d for d in stab["cases"][0]["limits"]}
    # recomputed independently: walk up the grid until the first failure
    by_method: dict[str, list] = {}
    for q in rows:
        if math.isfinite(q["dt"]):
            by_method.setdefault(report.stability_method(q), []).append(q)
    assert set(by_method) == set(limits)
    for name, qs in by_method.items():
        qs = sorted(qs, key=lambda q: q["dt"])
        for key, ok in (
            ("largest_stable", lambda c: c not in ("unstable", "refused")),
            ("largest_accurate", lambda c: c == "stable"),
        ):
            expect = float("nan")
            for q in qs:
                if not ok(q["class"]):
                    break
                expect = q["dt"]
            got = limits[name][key]
            assert (math.isnan(expect) and math.isnan(got)) or got == expect, (name, key)
    text = (out / "stability" / "section.md").read_text()
    hdr, body = _table_with(text, "largest stable dt (s)")
    cells = {r[0]: r for r in body}
    assert set(cells) == set(limits)
    col = hdr.index("largest stable dt (s)")
    for name, d in limits.items():
        v = d["largest_stable"]
        assert cells[name][col] == (report.fmt(v) if math.isfinite(v) else "none on the grid")
    assert "random50_stability_map.png" in (out / "index.md").read_text()


def test_features(out):
    f = report.study_features(out, fast=True, log=lambda m: None)
    rows = {q["variant"]: q for q in f["rows"]}
    assert all(q["status"] == "ok" for q in rows.values())
    # the same spheres in 3D stay in the plane: identical to 2D up to round-off
    assert rows["3D (same spheres, no enforce2d)"]["pos_max_vs_base"] < 1e-6
    # eta = 0 (no tangential viscosity) is a change of the physics, not of the integrator: the
    # inertia-free run (a different integrator, without mass) sees the same effect.  Measured:
    # max |dx| 0.0079 R (explicit) vs 0.0092 R (overdamped), 1 of 65 contacts differs in both
    ex, od = rows["eta = 0"], rows["overdamped, eta = 0"]
    assert ex["contacts_differ"] == pytest.approx(od["contacts_differ"], abs=1e-12)
    assert 0.8 < ex["pos_max_vs_base"] / od["pos_max_vs_base"] < 1.0


# ---------------------------------------------------------------------------- performance

RESULTS = Path(__file__).resolve().parents[1] / "workflows" / "results"


def _md_tables(text: str) -> list[tuple[list[str], list[list[str]]]]:
    """Every Markdown table of a text as (header, rows) of stripped cells."""
    tables, block = [], []
    for line in text.splitlines() + [""]:
        if line.startswith("|"):
            block.append([c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]])
        elif block:
            tables.append((block[0], block[2:]))
            block = []
    return tables


def _table_with(text: str, column: str) -> tuple[list[str], list[list[str]]]:
    found = [t for t in _md_tables(text) if column in t[0]]
    assert len(found) >= 1, f"no table with a column {column!r}"
    return found[0]


def _close(cell: str, value: float) -> bool:
    """A table cell printed with 3 significant digits equals ``value``."""
    return abs(float(cell) - value) <= 0.51 * 10 ** (math.floor(math.log10(abs(value))) - 2)


def test_performance_pair_ratio_is_recomputed_from_raw_timings(tmp_path):
    summ = report.study_performance(tmp_path, results=RESULTS, log=lambda m: None)
    assert summ["missing"] == [] and summ["unreadable"] == {}
    text = (tmp_path / "performance" / "section.md").read_text()
    raw = json.loads((RESULTS / "bench_pair.json").read_text())["results"]
    hdr, rows = _table_with(text, "ratio sinter/coble : granular")
    assert len(rows) == len(raw) > 0
    col = hdr.index("ratio sinter/coble : granular")
    cells = {(int(r[0]), int(r[1])): r for r in rows}
    by_key = {(q["atoms"], q["ranks"]): q for q in summ["pair"]}
    for res in raw:
        s, g = res["sinter"], res["granular"]
        # independent recomputation: particle-steps per second of each style's loop time
        ratio = (s["atoms"] * s["steps"] / s["loop_s"]) / (g["atoms"] * g["steps"] / g["loop_s"])
        key = (res["atoms"], res["ranks"])
        assert _close(cells[key][col], ratio), (key, cells[key][col], ratio)
        assert by_key[key]["ratio"] == pytest.approx(ratio, rel=1e-12)
        assert by_key[key]["sinter_ns"] == pytest.approx(
            s["loop_s"] / (s["atoms"] * s["steps"]) * 1e9, rel=1e-12
        )
    # the growth table has one row per size, the figure exists
    _, growth = _table_with(text, "sinter/coble, 1 rank (ns)")
    assert sorted(int(r[0]) for r in growth) == sorted({q["atoms"] for q in raw})
    assert (tmp_path / "performance" / "pair_cost_per_particle_step.png").stat().st_size > 5000


def test_performance_run_packing_analysis_overdamped_tables(tmp_path):
    summ = report.study_performance(tmp_path, results=RESULTS, log=lambda m: None)
    text = (tmp_path / "performance" / "section.md").read_text()
    # (b) speed-up of the run on 2 ranks from steps and loop wall times
    cases = {c["ranks"]: c for c in json.loads((RESULTS / "bench_run.json").read_text())["cases"]}
    hdr, rows = _table_with(text, "speed-up over 1 rank")
    sp = {int(r[0]): r[hdr.index("speed-up over 1 rank")] for r in rows}
    rate = {k: c["steps"] / c["wall_time_loop"] for k, c in cases.items()}
    assert _close(sp[2], rate[2] / rate[1]) and float(sp[1]) == 1.0
    # (c) packing times, (d) analysis frames/s
    pk = json.loads((RESULTS / "bench_packing.json").read_text())["cases"]
    hdr, rows = _table_with(text, "jamming (s)")
    wall = {int(r[0]): r[hdr.index("wall (s)")] for r in rows}
    assert sorted(wall) == sorted(c["n"] for c in pk)
    assert all(_close(wall[c["n"]], c["wall_seconds"]) for c in pk)
    an = json.loads((RESULTS / "bench_analysis.json").read_text())["results"]
    hdr, rows = _table_with(text, "frames/s")
    fps = {r[0]: r[hdr.index("frames/s")] for r in rows}
    for c in an:
        assert _close(fps[c["case"]], c["frames"] / c["seconds"])
    # (e) overdamped wall times as ratios to the explicit case of the same run
    run = json.loads((RESULTS / "bench_overdamped.json").read_text())["runs"][0]
    hdr, rows = _table_with(text, "wall : explicit")
    ratio = {r[0]: r[hdr.index("wall : explicit")] for r in rows}
    for case in ("overdamped", "overdamped_default", "explicit_mass_div16"):
        assert _close(ratio[case], run[case]["loop_seconds"] / run["explicit"]["loop_seconds"])
    assert float(ratio["explicit"]) == 1.0
    od = {(q["tend_s"], q["case"]): q for q in summ["overdamped"]}
    assert od[(run["tend_s"], "overdamped")]["goal"] == (
        run["overdamped"]["error"]["rms_dx_over_rms_displacement"] <= 0.01
        and run["overdamped"]["loop_seconds"] <= 0.1 * run["explicit"]["loop_seconds"]
    )


def test_performance_names_the_missing_benchmarks(tmp_path):
    empty = tmp_path / "results"
    empty.mkdir()
    summ = report.study_performance(tmp_path / "rep", results=empty, log=lambda m: None)
    names = ["bench_pair", "bench_run", "bench_packing", "bench_analysis", "bench_overdamped"]
    assert summ["missing"] == names and summ["files"] == []
    text = (tmp_path / "rep" / "performance" / "section.md").read_text()
    for n in names:
        assert f"run `python workflows/{n}.py`" in text
    assert not (tmp_path / "rep" / "performance" / "pair_cost_per_particle_step.png").exists()
    assert "## Performance" in (tmp_path / "rep" / "index.md").read_text()


def test_performance_bad_layout_and_unknown_files(tmp_path):
    res = tmp_path / "results"
    res.mkdir()
    (res / "bench_pair.json").write_text(json.dumps({"results": [{"atoms": 5, "ranks": 1}]}))
    (res / "bench_x.json").write_text(json.dumps({"results": [{"atoms": 5, "speed": {"x": 2.5}}]}))
    (res / "bench_run.json").write_text((RESULTS / "bench_run.json").read_text())
    summ = report.study_performance(tmp_path / "rep", results=res, log=lambda m: None)
    assert "bench_pair.json" in summ["unreadable"] and "bench_pair" not in summ["missing"]
    assert summ["other_files"] == ["bench_x.json"] and len(summ["run"]) == 2
    assert set(summ["missing"]) == {"bench_packing", "bench_analysis", "bench_overdamped"}
    text = (tmp_path / "rep" / "performance" / "section.md").read_text()
    assert "`bench_pair.json` has an unexpected layout" in text and "'steps'" in text
    assert "Appendix" in text and "speed.x" in text


def test_paper_figures_from_a_run(out, tmp_path):
    import dumpfactory
    from pairtools import hex_patch

    from sinternet.analyze import analyze_run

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
    res = report.simulate(
        x,
        r,
        mass=mass,
        dt=1.0,
        times=list(np.arange(0, 1001, 100.0)[1:]),
        amin=report.AMIN,
        checks=1,
    )
    assert res.ok
    c0 = contact_pairs(x, r)
    frames = [
        dumpfactory.frame(
            0, x, r, list(zip(c0.i, c0.j)), -physics.sintering_force(float(r[0])) * np.ones(len(c0))
        )
    ]
    for s in res.snapshots:
        frames.append(dumpfactory.frame(s.step, s.pos, r, list(zip(s.id1, s.id2)), s.N_s))
    run = tmp_path / "run"
    dumpfactory.write_run(run, frames, time=False, dt=1.0)
    analyze_run(run, run / "network.h5", progress=False, dt=1.0)
    summ = report.study_paper(out, fast=True, run=run, log=lambda m: None)
    r500 = summ["runs"]["explicit"]
    d = out / "paper" / "run_explicit"
    for name in (
        "fig3_contact_network.png",
        "fig4_force_networks.png",
        "fig9_new_contacts.png",
        "force_network.gif",
    ):
        assert (d / name).stat().st_size > 2000
    assert len(r500["polygons"]) == 8
    assert r500["frac_attractive_first"] == 1.0  # at rest every neck only pulls
    assert r500["new_contacts_high_total"] <= r500["new_contacts_total"]
    claims = {c["figure"]: c for c in summ["claims"]}
    assert {"Fig. 1", "Fig. 2", "Fig. 3", "Fig. 4", "Fig. 9"} <= set(claims)
    assert len(claims) == len(summ["claims"])  # one row per claim
    # only the explicit run given: its column is filled, the overdamped one says so
    assert claims["Fig. 4"]["overdamped_verdict"] == "not run"
    # Fig. 4 compares the frames nearest 5000 s and 25000 s: this run ends at 1000 s, so both
    # are its last frame and the claim cannot be tested; the fractions are those of the
    # simulated N_s (recomputed here from the snapshots written to the dumps)
    last = res.snapshots[-1]
    assert r500["t_frac_5000"] == r500["t_frac_25000"] == pytest.approx(1000.0, rel=1e-9)
    assert r500["frac_attractive_5000"] == pytest.approx(float(np.mean(last.N_s < 0)), abs=1e-12)
    assert claims["Fig. 4"]["explicit_verdict"] == (
        "not tested: no frames at both times (run to 1e+03 s, frames every 100 s)"
    )
    assert claims["Fig. 4"]["depends_on_inertia"] == "cannot tell: overdamped not run"
    # Fig. 1: at fixed mass, dt = 1 s and 0.01 s give nearly the same force network
    f1 = [q for q in summ["fig1_rows"] if q["dt"] == 1.0]
    assert all(q["N_l2_vs_dt0.01"] < 0.1 for q in f1)
    assert (out / "paper" / "fig1_benchmarks_98s.png").exists()
    assert "Claims of the paper" in (out / "index.md").read_text()


# ---------------------------------------------------------------------------- 500 particles


def test_work_precision_500_chart_ratios_are_recomputed_from_the_json(wp, out):
    """The 500-particle section of work_precision: every case of bench_overdamped.json, its
    wall-time and error ratios to the explicit case recomputed here from the raw fields."""
    raw = json.loads((RESULTS / "bench_overdamped.json").read_text())
    d = out / "work_precision"
    assert wp["layer500"]["status"] == "ok"
    rows = _rows(d / "layer500.csv")
    text = (d / "section.md").read_text()
    assert "### The paper's 500-particle layer" in text
    assert "python workflows/bench_overdamped.py" in text
    for _k, run in enumerate(raw["runs"]):
        ex = run["explicit"]
        cases = {c: v for c, v in run.items() if isinstance(v, dict) and "loop_seconds" in v}
        sel = {q["case"]: q for q in rows if q["tend_s"] == run["tend_s"]}
        assert set(sel) == set(cases)
        for c, v in cases.items():
            ratio = v["loop_seconds"] / ex["loop_seconds"]
            assert sel[c]["wall_ratio"] == pytest.approx(ratio, rel=1e-12), c
            if "error" in v:
                e = v["error"]
                assert sel[c]["rms"] == e["rms_dx_over_rms_displacement"]
                assert sel[c]["p90"] == e["p90_dx_over_R"]
                assert sel[c]["rms_ratio"] == pytest.approx(
                    e["rms_dx_over_rms_displacement"] / ex["error"]["rms_dx_over_rms_displacement"],
                    rel=1e-12,
                )
        # the table printed in the section: one row per case, ratios to 3 digits
        hdr, body = next(
            t for t in _md_tables(text) if "settings" in t[0] and len(t[1]) == len(cases)
        )
        col = next(i for i, h in enumerate(hdr) if h.startswith("wall : explicit"))
        cells = {r[0]: r for r in body}
        for c, v in cases.items():
            assert _close(cells[c][col], v["loop_seconds"] / ex["loop_seconds"]), c
        fig = d / f"layer500_work_precision_{run['tend_s']:g}s.png"
        assert fig.stat().st_size > 10000 and fig.name in text
    assert "layer500_work_precision" in (out / "index.md").read_text()


def test_work_precision_500_section_without_the_json(tmp_path):
    empty = tmp_path / "results"
    empty.mkdir()
    out = tmp_path / "wp"
    out.mkdir()
    info = report.layer500_part(empty, out)
    assert info["status"] == "missing" and info["rows"] == []
    from sinternet_studies.work_precision import _section_layer500

    text = "\n".join(_section_layer500(info))
    assert "No result file" in text and f"`{report.LAYER500_COMMAND}`" in text
    assert "does not run this benchmark" in text
    assert not list(out.glob("*.png"))
    # a file of another layout is named with the command to rerun
    (empty / "bench_overdamped.json").write_text(json.dumps({"runs": [{"tend_s": 1.0}]}))
    info = report.layer500_part(empty, out)
    assert info["status"] == "unreadable" and "'explicit'" in info["message"]
    assert "could not be used" in "\n".join(_section_layer500(info))
