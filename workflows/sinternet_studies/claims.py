"""The claims table of the paper study: one row per claim, explicit DEM and overdamped side by side.

Each claim of Wang & Chen (rows: :data:`CLAIMS`, defined in :mod:`sinternet_studies.claim_rows`
with their measures and criteria) is evaluated separately for the two integrators from

* Fig. 1 and Fig. 2: the 50-particle benchmarks (explicit DEM at three steps; the overdamped
  reference of the same packings), optional;
* Fig. 3-9: the analysed 500-particle runs, measured by
  :func:`sinternet_studies.claim_measures.run_measures`; a run not given makes its column
  ``not run``.

Every evaluation gives a value (what was measured, as text) and a verdict beginning with one of
:data:`HOLDS`, :data:`FAILS`, :data:`NOT_TESTED` or :data:`NOT_RUN`; the last column, whether
the claim depends on inertia, is computed from the two verdicts (:func:`depends_on_inertia`).

The public entry point for any number of runs is :func:`evaluate_claims`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from sinternet_studies.claim_rows import CLAIMS, Claim
from sinternet_studies.verdicts import (
    FAILS,
    FORCE_FLOOR,
    HOLDS,
    INTEGRATORS,
    NOT_RUN,
    NOT_TESTED,
    PACKINGS,
    Verdict,
    depends_on_inertia,
    verdict_class,
)

__all__ = [
    "CLAIMS",
    "Claim",
    "FAILS",
    "FORCE_FLOOR",
    "HOLDS",
    "INTEGRATORS",
    "NOT_RUN",
    "NOT_TESTED",
    "PACKINGS",
    "Verdict",
    "claims_markdown",
    "claims_table",
    "claims_text",
    "depends_on_inertia",
    "dump_json",
    "evaluate_claims",
    "measures_of",
    "verdict_class",
    "write_claims",
]


def claims_table(
    f1: Mapping[str, Any] | None, f2: Mapping[str, Any] | None, runs: Mapping[str, Mapping]
) -> list[dict[str, Any]]:
    """The claims table from measures already made: one row per claim, both integrators.

    Parameters
    ----------
    f1 : mapping or None
        Fig. 1 results of the paper study (``rows`` with the explicit differences per
        benchmark and dt, ``<benchmark>_overdamped`` with the overdamped chain statistics).
    f2 : mapping or None
        Fig. 2 results (``<benchmark>_chain_fraction_<factor>`` and the ``_overdamped_``
        counterparts, ``<benchmark>_overdamped_force_max``).
    runs : mapping
        :func:`~sinternet_studies.claim_measures.run_measures` of the 500-particle runs under
        ``"explicit"`` and/or ``"overdamped"`` (a run summary of
        :func:`~sinternet_studies.paper.paper_run_figures` also works: its ``measures``).
        The rows of Fig. 3-9 are listed only when at least one is given.

    Returns
    -------
    list of dict
        Per row: ``key``, ``claim``, ``figure``, ``measured``, ``criterion``, ``high_force``,
        ``explicit_value``, ``explicit_verdict``, ``overdamped_value``,
        ``overdamped_verdict`` and ``depends_on_inertia``.
    """
    runs = {k: (v.get("measures") or v) for k, v in runs.items() if v is not None}
    ctx = {"f1": f1, "f2": f2, "runs": runs}
    out = []
    for c in CLAIMS:
        fifty_only = c.key == "fig1" or c.key.startswith("fig2@")
        if not fifty_only and not runs:
            continue
        row: dict[str, Any] = {
            "key": c.key,
            "claim": c.claim,
            "figure": c.figure,
            "measured": c.measured,
            "criterion": c.criterion,
            "high_force": c.high_force,
        }
        for integ in INTEGRATORS:
            v = c.evaluate(ctx, integ) or Verdict("-", NOT_RUN)
            row[f"{integ}_value"], row[f"{integ}_verdict"] = v.value, v.verdict
        row["depends_on_inertia"] = depends_on_inertia(
            row["explicit_verdict"], row["overdamped_verdict"]
        )
        out.append(row)
    return out


def measures_of(run: str | Path | Mapping[str, Any] | None) -> Mapping[str, Any] | None:
    """The claim measures of a run given as a folder, an HDF5 file or measures already made.

    A folder is read through its ``network.h5`` and its ``events/`` (refined windows); the
    measures are cached in ``<folder>/claim_measures.json`` next to it and reused while that
    file is newer than the HDF5 and the events index.
    """
    if run is None or isinstance(run, Mapping):
        return run
    from sinternet_studies.claim_measures import MEASURES_VERSION, run_measures
    from sinternet_studies.paper import find_h5

    p = Path(run)
    if p.is_dir():
        h5, run_dir = find_h5(p), p
    else:
        h5, run_dir = p, p.parent
    cache = h5.parent / "claim_measures.json"
    deps = [h5] + [q for q in [run_dir / "events" / "index.json"] if q.is_file()]
    if cache.is_file() and all(cache.stat().st_mtime >= q.stat().st_mtime for q in deps):
        try:
            got = json.loads(cache.read_text())
            same = Path(got.get("h5", "")).resolve() == h5.resolve()
            if same and got.get("version") == MEASURES_VERSION:
                return got
        except ValueError:
            pass
    m = run_measures(h5, run_dir)
    dump_json(cache, m)
    return m


def dump_json(path: str | Path, data: Any) -> Path:
    """JSON that reads back to the same numbers (NaN kept as NaN; numpy scalars as Python)."""
    import numpy as np

    def plain(o: Any) -> Any:
        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
        raise TypeError(f"not JSON: {type(o).__name__}")

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, default=plain) + "\n")
    return path


def evaluate_claims(
    explicit: str | Path | Mapping[str, Any] | None = None,
    overdamped: str | Path | Mapping[str, Any] | None = None,
    fifty: str | Path | Mapping[str, Any] | None = None,
) -> list[dict[str, Any]]:
    """The claims table of one explicit and one overdamped run (the public entry point).

    ``evaluate_claims(explicit=None, overdamped=None, fifty=None) -> list[dict]``

    Parameters
    ----------
    explicit, overdamped : path or mapping, optional
        The analysed 500-particle run of each integrator: its run folder (``network.h5``,
        optionally refined: ``events/``), its analysis HDF5, or measures already made by
        :func:`~sinternet_studies.claim_measures.run_measures`.  None: that column is
        ``not run``.
    fifty : path or mapping, optional
        The 50-particle results of Fig. 1 and 2: a mapping with ``fig1`` and ``fig2`` (as
        :func:`sinternet_studies.paper.study_paper` caches them in ``paper/fifty.json``), or
        the path of that file.  None: the Fig. 1/2 rows are ``not run``.

    Returns
    -------
    list of dict
        One plain dict per row (JSON-ready): ``key``, ``figure``, ``claim``, ``measured``,
        ``criterion``, ``high_force``, ``explicit_value``, ``explicit_verdict``,
        ``overdamped_value``, ``overdamped_verdict``, ``depends_on_inertia``.  Verdicts
        start with ``holds``, ``does not hold``, ``not tested`` or ``not run``.
    """
    if fifty is not None and not isinstance(fifty, Mapping):
        fifty = json.loads(Path(fifty).read_text())
    fifty = fifty or {}
    runs = {
        k: measures_of(v)
        for k, v in (("explicit", explicit), ("overdamped", overdamped))
        if v is not None
    }
    return claims_table(fifty.get("fig1"), fifty.get("fig2"), runs)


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
        Output of :func:`claims_table` / :func:`evaluate_claims`.

    Returns
    -------
    str
        claim | paper figure | measure | criterion (holds if) | high force | explicit DEM |
        overdamped | depends on inertia / mass scaling?
    """
    from sinternet_studies.common import md_table

    return md_table(
        [
            "claim",
            "paper figure",
            "measure",
            "holds if",
            "high force",
            "explicit DEM",
            "overdamped",
            "depends on inertia / mass scaling?",
        ],
        [
            [
                _cell(c["claim"]),
                c["figure"],
                _cell(c["measured"]),
                _cell(c["criterion"]),
                _cell(c["high_force"]),
                _result(c, "explicit"),
                _result(c, "overdamped"),
                _cell(c["depends_on_inertia"]),
            ]
            for c in claims
        ],
    )


