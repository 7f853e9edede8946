"""The claims logic: every holds / does not hold / not tested / not run branch of every row,
on hand-built summaries (issue #14).

``good()`` is a summary of measures for which every row of Fig. 3-9 holds; each case below
changes one number of it (or removes a part) and names the verdict the row must then give.
"""

from __future__ import annotations

import copy
import math

import pytest

from sinternet_studies import claim_rows as cr
from sinternet_studies import claims as cl

FACTORS = ("1", "1.5", "2")


def thr(f: float) -> dict:
    return {
        "factor": f,
        "chain_frame_fraction": 1.0,
        "chain_tracks": 10,
        "lifetimes": {
            "n_a": 10,
            "n_b": 12,
            "median_a": 5e4,
            "median_b": 1e4,
            "mean_a": 6e4,
            "mean_b": 1.2e4,
            "z": -3.0,
            "p": 0.001,
        },
        "new_contacts": 100,
        "new_high": 95,
        "new_high_repulsive": 60,
        "new_high_attractive": 35,
        "next_frame_repulsive": 30,
        "next_frame_attractive": 65,
        "n_new_high_distances": 50,
        "n_control_distances": 500,
        "distance_new_median_R": 5.0,
        "distance_control_median_R": 2.0,
        "distance_p": 0.001,
        "chain_durations": [1e4] * 12,
        "chain_censored": [False] * 12,
        "decayed_chains": 10,
        "decayed_opposite": 8,
        "decayed_same": 5,
    }


def good() -> dict:
    """Measures of a run for which every Fig. 3-9 claim holds."""
    life = {
        "n_a": 10,
        "n_b": 12,
        "median_a": 900.0,
        "median_b": 300.0,
        "mean_a": 1e3,
        "mean_b": 300.0,
        "z": -3.0,
        "p": 0.001,
    }
    return {
        "frames": 1001,
        "t_end": 5e6,
        "interval": 5000.0,
        "R": 1.27e-4,
        "fig3": {
            "polygons": 20,
            "n_pore": 10,
            "n_annihilated": 8,
            "n_merged": 2,
            "median_pore": 2.0,
            "median_annihilated": 0.5,
            "U": 70.0,
            "p": 0.001,
        },
        "fig4": {
            "frac_attractive_5000": 0.9,
            "frac_attractive_25000": 0.4,
            "t_frac_5000": 5000.0,
            "t_frac_25000": 25000.0,
            "frac_attractive_first": 1.0,
            "frac_attractive_last": 0.45,
            "cv_early": 0.5,
            "cv_late": 0.9,
            "cv_early_frames": 5,
            "cv_late_frames": 100,
            "t_late_from": 4.5e6,
            "cv_p": 0.001,
        },
        "rings": {
            "rings": 40,
            "ring_size_min": 7,
            "ring_size_max": 30,
            "frames_with_rings": 20,
            "largest_per_frame_median": 17.0,
            "ring_size_median": 9.0,
            "ratio_median": 0.95,
            "n_small": 10,
            "n_large": 30,
            "dev_small": 0.05,
            "dev_large": 0.3,
            "dev_p": 0.001,
        },
        "thresholds": {f: thr(float(f)) for f in FACTORS},
        "refined": {
            "new_high": [
                {
                    "name": f"new_high_{k}",
                    "interval": 300.0,
                    "rise": 100.0,
                    "decay": 5000.0,
                    "decay_censored": 0.0,
                }
                for k in (1, 2, 3)
            ],
            "chain_decay": [
                {
                    "name": f"chain_decay_{k}",
                    "interval": 300.0,
                    "fall": 3000.0,
                    "fall_intervals": 10.0,
                }
                for k in (1, 2, 3)
            ],
            "lifetimes": life,
        },
    }


def f1(od_force: float = 1e-5, n_l2: float = 0.02, jac: float = 0.95) -> dict:
    rows = [
        {
            "benchmark": n,
            "dt": dt,
            "N_l2_vs_dt0.01": n_l2 if dt != 0.01 else 0.0,
            "high_jaccard_vs_dt0.01": jac,
            "mean_absN_Fs": 0.25,
            "pos_rms_rel_vs_overdamped": 0.4,
        }
        for n in ("random50", "regular50")
        for dt in (1.0, 0.1, 0.01)
    ]
    return {
        "rows": rows,
        "random50_overdamped": {"mean_absN_Fs": od_force},
        "regular50_overdamped": {"mean_absN_Fs": 0.5 * od_force},
    }


