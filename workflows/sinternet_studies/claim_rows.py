"""The rows of the claims table: each claim of the paper, its measure and its criterion.

Each row is a :class:`Claim`: the claim in the paper's words, the measure, the criterion (with
its numbers, so that every verdict can fail) and the function that evaluates it for one
integrator from

* ``f1``, ``f2``: the Fig. 1 / Fig. 2 results of the 50-particle benchmarks
  (:func:`sinternet_studies.paper.study_paper`), or None;
* ``runs[integrator]``: the measures of an analysed 500-particle run
  (:func:`sinternet_studies.claim_measures.run_measures`), or absent.

The threshold-dependent rows (chains, high forces) are stated at every factor of
:data:`~sinternet.network.forces.HIGH_FACTORS`; the strong network of the granular literature
(forces above the mean) is the factor 1.
"""

from __future__ import annotations

from sinternet.network.forces import HIGH_FACTORS, STRONG_NETWORK_FACTOR
from sinternet_studies.claim_builders import (
    fig1,
    fig2,
    fig3,
    fig4_shift,
    fig4_uniformity,
    fig5_sizes,
    fig6_dense,
    fig6_lifetimes,
    fig6_ratio,
    fig6_small,
    fig7_far,
    fig7_sudden,
    fig8_gradual,
    fig8_opposite,
    fig9_age,
    fig9_high,
    fig9_split,
    threshold_match,
)
from sinternet_studies.claim_criteria import (
    AGE_SHIFT,
    ALPHA,
    CV_RATIO,
    GRADUAL_INTERVALS,
    LARGEST_RING,
    MIN_GROUP,
    MIN_RISE,
    MOST,
    NEW_HIGH,
    OPPOSITE_FRAMES,
    RANDOM_CHAINS,
    RATIO_RANGE,
    REGULAR_CHAINS,
    REPULSIVE_MAJORITY,
    SHIFT_DROP,
    SMALLEST_RING,
    SUDDEN,
    Claim,
    fmt,
)

#: The criteria, the row type and the evaluators (in :mod:`sinternet_studies.claim_criteria`
#: and :mod:`sinternet_studies.claim_builders`) are re-exported here with the rows.
__all__ = [
    "AGE_SHIFT",
    "ALPHA",
    "CLAIMS",
    "CV_RATIO",
    "Claim",
    "GRADUAL_INTERVALS",
    "LARGEST_RING",
    "MIN_GROUP",
    "MIN_RISE",
    "MOST",
    "NEW_HIGH",
    "OPPOSITE_FRAMES",
    "RANDOM_CHAINS",
    "RATIO_RANGE",
    "REGULAR_CHAINS",
    "REPULSIVE_MAJORITY",
    "SHIFT_DROP",
    "SMALLEST_RING",
    "SUDDEN",
    "all_claims",
    "fig1",
    "fig2",
    "fig3",
    "fig4_shift",
    "fig4_uniformity",
    "fig5_sizes",
    "fig6_dense",
    "fig6_lifetimes",
    "fig6_ratio",
    "fig6_small",
    "fig7_far",
    "fig7_sudden",
    "fig8_gradual",
    "fig8_opposite",
    "fig9_age",
    "fig9_high",
    "fig9_split",
    "fmt",
    "threshold_match",
]


def _per_factor() -> list[Claim]:
    rows: list[Claim] = []
    for f in HIGH_FACTORS:
        hf = f"{f:g} <|N_s|>" + (" (strong network)" if f == STRONG_NETWORK_FACTOR else "")
        sfx = "" if f == 1.0 else f", {f:g}x"
        rows += [
            Claim(
                f"fig2@{f:g}",
                f"Fig. 2{sfx}",
                "Random: high-force chains at every moment; regular: only at an intermediate time",
                "50-particle benchmarks to 1e4 s at dt = 1 s: fraction of the frames with a "
                "high-force chain of >= 3 particles",
                f"random > {RANDOM_CHAINS:.0%} and regular < {REGULAR_CHAINS:.0%}",
                hf,
                fig2(f),
            ),
            Claim(
                f"fig6life@{f:g}",
                f"Fig. 6 lifetimes{sfx}",
                "Force rings live longer than linear chains",
                "ring and chain tracks of the run's frames: lifetime = frames "
                "seen x frame interval (censored at the end), Kaplan-Meier survival",
                f"one-sided log-rank p < {ALPHA} (>= {MIN_GROUP} tracks each)",
                hf,
                fig6_lifetimes(f),
            ),
            Claim(
                f"fig7far@{f:g}",
                f"Fig. 7 distance{sfx}",
                "A new high force often appears far from the existing ones",
                "distance from a new high-force contact to the "
                "nearest contact high in the previous frame, vs the same for every other "
                "contact",
                f"new ones farther: median larger and one-sided Mann-Whitney p < {ALPHA}",
                hf,
                fig7_far(f),
            ),
            Claim(
                f"fig8opp@{f:g}",
                f"Fig. 8 opposite sign{sfx}",
                "After a high-force chain "
                "decays, in most cases a force of the opposite sign arises at the same place",
                "decayed chains (track ends, <= half its contacts still high) with a high "
                "force of the opposite sign between two of their particles within 5 frames",
                f"fraction > {MOST}, and more often than one of the chain's own sign",
                hf,
                fig8_opposite(f),
            ),
            Claim(
                f"fig9@{f:g}",
                f"Fig. 9{sfx}",
                "A new contact carries a high force (172 of 175)",
                "new contacts (absent in the previous frame) with a high force",
                f">= {NEW_HIGH:.0%} of the new contacts",
                hf,
                fig9_high(f),
            ),
            Claim(
                f"fig9split@{f:g}",
                f"Fig. 9 split{sfx}",
                "Of those, 100 are repulsive and 72 attractive",
                "sign of the new high-force contacts when first seen",
                f"repulsive share > {REPULSIVE_MAJORITY}",
                hf,
                fig9_split(f),
            ),
        ]
    return rows


