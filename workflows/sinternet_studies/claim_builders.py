"""The evaluators of the rows of the claims table, Fig. 1 to 9 and the threshold row: each
``evaluate(ctx, integrator) -> Verdict | None`` (the criteria are in
:mod:`sinternet_studies.claim_criteria`, the rows in :mod:`sinternet_studies.claim_rows`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

from sinternet.network.forces import HIGH_FACTORS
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
    _p,
    _run,
    _share,
    _thr,
    fmt,
)
from sinternet_studies.verdicts import FAILS, FORCE_FLOOR, HOLDS, NOT_TESTED, PACKINGS, Verdict

Evaluator = Callable[[Mapping[str, Any], str], "Verdict | None"]


def per_threshold(
    body: Callable[[Mapping[str, Any], Mapping[str, Any]], Verdict],
) -> Callable[[float], Evaluator]:
    """A claim made at one high-force threshold: ``body(t, m)`` gives the verdict from the
    measures ``t`` at that threshold and the run's measures ``m``; the result takes the factor
    (of <|N_s|>) and returns the row's evaluator, which says "not tested" where the run was not
    measured at that factor and None where the integrator was not run."""

    def at(factor: float) -> Evaluator:
        def ev(ctx: Mapping[str, Any], integ: str) -> Verdict | None:
            m = _run(ctx, integ)
            if m is None:
                return None
            t = _thr(m, factor)
            if t is None:
                return Verdict("-", f"{NOT_TESTED}: not measured at {factor:g} <|N_s|>")
            return body(t, m)

        return ev

    at.__doc__ = body.__doc__
    at.__name__ = body.__name__
    return at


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


@per_threshold
def fig6_lifetimes(t: Mapping[str, Any], m: Mapping[str, Any]) -> Verdict:
    """Fig. 6 at one threshold: rings outlive chains (survival curves, log-rank test)."""
    return _lifetime_verdict(t["lifetimes"], f"{m['frames']} frames every {fmt(m['interval'])} s")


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


@per_threshold
def fig7_far(t: Mapping[str, Any], m: Mapping[str, Any]) -> Verdict:
    """Fig. 7 at one threshold: a new high force appears far from the existing ones."""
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


@per_threshold
def fig8_opposite(t: Mapping[str, Any], m: Mapping[str, Any]) -> Verdict:
    """Fig. 8 at one threshold: in most cases a force of the opposite sign then arises."""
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


# ---------------------------------------------------------------------------- Fig. 9


@per_threshold
def fig9_high(t: Mapping[str, Any], m: Mapping[str, Any]) -> Verdict:
    """Fig. 9 at one threshold: a new contact carries a high force (172 of 175)."""
    tot, hi = t["new_contacts"], t["new_high"]
    value = f"{hi} of {tot} new contacts carry a high force"
    if not tot:
        return Verdict(value, f"{NOT_TESTED}: no new contacts")
    return Verdict(value, HOLDS if hi >= NEW_HIGH * tot else FAILS)


@per_threshold
def fig9_split(t: Mapping[str, Any], m: Mapping[str, Any]) -> Verdict:
    """Fig. 9 at one threshold: of the new high forces 100 are repulsive and 72 attractive."""
    rep, att = t["new_high_repulsive"], t["new_high_attractive"]
    value = f"{rep} repulsive, {att} attractive ({fmt(_share(rep, att), 2)} repulsive)"
    if not rep + att:
        return Verdict(value, f"{NOT_TESTED}: no new high-force contacts")
    return Verdict(value, HOLDS if _share(rep, att) > REPULSIVE_MAJORITY else FAILS)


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
