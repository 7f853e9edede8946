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

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from sinternet.network.forces import HIGH_FACTORS, STRONG_NETWORK_FACTOR
from sinternet_studies.verdicts import FAILS, FORCE_FLOOR, HOLDS, NOT_TESTED, PACKINGS, Verdict

#: Significance level of every rank test.
ALPHA = 0.05
#: Smallest group a rank test is run on.
MIN_GROUP = 3
#: Fig. 2: chains in more than this fraction of the random frames ...
RANDOM_CHAINS = 0.8
#: ... and in fewer than this fraction of the regular frames.
REGULAR_CHAINS = 0.5
#: Fig. 4: the attractive fraction falls by at least this much from 5000 to 25000 s.
SHIFT_DROP = 0.05
#: Fig. 4: "much more non-uniform": the late median CV of |N_s| at least this times the early.
CV_RATIO = 1.2
#: Fig. 5: the smallest ring (1 inside, 6 on the boundary).
SMALLEST_RING = 7
#: Fig. 5: "up to about 17" particles: the median over the frames of a frame's largest ring
#: within this range.
LARGEST_RING = (12, 25)
#: Fig. 6: F_in/F_on ~ 1: the median within this range.
RATIO_RANGE = (2.0 / 3.0, 1.5)
#: Fig. 7: "suddenly": rise time below this fraction of the decay time.
SUDDEN = 0.2
#: Fig. 7: a window counts when the force rises by at least this many <|N_s|> (of the window).
MIN_RISE = 0.5
#: Fig. 8: "gradually": the 90 -> 10 % fall spans at least this many dense frame intervals.
GRADUAL_INTERVALS = 3.0
#: Fig. 8: "in most cases".
MOST = 0.5
#: Fig. 8: frames after the decay searched (:data:`sinternet_studies.claim_measures.OPPOSITE_WINDOW`).
OPPOSITE_FRAMES = 5
#: Fig. 9: the paper's 172 of 175 new contacts carry a high force: at least this fraction.
NEW_HIGH = 0.9
#: Fig. 9 split: the paper's 100 repulsive of 172: a repulsive majority.
REPULSIVE_MAJORITY = 0.5
#: Fig. 9 split explained: the repulsive share of the same contacts one frame later differs
#: from the share at first sight by at least this much.
AGE_SHIFT = 0.2


