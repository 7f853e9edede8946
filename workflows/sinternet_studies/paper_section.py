"""The report section of study ``paper`` (:mod:`sinternet_studies.paper`): Fig. 1 and 2 of the
50-particle benchmarks, Fig. 3-9 of each 500-particle run and the claims table.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from sinternet_studies.claims import claims_markdown
from sinternet_studies.common import fmt, md_table


def section_paper(
    f1: Mapping, f2: Mapping, runs: Mapping, claims: Sequence[Mapping], fast: bool
) -> str:
    L = ["## The paper reproduced", ""]
    if fast:
        L += ["*Fast mode: coarse Fig. 2 series.*", ""]
    L += _fifty_lines(f1, f2)
    for key, r in runs.items():
        L += _run_lines(key, r)
    L += [
        "### Claims of the paper",
        "",
        "One row per claim. Explicit DEM: the 50-particle runs above and `--run`; overdamped: "
        "the overdamped reference of the same packings and `--run-overdamped`. The last column "
        "is computed from the two verdicts: yes when one holds and the other does not, no when "
        "they agree, cannot tell when a run is missing or cannot decide the claim.",
        "",
        claims_markdown(claims),
        "",
    ]
    if not runs:
        L += [
            "(The 500-particle rows need a run: `make run`, then `sinternet report paper --run "
            "runs/paper500`.)",
            "",
        ]
    return "\n".join(L) + "\n"


def _fifty_lines(f1: Mapping, f2: Mapping) -> list[str]:
    """Fig. 1 and 2: the 50-particle benchmarks."""
    L: list[str] = []
    L += [
        "Force networks in the paper's convention: red = attractive (N_s < 0, the paper's "
        "'compressive'), black = repulsive (N_s > 0, 'tensile'), line width ∝ |N_s| / <|N_s|>.",
        "",
        "### Fig. 1: the 50-particle benchmarks at t = 98 s",
        "",
        f"One mass for all three steps: the stability rule for dt = 1 s with the necks at 98 s "
        f"(random50 {fmt(f1['random50_mass'], 2)} kg, regular50 {fmt(f1['regular50_mass'], 2)} "
        "kg), as the paper changes only dt. Last column: the inertia-free (overdamped) answer.",
        "",
        f"![Fig. 1](paper/{f1['figure']})",
        "",
    ]
    hdr = [
        "benchmark",
        "dt (s)",
        "steps",
        "median |dx|/R vs dt=0.01",
        "max |dx|/R",
        "N_s rel. L2 vs dt=0.01",
        "high-force Jaccard",
        "RMS |dx| rel. vs overdamped",
        "<|N_s|>/F_s",
        "attractive fraction",
        "chains",
    ]
    L += [
        md_table(
            hdr,
            [
                [
                    q["benchmark"],
                    fmt(q["dt"]),
                    q["steps"],
                    fmt(q["pos_median_vs_dt0.01"]),
                    fmt(q["pos_max_vs_dt0.01"]),
                    fmt(q["N_l2_vs_dt0.01"]),
                    fmt(q["high_jaccard_vs_dt0.01"]),
                    fmt(q["pos_rms_rel_vs_overdamped"]),
                    fmt(q["mean_absN_Fs"]),
                    fmt(q["frac_attractive"]),
                    q["chains"],
                ]
                for q in f1["rows"]
            ],
        ),
        "",
        "Overdamped at 98 s: <|N_s|>/F_s = "
        + ", ".join(
            f"{n} {fmt(f1[f'{n}_overdamped']['mean_absN_Fs'])}" for n in ("random50", "regular50")
        )
        + " - with equal initial necks the inertia-free layer contracts uniformly and every "
        "neck is balanced, so the force network of explicit DEM at this time is inertia.",
        "",
        "### Fig. 2: random vs regular, dt = 1 s",
        "",
        f"Mass by the stability rule for dt = 1 s with the necks at 1e4 s (random50 "
        f"{fmt(f2['random50_mass'], 2)} kg, regular50 {fmt(f2['regular50_mass'], 2)} kg).",
        "",
        f"![Fig. 2](paper/{f2['figures'][0]})",
        f"![chains](paper/{f2['figures'][1]})",
        "",
        f"- random50: high-force chains in {f2['random50_chain_fraction']:.0%} of the frames; "
        f"regular50: {f2['regular50_chain_fraction']:.0%} (first {fmt(f2['regular50_first_chain'])}"
        f" s, last {fmt(f2['regular50_last_chain'])} s). Late coefficient of variation of |N_s|: "
        f"random {fmt(f2['random50_cv_late'])}, regular {fmt(f2['regular50_cv_late'])}.",
        "",
    ]
    return L


def _run_lines(key: str, r: Mapping) -> list[str]:
    """The part of a 500-particle run (``key``: its integrator): Fig. 3-9."""
    d = f"paper/run_{key}"
    L: list[str] = []
    L += [
        f"### The 500-particle layer ({key}: `{r['run_dir']}`)",
        "",
        f"{r['frames']} analysed frames up to t = {r['t_end']:.4g} s; run: "
        + ", ".join(f"{k} {fmt(v) if not isinstance(v, str) else v}" for k, v in r["run"].items())
        + ".",
        "",
        f"![Fig. 3]({d}/fig3_contact_network.png)",
        "",
    ]
    L += _polygon_lines(r)
    for fig, cap in (
        ("fig4_force_networks.png", "Fig. 4: force networks"),
        ("fig4_attractive_fraction.png", "attractive/repulsive fractions"),
        ("fig5_force_rings.png", "Fig. 5: force rings"),
        ("fig6_rings_lifetimes.png", "Fig. 6: F_in/F_on and lifetimes"),
        ("fig9_new_contacts.png", "Fig. 9: new contacts"),
        ("run_series.png", "series"),
        ("force_network.gif", "animation"),
    ):
        if fig in r["figures"]:
            L += [f"![{cap}]({d}/{fig})", ""]
    L += _event_lines(r.get("events") or {}, d)
    return L


def _polygon_lines(r: Mapping) -> list[str]:
    """Fig. 3 of a run: the fates of the first frame's closed polygons (>= 4 sides)."""
    L: list[str] = []
    if r.get("polygons"):
        f3 = r["measures"]["fig3"]
        L += [
            f"All {f3['polygons']} closed polygons of >= 4 sides of the first frame were "
            f"tracked: {f3['n_pore']} keep a pore (median initial pore "
            f"{fmt(f3['median_pore'])} R^2), {f3['n_annihilated']} were annihilated "
            f"(cut into triangles; median {fmt(f3['median_annihilated'])} R^2), "
            f"{f3['n_merged']} merged into a larger face; one-sided Mann-Whitney U test "
            f"of the initial pore area, kept > annihilated: p = {fmt(f3['p'], 2)}. The "
            "figure highlights the four largest and the four smallest:",
            "",
            md_table(
                [
                    "polygon",
                    "sides",
                    "initial pore / R^2",
                    "final pore / R^2",
                    "final/initial",
                    "faces inside",
                    "triangles inside",
                    "largest face inside",
                    "fate",
                ],
                [
                    [
                        q["polygon"],
                        q["sides"],
                        fmt(q["initial_pore_area_R2"]),
                        fmt(q["final_pore_area_R2"]),
                        fmt(q["final_over_initial"]),
                        q["inside_final"],
                        q["triangles_final"],
                        q["max_sides_final"],
                        q["fate"],
                    ]
                    for q in r["polygons"]
                ],
            ),
            "",
        ]
    else:
        L += ["No closed polygon of >= 4 sides in the first frame (nothing to track).", ""]
    return L