def _rows_threshold_to_fig6() -> list[Claim]:
    """The rows between Fig. 2 and the Fig. 6 lifetimes that take no force threshold: the
    threshold row, Fig. 3, 4, 5 and the Fig. 6 ring ratios."""
    return [
        Claim(
            "threshold",
            "Fig. 2/9 threshold",
            "The paper's pictures match one high-force threshold",
            "Fig. 2 and Fig. 9 rows at each threshold",
            "some threshold satisfies both",
            "each",
            threshold_match,
        ),
        Claim(
            "fig3",
            "Fig. 3",
            "Pores form in large contact polygons; small ones shrink and disappear",
            "every closed polygon of >= 4 sides of the first frame: keeps a pore "
            "(a face of >= 4 sides inside at the end) or annihilated (cut into triangles, or "
            "collapsed); initial pore area by fate",
            f"one-sided Mann-Whitney p < {ALPHA} (kept larger; >= {MIN_GROUP} of each fate)",
            "-",
            fig3,
        ),
        Claim(
            "fig4",
            "Fig. 4",
            "Attractive ('compressive') contacts turn repulsive "
            "('tensile') between 5000 and 25000 steps",
            "fraction of attractive contacts (N_s < 0) at the frames nearest 5000 s and 25000 s",
            f"falls by >= {SHIFT_DROP}",
            "-",
            fig4_shift,
        ),
        Claim(
            "fig4cv",
            "Fig. 4 uniformity",
            "The forces distribute much more non-uniformly with increasing time",
            "coefficient of variation of |N_s| per frame, "
            "5000-25000 s vs the last 10 % of the frames",
            f"late median >= {CV_RATIO} x early and one-sided Mann-Whitney p < {ALPHA}",
            "-",
            fig4_uniformity,
        ),
        Claim(
            "fig5",
            "Fig. 5/6",
            "Force rings from 7 particles (1 inside, 6 on the boundary) up to about 17",
            "particles of every force ring of every frame; each frame's largest ring",
            f"smallest {SMALLEST_RING}; the median of a frame's largest "
            f"{LARGEST_RING[0]}-{LARGEST_RING[1]}",
            "-",
            fig5_sizes,
        ),
        Claim(
            "fig6",
            "Fig. 6 F_in/F_on",
            "F_in/F_on ~ 1",
            "F_in/F_on of every ring",
            f"median in {RATIO_RANGE[0]:.2f}-{RATIO_RANGE[1]:.2f}",
            "-",
            fig6_ratio,
        ),
        Claim(
            "fig6small",
            "Fig. 6 smallest rings",
            "F_in/F_on closest to 1 for the smallest rings",
            "|ln F_in/F_on| of the smallest rings (the smallest size with >= 3; the "
            "paper's 7) vs the larger ones",
            f"median smaller and one-sided Mann-Whitney p < {ALPHA} (>= {MIN_GROUP} each)",
            "-",
            fig6_small,
        ),
    ]


def all_claims() -> tuple[Claim, ...]:
    """Every row of the claims table, in the paper's order."""
    per = {c.key: c for c in _per_factor()}

    def fam(prefix: str) -> list[Claim]:
        return [per[f"{prefix}@{f:g}"] for f in HIGH_FACTORS]

    rows = [
        Claim(
            "fig1",
            "Fig. 1",
            "Force networks at t = 98 s do not depend on dt (1, 0.1, 0.01 s)",
            "50-particle benchmarks at one mass: relative L2 of N_s and "
            "Jaccard overlap of the high-force contacts, dt = 1 vs 0.01 s",
            "L2 < 0.1 and Jaccard > 0.8",
            "1 <|N_s|>",
            fig1,
        )
    ]
    rows += fam("fig2")
    rows += _rows_threshold_to_fig6()
    rows += fam("fig6life")
    rows += [
        Claim(
            "fig6dense",
            "Fig. 6 lifetimes, dense",
            "Force rings live longer than linear chains",
            "ring and chain tracks born inside the refined windows "
            "(dense frames), Kaplan-Meier survival",
            f"one-sided log-rank p < {ALPHA}",
            "the run's (1 <|N_s|>)",
            fig6_dense,
        ),
        Claim(
            "fig7",
            "Fig. 7",
            "A high-force chain appears suddenly",
            "rise (10->90 %) and decay (90->10 %) times of |N_s| of the new high force "
            "in the refined windows (rises of >= 0.5 <|N_s|>)",
            f"rise < {SUDDEN} x decay in most windows",
            "the run's (1 <|N_s|>)",
            fig7_sudden,
        ),
    ]
    rows += fam("fig7far")
    rows += [
        Claim(
            "fig8",
            "Fig. 8",
            "A high-force chain decays gradually",
            "90->10 % fall time of the chain's mean |N_s| in the refined windows",
            f">= {GRADUAL_INTERVALS:g} dense frame intervals in most windows",
            "the run's (1 <|N_s|>)",
            fig8_gradual,
        )
    ]
    rows += fam("fig8opp") + fam("fig9") + fam("fig9split")
    rows += [
        Claim(
            "fig9age",
            "Fig. 9 split explained",
            "The repulsive/attractive split of the "
            "new high forces depends on when a new contact is counted",
            "repulsive share of the new high forces when first seen and of the same "
            "contacts one frame later",
            f"they differ by >= {AGE_SHIFT}",
            "1 <|N_s|>",
            fig9_age,
        )
    ]
    return tuple(rows)


#: Every row of the claims table.
CLAIMS: tuple[Claim, ...] = all_claims()
