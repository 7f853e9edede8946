"""The claims table of the paper study: one row per claim, explicit DEM and overdamped merged.

The 500-particle rows are built from two small hand-made runs (``dumpfactory`` dumps, analysed
and drawn like a real run): the same static patch, whose contacts turn repulsive after 25000 s
in one run and stay attractive in the other, so the Fig. 4 claim holds in one and not in the
other and must be flagged as depending on inertia.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import dumpfactory
from sinternet import physics
from sinternet.report import claims as cl
from sinternet.report.paper import paper_run_figures

R = 40e-6
STEPS = (0, 5000, 10000, 25000, 30000)


def fake_f1(od_force: float = 1e-5, n_l2: float = 0.02) -> dict:
    """Fig. 1 results as the paper study returns them (only the fields the claims read)."""
    rows = []
    for name in ("random50", "regular50"):
        for dt in (1.0, 0.1, 0.01):
            rows.append({"benchmark": name, "dt": dt, "N_l2_vs_dt0.01": n_l2 if dt != 0.01 else 0.0,
                         "high_jaccard_vs_dt0.01": 0.95, "mean_absN_Fs": 0.25,
                         "pos_rms_rel_vs_overdamped": 0.4})
    return {"rows": rows, "random50_overdamped": {"mean_absN_Fs": od_force},
            "regular50_overdamped": {"mean_absN_Fs": 0.5 * od_force}}


def fake_f2(od_force: float = 1e-5) -> dict:
    """Fig. 2 results: chains in every random frame, in a third of the regular ones."""
    f2 = {"random50_chain_fraction": 1.0, "regular50_chain_fraction": 0.3,
          "random50_first_chain": 100.0, "random50_last_chain": 1e4,
          "regular50_first_chain": 700.0, "regular50_last_chain": 5000.0}
    for name in ("random50", "regular50"):
        f2[f"{name}_overdamped_chain_fraction"] = 0.9  # noise-level "chains"
        f2[f"{name}_overdamped_force_max"] = od_force
    return f2


def hand_made_run(folder: Path, turns_repulsive: bool) -> dict:
    """A static patch analysed and drawn like a run; returns its run summary."""
    x = dumpfactory.triangular_patch(7, 7, R, overlap=1e-3 * R)
    pairs = dumpfactory.touching_pairs(x, R)
    fs = physics.sintering_force(R)
    rng = np.random.default_rng(3)
    frames = []
    for step in STEPS:
        n_s = -fs * (1.0 + rng.random(len(pairs)))
        if turns_repulsive and step >= 25000:
            flip = rng.random(len(pairs)) < 0.7
            n_s[flip] = -n_s[flip]
        frames.append(dumpfactory.frame(step, x, R, pairs, n_s))
    dumpfactory.write_run(folder, frames, time=False, dt=1.0)
    from sinternet.analyze import analyze_run

    analyze_run(folder, folder / "network.h5", progress=False, dt=1.0)
    return paper_run_figures(folder / "network.h5", folder / "figures", gif_frames=3)


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory) -> dict:
    base = tmp_path_factory.mktemp("claims")
    return {"shift": hand_made_run(base / "shift", True),
            "no_shift": hand_made_run(base / "no_shift", False)}


def by_figure(rows: list[dict]) -> dict[str, dict]:
    figs = [r["figure"] for r in rows]
    assert len(figs) == len(set(figs)), f"more than one row for a claim: {figs}"
    return {r["figure"]: r for r in rows}


def test_depends_on_inertia_from_two_verdicts():
    assert cl.depends_on_inertia("holds", "does not hold: no rings") == \
        "yes: holds with explicit DEM only"
    assert cl.depends_on_inertia("does not hold", "holds") == \
        "yes: holds with the overdamped integrator only"
    assert cl.depends_on_inertia("holds", "holds: trivially").startswith("no")
    assert cl.depends_on_inertia("does not hold", "does not hold") == "no: fails in both"
    assert cl.depends_on_inertia("holds", "not run") == "cannot tell: overdamped not run"
    assert cl.depends_on_inertia("not tested: no new contacts", "holds") == \
        "cannot tell: explicit DEM not tested"
    assert cl.verdict_class("does not hold: x") == cl.FAILS  # not mistaken for "holds"


def test_one_row_per_claim_with_both_integrators(two_runs):
    runs = {"explicit": two_runs["shift"], "overdamped": two_runs["no_shift"]}
    rows = by_figure(cl.claims_table(fake_f1(), fake_f2(), runs))
    assert list(rows) == [c.figure for c in cl.CLAIMS]
    # the hand-made runs: all attractive at 5000 s; 30 % attractive at 25000 s in one only
    assert two_runs["shift"]["frac_attractive_5000"] == 1.0
    assert two_runs["shift"]["frac_attractive_25000"] < 0.5
    assert two_runs["no_shift"]["frac_attractive_25000"] == 1.0
    fig4 = rows["Fig. 4"]
    assert fig4["explicit_verdict"] == cl.HOLDS and fig4["overdamped_verdict"] == cl.FAILS
    assert fig4["depends_on_inertia"] == "yes: holds with explicit DEM only"
    assert f"{two_runs['shift']['frac_attractive_25000']:.2f} at" in fig4["explicit_value"]
    # Fig. 1 holds with both (trivially without forces): no dependence on inertia
    assert rows["Fig. 1"]["explicit_verdict"] == cl.HOLDS
    assert cl.verdict_class(rows["Fig. 1"]["overdamped_verdict"]) == cl.HOLDS
    assert rows["Fig. 1"]["depends_on_inertia"] == "no: holds in both"
    # Fig. 2: the overdamped benchmarks have no force network, hence no chains
    assert cl.verdict_class(rows["Fig. 2"]["overdamped_verdict"]) == cl.FAILS
    assert rows["Fig. 2"]["depends_on_inertia"].startswith("yes")
    # static patch: nothing closes, no new contact -- neither run can decide these
    assert rows["Fig. 9"]["explicit_verdict"].startswith(cl.NOT_TESTED)
    assert rows["Fig. 9"]["depends_on_inertia"].startswith("cannot tell")
    # the same runs swapped: the merge follows the integrators, not the order
    swapped = by_figure(cl.claims_table(fake_f1(), fake_f2(), {"explicit": two_runs["no_shift"],
                                                               "overdamped": two_runs["shift"]}))
    assert swapped["Fig. 4"]["depends_on_inertia"] == \
        "yes: holds with the overdamped integrator only"
    text = cl.claims_markdown(list(rows.values()))
    lines = text.splitlines()
    assert len(lines) == 2 + len(cl.CLAIMS)
    # six cells in every row: the '|' inside values (<|N_s|>) is escaped
    assert all(len(re.split(r"(?<!\\)\|", line)) == 8 for line in lines)
    assert "depends on inertia / mass scaling?" in lines[0]


def test_missing_run_column_says_not_run(two_runs):
    rows = by_figure(cl.claims_table(fake_f1(), fake_f2(), {"explicit": two_runs["shift"]}))
    for fig in ("Fig. 3", "Fig. 4", "Fig. 5/6", "Fig. 9"):
        assert rows[fig]["overdamped_verdict"] == cl.NOT_RUN
        assert rows[fig]["depends_on_inertia"] == "cannot tell: overdamped not run"
    assert rows["Fig. 4"]["explicit_verdict"] == cl.HOLDS
    only_od = by_figure(cl.claims_table(fake_f1(), fake_f2(), {"overdamped": two_runs["shift"]}))
    assert only_od["Fig. 4"]["explicit_verdict"] == cl.NOT_RUN
    assert only_od["Fig. 4"]["overdamped_verdict"] == cl.HOLDS
    assert "| not run |" in cl.claims_markdown(list(only_od.values()))
    # no run at all: only the benchmark claims, which need none
    assert [r["figure"] for r in cl.claims_table(fake_f1(), fake_f2(), {})] == ["Fig. 1", "Fig. 2"]


def test_benchmark_verdicts_follow_the_measurements():
    # overdamped forces above the floor: Fig. 2 judged on its chain fractions (0.9 and 0.9)
    rows = by_figure(cl.claims_table(fake_f1(od_force=0.1), fake_f2(od_force=0.1), {}))
    assert rows["Fig. 2"]["overdamped_verdict"] == cl.FAILS  # regular50 has chains 90 % > 50 %
    assert cl.verdict_class(rows["Fig. 1"]["overdamped_verdict"]) == cl.NOT_TESTED
    # a dt-dependent explicit force network fails Fig. 1
    rows = by_figure(cl.claims_table(fake_f1(n_l2=0.5), fake_f2(), {}))
    assert rows["Fig. 1"]["explicit_verdict"] == cl.FAILS
    assert rows["Fig. 1"]["depends_on_inertia"] == "yes: holds with the overdamped integrator only"
