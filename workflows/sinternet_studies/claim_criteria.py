"""The criteria of the claims table: the numbers each claim of the paper is judged by, and the
row type :class:`Claim` (the rows are in :mod:`sinternet_studies.claim_rows`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from sinternet_studies.verdicts import Verdict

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
