"""The claims table of the paper study: one row per claim, explicit DEM and overdamped merged.

The 500-particle rows are built from two small hand-made runs (``dumpfactory`` dumps, analysed
and drawn like a real run): the same static patch, whose contacts turn repulsive after 25000 s
in one run and stay attractive in the other, so the Fig. 4 claim holds in one and not in the
other and must be flagged as depending on inertia.
"""

from __future__ import annotations

import re
from pathlib import Path

import dumpfactory
import numpy as np
import pytest

from sinternet import physics
from sinternet_studies import claims as cl
from sinternet_studies.paper import paper_run_figures

R = 40e-6
STEPS = (0, 5000, 10000, 25000, 30000)


def fake_f1(od_force: float = 1e-5, n_l2: float = 0.02) -> dict:
    """Fig. 1 results as the paper study returns them (only the fields the claims read)."""
    rows = []
    for name in ("random50", "regular50"):
        for dt in (1.0, 0.1, 0.01):
            rows.append(
                {
                    "benchmark": name,
                    "dt": dt,
                    "N_l2_vs_dt0.01": n_l2 if dt != 0.01 else 0.0,
                    "high_jaccard_vs_dt0.01": 0.95,
                    "mean_absN_Fs": 0.25,
                    "pos_rms_rel_vs_overdamped": 0.4,
                }
            )
    return {
        "rows": rows,
        "random50_overdamped": {"mean_absN_Fs": od_force},
        "regular50_overdamped": {"mean_absN_Fs": 0.5 * od_force},
    }


def fake_f2(od_force: float = 1e-5) -> dict:
    """Fig. 2 results: chains in every random frame, in a third of the regular ones."""
    f2 = {}
    for f in ("1", "1.5", "2"):
        f2[f"random50_chain_fraction_{f}"], f2[f"regular50_chain_fraction_{f}"] = 1.0, 0.3
        for name in ("random50", "regular50"):
            f2[f"{name}_overdamped_chain_fraction_{f}"] = 0.9  # noise-level "chains"
    for name in ("random50", "regular50"):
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
    return {
        "shift": hand_made_run(base / "shift", True),
        "no_shift": hand_made_run(base / "no_shift", False),
    }


def by_key(rows: list[dict]) -> dict[str, dict]:
    keys = [r["key"] for r in rows]
    assert len(keys) == len(set(keys)), f"more than one row for a claim: {keys}"
    return {r["key"]: r for r in rows}


def test_depends_on_inertia_from_two_verdicts():
    assert (
        cl.depends_on_inertia("holds", "does not hold: no rings")
        == "yes: holds with explicit DEM only"
    )
    assert (
        cl.depends_on_inertia("does not hold", "holds")
        == "yes: holds with the overdamped integrator only"
    )
    assert cl.depends_on_inertia("holds", "holds: trivially").startswith("no")
    assert cl.depends_on_inertia("does not hold", "does not hold") == "no: fails in both"
    assert cl.depends_on_inertia("holds", "not run") == "cannot tell: overdamped not run"
    assert (
        cl.depends_on_inertia("not tested: no new contacts", "holds")
        == "cannot tell: explicit DEM not tested"
    )
    assert cl.verdict_class("does not hold: x") == cl.FAILS  # not mistaken for "holds"