def f2(random: float = 1.0, regular: float = 0.3, od_force: float = 1e-5) -> dict:
    out = {}
    for f in FACTORS:
        out[f"random50_chain_fraction_{f}"] = random
        out[f"regular50_chain_fraction_{f}"] = regular
        out[f"random50_overdamped_chain_fraction_{f}"] = random
        out[f"regular50_overdamped_chain_fraction_{f}"] = regular
    for n in ("random50", "regular50"):
        out[f"{n}_overdamped_force_max"] = od_force
    return out


def verdict(
    key: str,
    m: dict | None,
    fig1: dict | None = None,
    fig2: dict | None = None,
    integ: str = "explicit",
) -> str:
    runs = {} if m is None else {integ: m}
    rows = {r["key"]: r for r in cl.claims_table(fig1, fig2, runs)}
    assert key in rows, f"no row {key}"
    return cl.verdict_class(rows[key][f"{integ}_verdict"])


def setp(path: str, value):
    """A mutation of the good summary: set the item at a dotted path (None: delete it)."""

    def mutate(m: dict) -> dict:
        m = copy.deepcopy(m)
        *head, last = path.split(".")
        d = m
        for k in head:
            d = d[k] if not isinstance(d, list) else d[int(k)]
        if value is None:
            del d[last]
        elif isinstance(d, list):
            d[int(last)] = value
        else:
            d[last] = value
        return m

    return mutate


def each(path_tail: str, value):
    """Set the item in every threshold's summary."""

    def mutate(m: dict) -> dict:
        m = copy.deepcopy(m)
        for f in FACTORS:
            d = m["thresholds"][f]
            *head, last = path_tail.split(".")
            for k in head:
                d = d[k]
            d[last] = value
        return m

    return mutate


def several(*muts):
    def mutate(m):
        for f in muts:
            m = f(m)
        return m

    return mutate


