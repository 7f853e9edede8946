"""Verdicts of the claims table: holds / does not hold / not tested / not run, and inertia.

Every evaluation of a claim gives a value (what was measured, as text) and a verdict beginning
with one of :data:`HOLDS`, :data:`FAILS`, :data:`NOT_TESTED` or :data:`NOT_RUN`.  Whether the
claim depends on inertia (the mass scaling of explicit DEM) is computed from the two verdicts by
:func:`depends_on_inertia`: *yes* when one holds and the other does not, *no* when they agree,
*cannot tell* when either is not run or not tested.
"""

from __future__ import annotations

from dataclasses import dataclass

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
    return (
        "yes: holds with explicit DEM only"
        if a == HOLDS
        else "yes: holds with the overdamped integrator only"
    )
