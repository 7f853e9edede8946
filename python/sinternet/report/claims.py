"""The claims table of the paper study: one row per claim, explicit DEM and overdamped side by side.

Each claim of Wang & Chen is evaluated separately for the two integrators from what the paper
study measured:

* Fig. 1 and Fig. 2 from the 50-particle benchmarks run in-process (explicit DEM at the three
  steps; the overdamped reference of the same packings),
* Fig. 3-9 from the analysed 500-particle runs: ``--run`` (explicit DEM) and
  ``--run-overdamped``; a run not given makes its column ``not run``.

Every evaluation gives a value (what was measured, as text) and a verdict beginning with one of
:data:`HOLDS`, :data:`FAILS`, :data:`NOT_TESTED` or :data:`NOT_RUN`.  The last column, whether
the claim depends on inertia (the mass scaling of explicit DEM), is computed from the two
verdicts by :func:`depends_on_inertia`: *yes* when one holds and the other does not, *no* when
they agree, *cannot tell* when either is not run or not tested.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

from sinternet.report.common import fmt, md_table

#: Verdict: the measurement supports the claim.
HOLDS = "holds"
#: Verdict: the measurement contradicts the claim.
FAILS = "does not hold"
#: Verdict: the run exists but cannot decide the claim (the reason follows after a colon).
NOT_TESTED = "not tested"
#: Verdict: the run needed was not given.
NOT_RUN = "not run"
#: <|N_s|> below this fraction of the sintering force F_s is no force network (solver noise).
FORCE_FLOOR = 1e-3
#: The integrators, in the order of the table's columns.
INTEGRATORS = ("explicit", "overdamped")
#: The 50-particle benchmarks of Fig. 1 and 2.
PACKINGS = ("random50", "regular50")


@dataclass(frozen=True)
class Verdict:
    """What one integrator's data say about one claim.

    Attributes
    ----------
    value : str
        The measured numbers, as text.
    verdict : str
        :data:`HOLDS`, :data:`FAILS`, :data:`NOT_TESTED` or :data:`NOT_RUN`, optionally followed
        by ``": reason"``.
    """

    value: str
    verdict: str


def verdict_class(verdict: str) -> str:
    """The category of a verdict text: ``HOLDS``, ``FAILS``, ``NOT_TESTED`` or ``NOT_RUN``.

    Parameters
    ----------
    verdict : str
        A verdict as written in the table (``"holds"``, ``"does not hold: ..."``, ...).

    Returns
    -------
    str
        One of the four constants; texts that start with none of them count as not tested.
    """
    for c in (FAILS, NOT_TESTED, NOT_RUN, HOLDS):  # "does not hold" before "holds"
        if verdict.startswith(c):
            return c
    return NOT_TESTED


def depends_on_inertia(explicit: str, overdamped: str) -> str:
    """Whether a claim depends on inertia, from its verdicts with and without it.

    Parameters
    ----------
    explicit, overdamped : str
        The verdicts of explicit DEM (with the mass scaling) and of the overdamped integrator
        (inertia-free).

    Returns
    -------
    str
        ``"yes: holds with explicit DEM only"`` / ``"yes: holds with the overdamped integrator
        only"`` when the verdicts differ, ``"no: holds in both"`` / ``"no: fails in both"``
        when they agree, ``"cannot tell: ..."`` when either is not run or not tested.
    """
    a, b = verdict_class(explicit), verdict_class(overdamped)
    for cls in (NOT_RUN, NOT_TESTED):
        missing = [name for name, v in (("explicit DEM", a), ("overdamped", b)) if v == cls]
        if missing:
            return f"cannot tell: {' and '.join(missing)} {cls}"
    if a == b:
        return "no: holds in both" if a == HOLDS else "no: fails in both"
    return ("yes: holds with explicit DEM only" if a == HOLDS
            else "yes: holds with the overdamped integrator only")


# ---------------------------------------------------------------------------- the claims


def _fig1(f1: Mapping[str, Any], f2: Mapping[str, Any], runs: Mapping[str, Mapping],
          integrator: str) -> Verdict | None:
    """Fig. 1: force networks at 98 s do not depend on dt (1, 0.1, 0.01 s)."""
    od_force = max(f1[f"{n}_overdamped"]["mean_absN_Fs"] for n in PACKINGS)
    if integrator == "overdamped":
        value = f"<|N_s|>/F_s = {od_force:.2g} at 98 s (the overdamped reference)"
        if od_force < FORCE_FLOOR:
            return Verdict(value, f"{HOLDS}: trivially, no force network to depend on dt")
        return Verdict(value, f"{NOT_TESTED}: the benchmarks ran the overdamped integrator "
                              "with one step control only")
    rows = f1["rows"]

    def get(name: str, key: str) -> float:
        return next(q[key] for q in rows if q["benchmark"] == name and q["dt"] == 1.0)

    n_l2 = max(get(n, "N_l2_vs_dt0.01") for n in PACKINGS)
    jac = min(get(n, "high_jaccard_vs_dt0.01") for n in PACKINGS)
    ex_force = min(get(n, "mean_absN_Fs") for n in PACKINGS)
    vs_od = max(get(n, "pos_rms_rel_vs_overdamped") for n in PACKINGS)
    value = (f"dt = 1 vs 0.01 s: relative L2 of N_s <= {n_l2:.2g}, Jaccard >= {jac:.2f}; "
             f"<|N_s|>/F_s = {ex_force:.2g} (overdamped {od_force:.2g}); positions "
             f"{vs_od:.2g} of the displacement away from the inertia-free answer")
    return Verdict(value, HOLDS if (n_l2 < 0.1 and jac > 0.8) else FAILS)


def _fig2(f1: Mapping[str, Any], f2: Mapping[str, Any], runs: Mapping[str, Mapping],
          integrator: str) -> Verdict | None:
    """Fig. 2: random packings have high-force chains at every moment, regular ones not."""
    pre = "" if integrator == "explicit" else "overdamped_"
    fr, fg = f2[f"random50_{pre}chain_fraction"], f2[f"regular50_{pre}chain_fraction"]
    value = f"chains in {fr:.0%} of the random50 frames, {fg:.0%} of the regular50 frames"
    if integrator == "explicit":
        value += (f" (random {fmt(f2.get('random50_first_chain'))}-"
                  f"{fmt(f2.get('random50_last_chain'))} s, regular "
                  f"{fmt(f2.get('regular50_first_chain'))}-{fmt(f2.get('regular50_last_chain'))} s)")
    else:
        force = max(f2[f"{n}_overdamped_force_max"] for n in PACKINGS)
        if force < FORCE_FLOOR:
            return Verdict(f"<|N_s|>/F_s <= {force:.2g} in every frame",
                           f"{FAILS}: no force network, so no high-force chains")
        value += f"; <|N_s|>/F_s up to {force:.2g}"
    return Verdict(value, HOLDS if (fr > 0.8 and fg < 0.5) else FAILS)


def _run(runs: Mapping[str, Mapping], integrator: str) -> Mapping[str, Any] | None:
    return runs.get(integrator)


def _fig3(f1: Mapping[str, Any], f2: Mapping[str, Any], runs: Mapping[str, Mapping],
          integrator: str) -> Verdict | None:
    """Fig. 3: pores remain in large contact polygons; small ones close."""
    r = _run(runs, integrator)
    if r is None:
        return None
    tab = r.get("polygons") or []
    if not tab:
        return Verdict("no closed contact polygon of >= 4 sides in the first frame",
                       f"{NOT_TESTED}: nothing to track")
    rem = r.get("pores_remaining_mean_initial_area_R2", float("nan"))
    clo = r.get("closed_mean_initial_area_R2", float("nan"))
    value = (f"{sum(q['fate'] == 'pore remains' for q in tab)} of {len(tab)} largest polygons "
             f"keep a pore (mean initial pore {fmt(rem)} R^2), "
             f"{sum(q['fate'] == 'closed' for q in tab)} closed (mean {fmt(clo)} R^2) by "
             f"t = {r['t_end']:.3g} s")
    # the claim has two halves: some (small) polygons close, the large ones keep a pore
    if not math.isfinite(clo):
        return Verdict(value, f"{NOT_TESTED}: no tracked polygon closed")
    if not math.isfinite(rem):
        return Verdict(value, f"{FAILS}: every tracked polygon closed")
    return Verdict(value, HOLDS if rem > clo else FAILS)


def _fig4(f1: Mapping[str, Any], f2: Mapping[str, Any], runs: Mapping[str, Mapping],
          integrator: str) -> Verdict | None:
    """Fig. 4: attractive contacts turn repulsive between 5000 and 25000 steps."""
    r = _run(runs, integrator)
    if r is None:
        return None
    value = (f"attractive fraction {r['frac_attractive_5000']:.2f} at t = {r['t_frac_5000']:.3g} "
             f"s, {r['frac_attractive_25000']:.2f} at {r['t_frac_25000']:.3g} s (first "
             f"{r['frac_attractive_first']:.2f}, last {r['frac_attractive_last']:.2f})")
    if r["t_frac_25000"] <= r["t_frac_5000"]:
        return Verdict(value, f"{NOT_TESTED}: the run ends at {r['t_end']:.3g} s")
    return Verdict(value, HOLDS if r["frac_attractive_25000"] < r["frac_attractive_5000"]
                   else FAILS)


def _fig56(f1: Mapping[str, Any], f2: Mapping[str, Any], runs: Mapping[str, Mapping],
           integrator: str) -> Verdict | None:
    """Fig. 5/6: force rings appear, F_in/F_on ~ 1, and live longer than chains."""
    r = _run(runs, integrator)
    if r is None:
        return None
    value = (f"up to {r['max_rings']} rings per frame, {r['ring_tracks']} ring tracks; median "
             f"F_in/F_on {fmt(r.get('ring_ratio_median'))}; median lifetime rings "
             f"{fmt(r['ring_lifetime_median'])} s vs chains {fmt(r['chain_lifetime_median'])} s")
    if r["max_rings"] <= 0:
        return Verdict(value, f"{FAILS}: no force rings found")
    return Verdict(value, HOLDS if r["ring_lifetime_median"] > r["chain_lifetime_median"]
                   else FAILS)


def _fig9(f1: Mapping[str, Any], f2: Mapping[str, Any], runs: Mapping[str, Mapping],
          integrator: str) -> Verdict | None:
    """Fig. 9: a high force appears at a new contact (172 of 175 in the paper)."""
    r = _run(runs, integrator)
    if r is None:
        return None
    tot, hi = r["new_contacts_total"], r["new_contacts_high_total"]
    value = (f"{hi} of {tot} new contacts carry a high force ({r['new_high_repulsive']} "
             f"repulsive, {r['new_high_attractive']} attractive)")
    if not tot:
        return Verdict(value, f"{NOT_TESTED}: no new contacts")
    return Verdict(value, HOLDS if hi >= 0.8 * tot else FAILS)


@dataclass(frozen=True)
class Claim:
    """One claim of the paper and how it is evaluated.

    Attributes
    ----------
    claim : str
        The claim, in the paper's words (and conventions).
    figure : str
        The paper's figure.
    measured : str
        What is measured and the criterion of the verdict (the same for both integrators).
    evaluate : callable
        ``evaluate(f1, f2, runs, integrator) -> Verdict | None`` (None: the run needed is
        not given).
    needs_run : bool
        Whether the claim needs a 500-particle run (``--run`` / ``--run-overdamped``).
    """

    claim: str
    figure: str
    measured: str
    evaluate: Callable[[Mapping, Mapping, Mapping, str], Verdict | None]
    needs_run: bool


CLAIMS: tuple[Claim, ...] = (
    Claim("Force networks at t = 98 s do not depend on dt (1, 0.1, 0.01 s)", "Fig. 1",
          "50-particle benchmarks at one mass: relative L2 of N_s and Jaccard overlap of the "
          "high-force contacts, dt = 1 vs 0.01 s (holds: L2 < 0.1 and Jaccard > 0.8)",
          _fig1, False),
    Claim("Random: high-force chains at every moment; regular: only at an intermediate time",
          "Fig. 2", "50-particle benchmarks to 1e4 s at dt = 1 s: fraction of the frames with a "
                    "high-force chain of >= 3 particles (holds: random > 80 %, regular < 50 %)",
          _fig2, False),
    Claim("Pores form in large contact polygons; small ones close", "Fig. 3",
          "the eight largest contact polygons of the first frame tracked to the end (holds: the "
          "polygons that keep a pore were larger than those that closed)", _fig3, True),
    Claim("Attractive ('compressive') contacts turn repulsive ('tensile') between 5000 and "
          "25000 steps", "Fig. 4", "fraction of attractive contacts (N_s < 0) at the frames "
                                   "nearest 5000 s and 25000 s (holds: it falls)", _fig4, True),
    Claim("Force rings appear, F_in/F_on ~ 1, and live longer than chains", "Fig. 5/6",
          "force rings per frame, F_in/F_on, median lifetimes of ring and chain tracks (holds: "
          "rings found and they outlive chains)", _fig56, True),
    Claim("A high force appears at a new contact (172 of 175)", "Fig. 9",
          "new contacts and those of them with a high force (holds: >= 80 %)", _fig9, True),
)


def claims_table(f1: Mapping[str, Any], f2: Mapping[str, Any], runs: Mapping[str, Mapping]
                 ) -> list[dict[str, Any]]:
    """The claims table: one row per claim, both integrators side by side.

    Parameters
    ----------
    f1 : mapping
        Fig. 1 results of the paper study (``rows`` with the explicit differences per
        benchmark and dt, ``<benchmark>_overdamped`` with the overdamped chain statistics).
    f2 : mapping
        Fig. 2 results (``<benchmark>_chain_fraction`` and the ``_overdamped_`` counterparts,
        ``<benchmark>_overdamped_force_max``).
    runs : mapping
        Run summaries of :func:`sinternet.report.paper.paper_run_figures` under
        ``"explicit"`` and/or ``"overdamped"``; the claims of Fig. 3-9 are listed only when at
        least one is given.

    Returns
    -------
    list of dict
        ``claim``, ``figure``, ``measured``, ``explicit_value``, ``explicit_verdict``,
        ``overdamped_value``, ``overdamped_verdict`` and ``depends_on_inertia``.
    """
    out = []
    for c in CLAIMS:
        if c.needs_run and not runs:
            continue
        row: dict[str, Any] = {"claim": c.claim, "figure": c.figure, "measured": c.measured}
        for integ in INTEGRATORS:
            v = c.evaluate(f1, f2, runs, integ) or Verdict("-", NOT_RUN)
            row[f"{integ}_value"], row[f"{integ}_verdict"] = v.value, v.verdict
        row["depends_on_inertia"] = depends_on_inertia(row["explicit_verdict"],
                                                       row["overdamped_verdict"])
        out.append(row)
    return out


def _cell(text: str) -> str:
    """Text for a Markdown table cell (``|`` escaped)."""
    return str(text).replace("|", "\\|")


def _result(row: Mapping[str, Any], integ: str) -> str:
    if verdict_class(row[f"{integ}_verdict"]) == NOT_RUN:
        return NOT_RUN
    return f"{_cell(row[f'{integ}_value'])}: **{_cell(row[f'{integ}_verdict'])}**"


def claims_markdown(claims: Sequence[Mapping[str, Any]]) -> str:
    """The claims table as Markdown (one row per claim).

    Parameters
    ----------
    claims : sequence of dict
        Output of :func:`claims_table`.

    Returns
    -------
    str
        A Markdown table: claim | paper figure | what is measured | explicit DEM | overdamped |
        depends on inertia / mass scaling?
    """
    return md_table(["claim", "paper figure", "what is measured", "explicit DEM", "overdamped",
                     "depends on inertia / mass scaling?"],
                    [[_cell(c["claim"]), c["figure"], _cell(c["measured"]),
                      _result(c, "explicit"), _result(c, "overdamped"),
                      _cell(c["depends_on_inertia"])] for c in claims])