H, F, T = cl.HOLDS, cl.FAILS, cl.NOT_TESTED
RUN_CASES = [
    ("fig3", None, H),
    ("fig3", setp("fig3.p", 0.2), F),
    ("fig3", setp("fig3.n_annihilated", 2), T),
    ("fig3", setp("fig3.n_pore", 1), T),
    ("fig3", setp("fig3.polygons", 0), T),
    ("fig4", None, H),
    ("fig4", setp("fig4.frac_attractive_25000", 0.88), F),
    ("fig4", setp("fig4.t_frac_25000", 5000.0), T),
    ("fig4cv", None, H),
    ("fig4cv", setp("fig4.cv_late", 0.55), F),
    ("fig4cv", setp("fig4.cv_p", 0.3), F),
    ("fig4cv", setp("fig4.cv_early_frames", 1), T),
    ("fig5", None, H),
    ("fig5", setp("rings.ring_size_min", 8), F),
    ("fig5", setp("rings.largest_per_frame_median", 40.0), F),
    ("fig5", setp("rings.largest_per_frame_median", 9.0), F),
    ("fig5", setp("rings.rings", 0), F),
    ("fig6", None, H),
    ("fig6", setp("rings.ratio_median", 0.4), F),
    ("fig6", setp("rings.ratio_median", math.nan), T),
    ("fig6small", None, H),
    ("fig6small", setp("rings.dev_p", 0.5), F),
    ("fig6small", setp("rings.dev_small", 0.4), F),  # p small, but the median is not smaller
    ("fig6small", setp("rings.n_small", 2), T),
    ("fig6dense", None, H),
    ("fig6dense", setp("refined.lifetimes.p", 0.4), F),
    ("fig6dense", setp("refined.lifetimes.n_b", 2), T),
    ("fig6dense", setp("refined", None), T),
    ("fig7", None, H),
    (
        "fig7",
        setp(
            "refined.new_high",
            [
                {
                    "name": "a",
                    "interval": 300.0,
                    "rise": 2000.0,
                    "decay": 5000.0,
                    "decay_censored": 0.0,
                }
            ]
            * 2,
        ),
        F,
    ),
    (
        "fig7",
        setp(
            "refined.new_high",
            [
                {
                    "name": "a",
                    "interval": 300.0,
                    "rise": 2000.0,
                    "decay": 5000.0,
                    "decay_censored": 1.0,
                }
            ]
            * 2,
        ),
        T,
    ),
    ("fig7", setp("refined.new_high", []), T),
    (
        "fig7",
        setp(
            "refined.new_high",
            [
                {
                    "name": "a",
                    "interval": 300.0,
                    "rise": 2000.0,
                    "decay": 5000.0,
                    "decay_censored": 0.0,
                    "amplitude_rel": 0.1,
                }
            ]
            * 3,
        ),
        T,
    ),
    ("fig7", setp("refined", None), T),
    ("fig8", None, H),
    (
        "fig8",
        setp(
            "refined.chain_decay",
            [{"name": "c", "interval": 300.0, "fall": 300.0, "fall_intervals": 1.0}] * 3,
        ),
        F,
    ),
    ("fig8", setp("refined.chain_decay", []), T),
    ("fig9age", None, H),
    ("fig9age", setp("thresholds.1.next_frame_repulsive", 55), F),
    (
        "fig9age",
        several(
            setp("thresholds.1.next_frame_repulsive", 0),
            setp("thresholds.1.next_frame_attractive", 0),
        ),
        T,
    ),
]
for f in FACTORS:
    RUN_CASES += [
        (f"fig6life@{f}", None, H),
        (f"fig6life@{f}", each("lifetimes.p", 0.5), F),
        (f"fig6life@{f}", each("lifetimes.n_a", 1), T),
        (f"fig7far@{f}", None, H),
        (f"fig7far@{f}", each("distance_p", 0.5), F),
        (f"fig7far@{f}", each("distance_new_median_R", 1.0), F),
        (f"fig7far@{f}", each("n_new_high_distances", 0), T),
        (f"fig8opp@{f}", None, H),
        (f"fig8opp@{f}", each("decayed_opposite", 4), F),  # 0.4 < 0.5
        (f"fig8opp@{f}", each("decayed_same", 9), F),  # own sign more often
        (f"fig8opp@{f}", each("decayed_chains", 2), T),
        (f"fig9@{f}", None, H),
        (f"fig9@{f}", each("new_high", 80), F),
        (f"fig9@{f}", each("new_contacts", 0), T),
        (f"fig9split@{f}", None, H),
        (f"fig9split@{f}", each("new_high_repulsive", 20), F),
        (
            f"fig9split@{f}",
            several(each("new_high_repulsive", 0), each("new_high_attractive", 0)),
            T,
        ),
        (f"fig6life@{f}", setp("thresholds", {}), T),
    ]


@pytest.mark.parametrize("key,mutate,expected", RUN_CASES)
def test_run_rows(key, mutate, expected):
    m = good() if mutate is None else mutate(good())
    assert verdict(key, m, f1(), f2()) == expected
    # the other integrator's column is "not run", and so is every column without runs
    assert verdict(key, m, f1(), f2(), integ="overdamped") == expected
    rows = {r["key"]: r for r in cl.claims_table(f1(), f2(), {"explicit": m})}
    assert rows[key]["overdamped_verdict"] == cl.NOT_RUN
    assert rows[key]["depends_on_inertia"] == "cannot tell: overdamped not run"


def test_every_row_has_a_case():
    keys = {c.key for c in cl.CLAIMS}
    tested = {k for k, _, _ in RUN_CASES} | {"fig1", "threshold"} | {f"fig2@{f}" for f in FACTORS}
    assert keys == tested
    for k in keys - {"fig1", "threshold"} - {f"fig2@{f}" for f in FACTORS}:
        got = {e for kk, _, e in RUN_CASES if kk == k}
        assert H in got and (F in got or k in ()), f"{k}: no failing case"
    assert all(c.criterion and c.measured for c in cl.CLAIMS)