def _event_lines(ev: Mapping, d: str) -> list[str]:
    """Fig. 7/8 of a run: its refined event windows and their figures (folder ``d``)."""
    L: list[str] = []
    L += ["#### Fig. 7/8: a new high force, a decaying high-force chain (dense re-runs)", ""]
    if not ev.get("figures"):
        L += [f"({ev.get('note') or 'no refined events'}.)", ""]
    else:
        L += [
            "Each event was re-run from the run's last restart file before it with dense "
            "output over its window (`sinternet refine`): the event is bracketed by the "
            "dense frames instead of the coarse ones.",
            "",
            md_table(
                [
                    "event",
                    "kind",
                    "window (s)",
                    "coarse interval (s)",
                    "dense interval (s)",
                    "event between (s)",
                ],
                [
                    [
                        name,
                        e.get("kind", ""),
                        f"{fmt(e['window'][0])} - {fmt(e['window'][1])}" if e.get("window") else "",
                        fmt(e.get("coarse_interval")),
                        fmt(e.get("dense_interval")),
                        f"{fmt(e['bracket'][0])} - {fmt(e['bracket'][1])}"
                        if e.get("bracket")
                        else "",
                    ]
                    for name, e in ev["events"].items()
                ],
            ),
            "",
        ]
        for name, fig in ev["figures"].items():
            L += [f"![{name}]({d}/events/{fig})", ""]
    return L