def test_one_row_per_claim_with_both_integrators(two_runs):
    runs = {"explicit": two_runs["shift"], "overdamped": two_runs["no_shift"]}
    rows = by_key(cl.claims_table(fake_f1(), fake_f2(), runs))
    assert list(rows) == [c.key for c in cl.CLAIMS]
    # the hand-made runs: all attractive at 5000 s; 30 % attractive at 25000 s in one only
    assert two_runs["shift"]["frac_attractive_5000"] == 1.0
    assert two_runs["shift"]["frac_attractive_25000"] < 0.5
    assert two_runs["no_shift"]["frac_attractive_25000"] == 1.0
    fig4 = rows["fig4"]
    assert fig4["explicit_verdict"] == cl.HOLDS and fig4["overdamped_verdict"] == cl.FAILS
    assert fig4["depends_on_inertia"] == "yes: holds with explicit DEM only"
    assert f"{two_runs['shift']['frac_attractive_25000']:.2f} at" in fig4["explicit_value"]
    # Fig. 1 holds with both (trivially without forces): no dependence on inertia
    assert rows["fig1"]["explicit_verdict"] == cl.HOLDS
    assert rows["fig1"]["depends_on_inertia"] == "no: holds in both"
    # Fig. 2: the overdamped benchmarks have no force network, hence no chains
    assert cl.verdict_class(rows["fig2@1"]["overdamped_verdict"]) == cl.FAILS
    assert rows["fig2@1"]["depends_on_inertia"].startswith("yes")
    # static patch: nothing closes, no new contact -- neither run can decide these
    assert rows["fig9@1"]["explicit_verdict"].startswith(cl.NOT_TESTED)
    assert rows["fig9@1"]["depends_on_inertia"].startswith("cannot tell")
    swapped = by_key(
        cl.claims_table(
            fake_f1(),
            fake_f2(),
            {"explicit": two_runs["no_shift"], "overdamped": two_runs["shift"]},
        )
    )
    assert swapped["fig4"]["depends_on_inertia"] == "yes: holds with the overdamped integrator only"
    lines = cl.claims_markdown(list(rows.values())).splitlines()
    assert len(lines) == 2 + len(cl.CLAIMS)
    # eight cells in every row: the '|' inside values (<|N_s|>) is escaped
    assert all(len(re.split(r"(?<!\\)\|", line)) == 10 for line in lines)
    assert "depends on inertia / mass scaling?" in lines[0]


def test_missing_run_column_says_not_run(two_runs):
    rows = by_key(cl.claims_table(fake_f1(), fake_f2(), {"explicit": two_runs["shift"]}))
    for key in ("fig3", "fig4", "fig5", "fig9@1"):
        assert rows[key]["overdamped_verdict"] == cl.NOT_RUN
        assert rows[key]["depends_on_inertia"] == "cannot tell: overdamped not run"
    assert rows["fig4"]["explicit_verdict"] == cl.HOLDS
    only_od = by_key(cl.claims_table(fake_f1(), fake_f2(), {"overdamped": two_runs["shift"]}))
    assert only_od["fig4"]["explicit_verdict"] == cl.NOT_RUN
    assert only_od["fig4"]["overdamped_verdict"] == cl.HOLDS
    assert "| not run |" in cl.claims_markdown(list(only_od.values()))
    assert [r["key"] for r in cl.claims_table(fake_f1(), fake_f2(), {})] == [
        "fig1",
        "fig2@1",
        "fig2@1.5",
        "fig2@2",
    ]


def test_evaluate_claims_from_run_folders_and_the_files_written(two_runs, tmp_path):
    ex, od = Path(two_runs["shift"]["h5"]).parent, Path(two_runs["no_shift"]["h5"]).parent
    rows = by_key(
        cl.evaluate_claims(explicit=ex, overdamped=od, fifty={"fig1": fake_f1(), "fig2": fake_f2()})
    )
    assert rows["fig4"]["depends_on_inertia"] == "yes: holds with explicit DEM only"
    md, js = cl.write_claims(list(rows.values()), tmp_path, {"explicit": str(ex)})
    assert md.read_text().count("\n| ") >= len(cl.CLAIMS)
    import json

    got = json.loads(js.read_text())
    assert [r["key"] for r in got["claims"]] == [c.key for c in cl.CLAIMS]
    assert got["sources"] == {"explicit": str(ex)}
    # the make-run layout: --run DIR with explicit/ and overdamped/ inside stands for both
    from sinternet_studies.paper import resolve_runs

    (tmp_path / "lay" / "explicit").mkdir(parents=True)
    (tmp_path / "lay" / "overdamped").mkdir()
    assert resolve_runs(tmp_path / "lay", None) == (
        tmp_path / "lay" / "explicit",
        tmp_path / "lay" / "overdamped",
    )
    assert resolve_runs(ex, None) == (ex, None)