@pytest.mark.parametrize("f", FACTORS)
def test_fig2_rows(f):
    key = f"fig2@{f}"
    assert verdict(key, None, f1(), f2()) == H
    assert verdict(key, None, f1(), f2(regular=0.6)) == F
    assert verdict(key, None, f1(), f2(random=0.7)) == F
    bad = f2()
    del bad[f"random50_chain_fraction_{f}"]
    assert verdict(key, None, f1(), bad) == T
    assert verdict(key, None, f1(), None) == cl.NOT_RUN
    # overdamped: no force network above the floor, no chains
    assert verdict(key, None, f1(), f2(), integ="overdamped") == F
    assert verdict(key, None, f1(), f2(od_force=0.1), integ="overdamped") == H


def test_fig1_row():
    assert verdict("fig1", None, f1(), f2()) == H
    assert verdict("fig1", None, f1(n_l2=0.5), f2()) == F
    assert verdict("fig1", None, f1(jac=0.5), f2()) == F
    assert verdict("fig1", None, f1(), f2(), integ="overdamped") == H  # trivially
    assert verdict("fig1", None, f1(od_force=0.1), f2(), integ="overdamped") == T
    assert verdict("fig1", None, None, None) == cl.NOT_RUN


def test_threshold_row_names_the_matching_threshold():
    m = good()
    rows = {r["key"]: r for r in cl.claims_table(f1(), f2(), {"explicit": m})}
    assert rows["threshold"]["explicit_verdict"] == "holds: at 1, 1.5, 2 <|N_s|>"
    # only 2 <|N_s|> gives the regular benchmark's intermittent chains
    fig2 = f2()
    for f in ("1", "1.5"):
        fig2[f"regular50_chain_fraction_{f}"] = 1.0
    rows = {r["key"]: r for r in cl.claims_table(f1(), fig2, {"explicit": m})}
    assert rows["threshold"]["explicit_verdict"] == "holds: at 2 <|N_s|>"
    m["thresholds"]["2"]["new_high"] = 10
    assert verdict("threshold", m, f1(), fig2) == F
    assert verdict("threshold", m, f1(), None) == T
    rows = {r["key"]: r for r in cl.claims_table(f1(), fig2, {"overdamped": m})}
    assert rows["threshold"]["explicit_verdict"] == cl.NOT_RUN


def test_depends_on_inertia_follows_the_two_columns():
    shift, none = good(), setp("fig4.frac_attractive_25000", 0.9)(good())
    rows = {
        r["key"]: r for r in cl.claims_table(f1(), f2(), {"explicit": shift, "overdamped": none})
    }
    assert rows["fig4"]["depends_on_inertia"] == "yes: holds with explicit DEM only"
    assert rows["fig5"]["depends_on_inertia"] == "no: holds in both"
    rows = {
        r["key"]: r for r in cl.claims_table(f1(), f2(), {"explicit": none, "overdamped": shift})
    }
    assert rows["fig4"]["depends_on_inertia"] == "yes: holds with the overdamped integrator only"
    # without runs only the benchmark rows, which need none
    assert [r["key"] for r in cl.claims_table(f1(), f2(), {})] == ["fig1"] + [
        f"fig2@{f}" for f in FACTORS
    ]


def test_rows_are_plain_and_unique():
    rows = cl.evaluate_claims(
        explicit=good(), overdamped=good(), fifty={"fig1": f1(), "fig2": f2()}
    )
    assert len({r["figure"] for r in rows}) == len(rows) == len(cl.CLAIMS)
    for r in rows:
        assert set(r) == {
            "key",
            "claim",
            "figure",
            "measured",
            "criterion",
            "high_force",
            "explicit_value",
            "explicit_verdict",
            "overdamped_value",
            "overdamped_verdict",
            "depends_on_inertia",
        }
        assert all(isinstance(v, str) for v in r.values())
    text = cl.claims_text(rows)
    assert len(text.splitlines()) == 2 + len(rows)
    md = cl.claims_markdown(rows)
    assert len(md.splitlines()) == 2 + len(rows)
    assert cr.fmt(float("nan")) == "-"