def claims_text(claims: Sequence[Mapping[str, Any]]) -> str:
    """The claims table for a terminal: figure, verdict per integrator, inertia (no values)."""

    def short(v: str) -> str:
        return verdict_class(v) if verdict_class(v) != HOLDS else v.split(":")[0]

    head = ("claim", "explicit DEM", "overdamped", "depends on inertia?")
    rows = [
        (
            c["figure"],
            short(c["explicit_verdict"]),
            short(c["overdamped_verdict"]),
            c["depends_on_inertia"].split(":")[0],
        )
        for c in claims
    ]
    w = [max(len(r[k]) for r in rows + [head]) for k in range(4)]
    lines = [
        "  ".join(x.ljust(w[k]) for k, x in enumerate(r)).rstrip()
        for r in [head, tuple("-" * n for n in w)] + rows
    ]
    return "\n".join(lines)


def write_claims(
    claims: Sequence[Mapping[str, Any]],
    folder: str | Path,
    sources: Mapping[str, Any] | None = None,
) -> tuple[Path, Path]:
    """Write ``claims.md`` (the Markdown table) and ``claims.json`` (the rows) into ``folder``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    md = folder / "claims.md"
    md.write_text(
        "# Claims of the paper: explicit DEM and overdamped\n\n" + claims_markdown(claims) + "\n"
    )
    js = folder / "claims.json"
    js.write_text(
        json.dumps({"sources": dict(sources or {}), "claims": list(claims)}, indent=1, default=str)
        + "\n"
    )
    return md, js