def fmt(x: Any, digits: int = 3) -> str:
    """A number in ``digits`` significant digits (``-`` for None / NaN)."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:.{digits}g}" if isinstance(x, float) else str(x)


def _p(p: float) -> str:
    return "-" if not math.isfinite(p) else f"{p:.2g}"


def _share(a: int, b: int) -> float:
    return a / (a + b) if a + b else math.nan


@dataclass(frozen=True)
class Claim:
    """One row of the claims table.

    Attributes
    ----------
    key : str
        Unique id of the row (``fig2@1.5``, ...).
    figure : str
        The paper's figure (unique per row: a threshold suffix where there are several).
    claim : str
        The claim, in the paper's words.
    measured : str
        The measure.
    criterion : str
        The criterion of ``holds``, with its numbers.
    high_force : str
        The high-force threshold of the row (``"-"`` when it uses none).
    evaluate : callable
        ``evaluate(ctx, integrator) -> Verdict | None`` (None: the data needed are missing).
    """

    key: str
    figure: str
    claim: str
    measured: str
    criterion: str
    high_force: str
    evaluate: Callable[[Mapping[str, Any], str], Verdict | None]


def _run(ctx: Mapping[str, Any], integ: str) -> Mapping[str, Any] | None:
    return (ctx.get("runs") or {}).get(integ)


def _thr(m: Mapping[str, Any], factor: float) -> Mapping[str, Any] | None:
    return (m.get("thresholds") or {}).get(f"{factor:g}")


# ---------------------------------------------------------------------------- Fig. 1 and 2


def fig1(ctx: Mapping[str, Any], integ: str) -> Verdict | None:
    """Fig. 1: force networks at 98 s do not depend on dt (1, 0.1, 0.01 s)."""
    f1 = ctx.get("f1")
    if not f1:
        return None
    od_force = max(f1[f"{n}_overdamped"]["mean_absN_Fs"] for n in PACKINGS)
    if integ == "overdamped":
        value = f"<|N_s|>/F_s = {od_force:.2g} at 98 s (the overdamped reference)"
        if od_force < FORCE_FLOOR:
            return Verdict(value, f"{HOLDS}: trivially, no force network to depend on dt")
        return Verdict(
            value,
            f"{NOT_TESTED}: the benchmarks ran the overdamped integrator "
            "with one step control only",
        )
    rows = [q for q in f1["rows"] if q["dt"] == 1.0]
    n_l2 = max(q["N_l2_vs_dt0.01"] for q in rows)
    jac = min(q["high_jaccard_vs_dt0.01"] for q in rows)
    vs_od = max(q["pos_rms_rel_vs_overdamped"] for q in rows)
    value = (
        f"dt = 1 vs 0.01 s: relative L2 of N_s <= {n_l2:.2g}, Jaccard >= {jac:.2f}; "
        f"positions {vs_od:.2g} of the displacement away from the inertia-free answer"
    )
    return Verdict(value, HOLDS if (n_l2 < 0.1 and jac > 0.8) else FAILS)


def fig2(factor: float) -> Callable[[Mapping[str, Any], str], Verdict | None]:
    """Fig. 2 at one threshold: random packings have chains at every moment, regular not."""

    def ev(ctx: Mapping[str, Any], integ: str) -> Verdict | None:
        f2 = ctx.get("f2")
        if not f2:
            return None
        pre = "" if integ == "explicit" else "overdamped_"
        fr = f2.get(f"random50_{pre}chain_fraction_{factor:g}")
        fg = f2.get(f"regular50_{pre}chain_fraction_{factor:g}")
        if fr is None or fg is None:
            return Verdict("-", f"{NOT_TESTED}: no chain fractions at {factor:g} <|N_s|>")
        value = f"chains in {fr:.0%} of the random50 frames, {fg:.0%} of the regular50 frames"
        if integ == "overdamped":
            force = max(f2[f"{n}_overdamped_force_max"] for n in PACKINGS)
            if force < FORCE_FLOOR:
                return Verdict(
                    f"<|N_s|>/F_s <= {force:.2g} in every frame",
                    f"{FAILS}: no force network, so no high-force chains",
                )
        return Verdict(value, HOLDS if (fr > RANDOM_CHAINS and fg < REGULAR_CHAINS) else FAILS)

    return ev


# ---------------------------------------------------------------------------- Fig. 3 and 4


def fig3(ctx: Mapping[str, Any], integ: str) -> Verdict | None:
    """Fig. 3: the polygons that keep a pore started larger than the annihilated ones."""
    m = _run(ctx, integ)
    if m is None:
        return None
    f = m["fig3"]
    if not f.get("polygons"):
        return Verdict(
            "no closed polygon of >= 4 sides in the first frame", f"{NOT_TESTED}: nothing to track"
        )
    value = (
        f"{f['polygons']} polygons: {f['n_pore']} keep a pore (median initial pore "
        f"{fmt(f['median_pore'])} R^2), {f['n_annihilated']} annihilated (median "
        f"{fmt(f['median_annihilated'])} R^2), {f['n_merged']} merged; Mann-Whitney "
        f"p = {_p(f['p'])} by t = {m['t_end']:.3g} s"
    )
    if f["n_pore"] < MIN_GROUP or f["n_annihilated"] < MIN_GROUP:
        return Verdict(value, f"{NOT_TESTED}: fewer than {MIN_GROUP} polygons of a fate")
    return Verdict(value, HOLDS if f["p"] < ALPHA else FAILS)


def fig4_shift(ctx: Mapping[str, Any], integ: str) -> Verdict | None:
    """Fig. 4: attractive contacts turn repulsive between 5000 and 25000 s."""
    m = _run(ctx, integ)
    if m is None:
        return None
    f = m["fig4"]
    value = (
        f"attractive fraction {f['frac_attractive_5000']:.2f} at t = "
        f"{f['t_frac_5000']:.3g} s, {f['frac_attractive_25000']:.2f} at "
        f"{f['t_frac_25000']:.3g} s (first {f['frac_attractive_first']:.2f}, last "
        f"{f['frac_attractive_last']:.2f})"
    )
    if f["t_frac_25000"] <= f["t_frac_5000"]:
        return Verdict(
            value,
            f"{NOT_TESTED}: no frames at both times (run to "
            f"{m['t_end']:.3g} s, frames every {fmt(m['interval'])} s)",
        )
    drop = f["frac_attractive_5000"] - f["frac_attractive_25000"]
    return Verdict(value, HOLDS if drop >= SHIFT_DROP else FAILS)


def fig4_uniformity(ctx: Mapping[str, Any], integ: str) -> Verdict | None:
    """Fig. 4: the forces distribute much more non-uniformly with increasing time."""
    m = _run(ctx, integ)
    if m is None:
        return None
    f = m["fig4"]
    value = (
        f"CV of |N_s|: median {fmt(f['cv_early'])} over {f['cv_early_frames']} frames in "
        f"5000-25000 s, {fmt(f['cv_late'])} over the last {f['cv_late_frames']} (from "
        f"{f['t_late_from']:.3g} s); Mann-Whitney p = {_p(f['cv_p'])}"
    )
    if f["cv_early_frames"] < 2 or f["cv_late_frames"] < 2:
        return Verdict(value, f"{NOT_TESTED}: fewer than 2 frames in a window")
    ok = f["cv_late"] >= CV_RATIO * f["cv_early"] and f["cv_p"] < ALPHA
    return Verdict(value, HOLDS if ok else FAILS)


# ---------------------------------------------------------------------------- Fig. 5 and 6


def fig5_sizes(ctx: Mapping[str, Any], integ: str) -> Verdict | None:
    """Fig. 5: rings from 7 particles (1 inside, 6 on the boundary) up to about 17."""
    m = _run(ctx, integ)
    if m is None:
        return None
    r = m["rings"]
    if not r["rings"]:
        return Verdict("no force ring in any frame", f"{FAILS}: no force rings")
    big = r["largest_per_frame_median"]
    value = (
        f"{r['rings']} rings over {r['frames_with_rings']} frames, {r['ring_size_min']} "
        f"to {r['ring_size_max']} particles (median {fmt(r['ring_size_median'])}); a "
        f"frame's largest ring: median {fmt(big)}"
    )
    ok = r["ring_size_min"] == SMALLEST_RING and LARGEST_RING[0] <= big <= LARGEST_RING[1]
    return Verdict(value, HOLDS if ok else FAILS)


def fig6_ratio(ctx: Mapping[str, Any], integ: str) -> Verdict | None:
    """Fig. 6: F_in/F_on ~ 1."""
    m = _run(ctx, integ)
    if m is None:
        return None
    r = m["rings"]
    if not r["rings"] or not math.isfinite(r["ratio_median"]):
        return Verdict("no force ring with forces", f"{NOT_TESTED}: no rings")
    value = f"median F_in/F_on {r['ratio_median']:.2f} over {r['rings']} rings"
    ok = RATIO_RANGE[0] <= r["ratio_median"] <= RATIO_RANGE[1]
    return Verdict(value, HOLDS if ok else FAILS)


def fig6_small(ctx: Mapping[str, Any], integ: str) -> Verdict | None:
    """Fig. 6: F_in/F_on is closest to 1 for the smallest rings."""
    m = _run(ctx, integ)
    if m is None:
        return None
    r = m["rings"]
    value = (
        f"median |ln F_in/F_on| {fmt(r['dev_small'])} for {r['n_small']} "
        f"{r.get('small_size', 7)}-particle rings (the smallest), {fmt(r['dev_large'])} for "
        f"{r['n_large']} larger; Mann-Whitney p = {_p(r['dev_p'])}"
    )
    if r["n_small"] < MIN_GROUP or r["n_large"] < MIN_GROUP:
        return Verdict(value, f"{NOT_TESTED}: fewer than {MIN_GROUP} rings of a kind")
    closer = r["dev_small"] < r["dev_large"]  # the medians agree with the rank test
    return Verdict(value, HOLDS if closer and r["dev_p"] < ALPHA else FAILS)


def _lifetime_verdict(life: Mapping[str, Any], what: str) -> Verdict:
    value = (
        f"{what}: {life['n_a']} ring tracks (Kaplan-Meier median "
        f"{fmt(life['median_a'])} s, mean {fmt(life['mean_a'])} s) vs {life['n_b']} chain "
        f"tracks (median {fmt(life['median_b'])} s, mean {fmt(life['mean_b'])} s); "
        f"log-rank p = {_p(life['p'])}"
    )
    if life["n_a"] < MIN_GROUP or life["n_b"] < MIN_GROUP:
        return Verdict(value, f"{NOT_TESTED}: fewer than {MIN_GROUP} tracks of a kind")
    return Verdict(value, HOLDS if life["p"] < ALPHA else FAILS)


def fig6_lifetimes(factor: float) -> Callable[[Mapping[str, Any], str], Verdict | None]:
    """Fig. 6 at one threshold: rings outlive chains (survival curves, log-rank test)."""

    def ev(ctx: Mapping[str, Any], integ: str) -> Verdict | None:
        m = _run(ctx, integ)
        if m is None:
            return None
        t = _thr(m, factor)
        if t is None:
            return Verdict("-", f"{NOT_TESTED}: not measured at {factor:g} <|N_s|>")
        return _lifetime_verdict(
            t["lifetimes"], f"{m['frames']} frames every {fmt(m['interval'])} s"
        )

    return ev


def fig6_dense(ctx: Mapping[str, Any], integ: str) -> Verdict | None:
    """Fig. 6 in the refined windows: rings outlive chains at the dense frame interval."""
    m = _run(ctx, integ)
    if m is None:
        return None
    ref = m.get("refined")
    if not ref:
        return Verdict("no refined windows", f"{NOT_TESTED}: run sinternet refine first")
    return _lifetime_verdict(ref["lifetimes"], "tracks born inside the dense windows")


# ---------------------------------------------------------------------------- Fig. 7 and 8


def fig7_sudden(ctx: Mapping[str, Any], integ: str) -> Verdict | None:
    """Fig. 7: a high force appears suddenly: rise time much shorter than decay time."""
    m = _run(ctx, integ)
    if m is None:
        return None
    ref = m.get("refined")
    evs = (ref or {}).get("new_high") or []
    if not evs:
        return Verdict("no refined new high forces", f"{NOT_TESTED}: run sinternet refine first")
    small = [e for e in evs if not e.get("amplitude_rel", math.inf) >= MIN_RISE]
    evs = [e for e in evs if e not in small]
    if not evs:
        return Verdict(
            f"{len(small)} refined windows, none with a rise of >= {MIN_RISE} <|N_s|>",
            f"{NOT_TESTED}: no high force appears in the windows",
        )
    sudden = slow = 0
    parts = []
    for e in evs:
        rise, decay, cens = e["rise"], e["decay"], bool(e["decay_censored"])
        if math.isfinite(rise) and math.isfinite(decay) and rise < SUDDEN * decay:
            sudden += 1
        elif math.isfinite(rise) and math.isfinite(decay) and not cens:
            slow += 1
        parts.append(f"{fmt(rise, 2)}/{'>' if cens else ''}{fmt(decay, 2)} s")
    value = (
        f"rise/decay of |N_s| in {len(evs)} dense windows (interval "
        f"{fmt(evs[0]['interval'], 2)} s): "
        + ", ".join(parts)
        + (f" ({len(small)} more with a rise below {MIN_RISE} <|N_s|>)" if small else "")
    )
    if 2 * sudden > len(evs):
        return Verdict(value, HOLDS)
    if 2 * slow >= len(evs):
        return Verdict(value, FAILS)
    return Verdict(value, f"{NOT_TESTED}: decays not seen within the windows")


def fig7_far(factor: float) -> Callable[[Mapping[str, Any], str], Verdict | None]:
    """Fig. 7 at one threshold: a new high force appears far from the existing ones."""

    def ev(ctx: Mapping[str, Any], integ: str) -> Verdict | None:
        m = _run(ctx, integ)
        if m is None:
            return None
        t = _thr(m, factor)
        if t is None:
            return Verdict("-", f"{NOT_TESTED}: not measured at {factor:g} <|N_s|>")
        value = (
            f"distance to the nearest existing high force: median "
            f"{fmt(t['distance_new_median_R'])} R for {t['n_new_high_distances']} new "
            f"high forces vs {fmt(t['distance_control_median_R'])} R for "
            f"{t['n_control_distances']} other contacts; Mann-Whitney p = "
            f"{_p(t['distance_p'])}"
        )
        if t["n_new_high_distances"] < MIN_GROUP or t["n_control_distances"] < MIN_GROUP:
            return Verdict(value, f"{NOT_TESTED}: fewer than {MIN_GROUP} distances")
        ok = t["distance_p"] < ALPHA and t["distance_new_median_R"] > t["distance_control_median_R"]
        return Verdict(value, HOLDS if ok else FAILS)

    return ev


def fig8_gradual(ctx: Mapping[str, Any], integ: str) -> Verdict | None:
    """Fig. 8: a high-force chain decays gradually."""
    m = _run(ctx, integ)
    if m is None:
        return None
    evs = ((m.get("refined") or {}).get("chain_decay")) or []
    evs = [e for e in evs if math.isfinite(e["fall_intervals"])]
    if not evs:
        return Verdict("no refined chain decays", f"{NOT_TESTED}: run sinternet refine first")
    n_grad = sum(e["fall_intervals"] >= GRADUAL_INTERVALS for e in evs)
    value = (
        f"90->10 % fall of the chain's mean |N_s| in {len(evs)} dense windows: "
        + ", ".join(f"{e['fall_intervals']:.1f}" for e in evs)
        + " dense intervals"
    )
    return Verdict(value, HOLDS if 2 * n_grad > len(evs) else FAILS)


def fig8_opposite(factor: float) -> Callable[[Mapping[str, Any], str], Verdict | None]:
    """Fig. 8 at one threshold: in most cases a force of the opposite sign then arises."""

    def ev(ctx: Mapping[str, Any], integ: str) -> Verdict | None:
        m = _run(ctx, integ)
        if m is None:
            return None
        t = _thr(m, factor)
        if t is None:
            return Verdict("-", f"{NOT_TESTED}: not measured at {factor:g} <|N_s|>")
        nd = t["decayed_chains"]
        fd = t["decayed_opposite"] / nd if nd else math.nan
        fs = t["decayed_same"] / nd if nd else math.nan
        value = (
            f"of {nd} decayed chains, {t['decayed_opposite']} ({fmt(fd, 2)}) get a high "
            f"force of the opposite sign between two of their particles within "
            f"{OPPOSITE_FRAMES} frames, {t['decayed_same']} ({fmt(fs, 2)}) one of their "
            "own sign"
        )
        if nd < MIN_GROUP:
            return Verdict(value, f"{NOT_TESTED}: fewer than {MIN_GROUP} decayed chains")
        return Verdict(value, HOLDS if (fd > MOST and fd > fs) else FAILS)

    return ev


# ---------------------------------------------------------------------------- Fig. 9


def fig9_high(factor: float) -> Callable[[Mapping[str, Any], str], Verdict | None]:
    """Fig. 9 at one threshold: a new contact carries a high force (172 of 175)."""

    def ev(ctx: Mapping[str, Any], integ: str) -> Verdict | None:
        m = _run(ctx, integ)
        if m is None:
            return None
        t = _thr(m, factor)
        if t is None:
            return Verdict("-", f"{NOT_TESTED}: not measured at {factor:g} <|N_s|>")
        tot, hi = t["new_contacts"], t["new_high"]
        value = f"{hi} of {tot} new contacts carry a high force"
        if not tot:
            return Verdict(value, f"{NOT_TESTED}: no new contacts")
        return Verdict(value, HOLDS if hi >= NEW_HIGH * tot else FAILS)

    return ev


def fig9_split(factor: float) -> Callable[[Mapping[str, Any], str], Verdict | None]:
    """Fig. 9 at one threshold: of the new high forces 100 are repulsive and 72 attractive."""

    def ev(ctx: Mapping[str, Any], integ: str) -> Verdict | None:
        m = _run(ctx, integ)
        if m is None:
            return None
        t = _thr(m, factor)
        if t is None:
            return Verdict("-", f"{NOT_TESTED}: not measured at {factor:g} <|N_s|>")
        rep, att = t["new_high_repulsive"], t["new_high_attractive"]
        value = f"{rep} repulsive, {att} attractive ({fmt(_share(rep, att), 2)} repulsive)"
        if not rep + att:
            return Verdict(value, f"{NOT_TESTED}: no new high-force contacts")
        return Verdict(value, HOLDS if _share(rep, att) > REPULSIVE_MAJORITY else FAILS)

    return ev


def fig9_age(ctx: Mapping[str, Any], integ: str) -> Verdict | None:
    """Fig. 9 split explained: the sign of a new high force depends on its age when counted."""
    m = _run(ctx, integ)
    if m is None:
        return None
    t = _thr(m, 1.0)
    if t is None:
        return Verdict("-", f"{NOT_TESTED}: not measured at 1 <|N_s|>")
    s0 = _share(t["new_high_repulsive"], t["new_high_attractive"])
    s1 = _share(t["next_frame_repulsive"], t["next_frame_attractive"])
    value = (
        f"repulsive share of the new high forces {fmt(s0, 2)} when first seen, "
        f"{fmt(s1, 2)} for the same contacts one frame ({fmt(m['interval'])} s) later"
    )
    if not (math.isfinite(s0) and math.isfinite(s1)):
        return Verdict(value, f"{NOT_TESTED}: no new high-force contacts seen twice")
    return Verdict(value, HOLDS if abs(s1 - s0) >= AGE_SHIFT else FAILS)


def threshold_match(ctx: Mapping[str, Any], integ: str) -> Verdict | None:
    """Which high-force threshold gives both Fig. 2's pattern and Fig. 9's 172 of 175."""
    m, f2 = _run(ctx, integ), ctx.get("f2")
    if m is None:
        return None
    if not f2:
        return Verdict("-", f"{NOT_TESTED}: needs the 50-particle benchmarks (Fig. 2)")
    ok, parts = [], []
    for f in HIGH_FACTORS:
        a, b = fig2(f)(ctx, integ), fig9_high(f)(ctx, integ)
        good = [v is not None and v.verdict == HOLDS for v in (a, b)]
        parts.append(
            f"{f:g}x: Fig. 2 {'yes' if good[0] else 'no'}, Fig. 9 {'yes' if good[1] else 'no'}"
        )
        if all(good):
            ok.append(f"{f:g}")
    value = "; ".join(parts)
    if ok:
        return Verdict(value, f"{HOLDS}: at {', '.join(ok)} <|N_s|>")
    return Verdict(value, f"{FAILS}: no threshold gives both pictures")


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
    rows += [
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
