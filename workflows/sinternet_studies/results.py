"""The benchmark result files that the studies tabulate (``workflows/results/*.json``).

The studies never run a benchmark: they read its JSON. :func:`results_dir` says where the files
are (``--results DIR``, else ``workflows/results`` under the current folder: run the studies
from the repository's root), and :func:`need` / :func:`positive` read a field or name what is
missing, so that a foreign or older file is reported with the command that rewrites it.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

#: Where the benchmarks write, relative to the repository's root.
DEFAULT_RESULTS = Path("workflows") / "results"


class BenchmarkLayoutError(ValueError):
    """A result file that lacks a field its table needs (an older or a foreign layout)."""


def write_study(
    output: Path, result: dict, script: str, argv: Sequence[str] | None, note: str, table: str
) -> None:
    """A study's ``result`` as JSON at ``output`` and its markdown ``table`` next to it
    (``.md``), headed by the command that wrote them (``script`` with ``argv``, the command
    line's when None) and a ``note`` on what the table holds."""
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text(json.dumps(result, indent=1) + "\n")
    args = " ".join(sys.argv[1:] if argv is None else argv)
    output.with_suffix(".md").write_text(
        f"Written by `python workflows/{script} {args}`: {note}\n\n{table}"
    )


def results_dir(given: str | Path | None = None) -> Path | None:
    """The folder of benchmark results: ``given``, else ``./workflows/results`` if it exists."""
    if given is not None:
        return Path(given)
    return DEFAULT_RESULTS.resolve() if DEFAULT_RESULTS.is_dir() else None


def need(d: Mapping[str, Any], key: str, where: str) -> Any:
    """``d[key]``, or :class:`BenchmarkLayoutError` naming the field and the file."""
    if not isinstance(d, Mapping) or key not in d:
        raise BenchmarkLayoutError(f"{where}: no field {key!r}")
    return d[key]


def positive(d: Mapping[str, Any], key: str, where: str) -> float:
    """A positive finite number ``d[key]`` (timings and counts), else a layout error."""
    v = need(d, key, where)
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise BenchmarkLayoutError(f"{where}: field {key!r} is not a number ({v!r})") from None
    if not (math.isfinite(v) and v > 0):
        raise BenchmarkLayoutError(f"{where}: field {key!r} is not positive ({v!r})")
    return v
