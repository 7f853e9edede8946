"""Study ``performance``: the benchmark results (``workflows/results/*.json``) as tables."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Callable, Mapping

from sinternet.report.common import fmt, md_table, write_json
from sinternet.report.index import write_index


def study_performance(output: str | Path = "report", results: str | Path | None = None,
                      fast: bool = False, log: Callable[[str], None] = print) -> dict[str, Any]:
    """Collect the benchmark JSON files (``workflows/results/*.json``) into tables.

    Parameters
    ----------
    output : path
        Report folder (writes ``<output>/performance/``).
    results : path, optional
        Folder of the JSON files (default: ``workflows/results`` of the source tree, found from
        the current directory upwards).
    """
    out = Path(output) / "performance"
    out.mkdir(parents=True, exist_ok=True)
    folder = Path(results) if results else _results_dir()
    files = sorted(folder.glob("*.json")) if folder and folder.exists() else []
    L = ["## Performance", "", f"Benchmark results collected from `{folder}` "
         f"({len(files)} files).", ""]
    collected = {}
    for p in files:
        try:
            data = json.loads(p.read_text())
        except ValueError:
            continue
        collected[p.name] = data
        L += [f"### {p.stem}", ""]
        recs = _flatten_records(data)
        if recs:
            cols: list[str] = []
            for rec in recs:
                cols += [k for k in rec if k not in cols]
            top = {c for c in cols if "." not in c}
            cols = [c for c in cols if c.rsplit(".", 1)[-1] not in top or "." not in c]
            cols = [c for c in cols if not c.endswith(".style")][:16]
            L += [md_table(cols, [[rec.get(c, "-") if isinstance(rec.get(c), str)
                                   else fmt(rec.get(c)) for c in cols] for rec in recs]), ""]
        else:
            L += ["(no tabular records)", ""]
    write_json(out / "summary.json", {"files": list(collected)})
    (out / "section.md").write_text("\n".join(L) + "\n")
    write_index(output)
    log(f"performance: {len(files)} result files")
    return {"files": list(collected)}


def _results_dir() -> Path | None:
    for base in [Path.cwd(), *Path.cwd().parents]:
        cand = base / "workflows" / "results"
        if cand.exists():
            return cand
    return None


def _flatten_records(data: Any) -> list[dict[str, Any]]:
    """Rows of a benchmark JSON: its list of results, nested dicts flattened with dots."""
    def flat(d: Mapping, prefix: str = "") -> dict[str, Any]:
        o: dict[str, Any] = {}
        for k, v in d.items():
            if isinstance(v, Mapping):
                o.update(flat(v, f"{prefix}{k}."))
            elif isinstance(v, (int, float, str, bool)) or v is None:
                o[f"{prefix}{k}"] = v
        return o

    if isinstance(data, list):
        return [flat(d) for d in data if isinstance(d, Mapping)]
    if isinstance(data, Mapping):
        for key in ("results", "runs", "rows", "cases"):
            if isinstance(data.get(key), list):
                return [flat(d) for d in data[key] if isinstance(d, Mapping)]
        return [flat(data)]
    return []
