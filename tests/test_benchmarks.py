"""Fast modes of the pair and run benchmarks: same code path, tiny sizes, outputs checked."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

WORKFLOWS = Path(__file__).resolve().parents[1] / "workflows"


def load(name: str):
    spec = importlib.util.spec_from_file_location(name, WORKFLOWS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_bench_pair_fast(tmp_path):
    out = tmp_path / "pair.json"
    assert load("bench_pair").main(["--fast", "--output", str(out)]) == 0
    rows = json.loads(out.read_text())["results"]
    assert len(rows) == 1
    row = rows[0]
    for style in ("sinter", "granular"):
        assert row[style]["atoms"] == 200 and row[style]["steps"] == 200
        assert row[style]["Matom_step_per_s"] > 0 and row[style]["pair_s"] > 0
    # the ratio is what the two measured throughputs say
    assert abs(row["ratio_total"] - row["sinter"]["Matom_step_per_s"]
               / row["granular"]["Matom_step_per_s"]) < 1e-12


def test_bench_pair_data_is_a_contact_rich_patch(tmp_path):
    import numpy as np

    bench = load("bench_pair")
    bench.write_data(tmp_path / "b.data", 300)
    lines = (tmp_path / "b.data").read_text().splitlines()
    start = lines.index("Atoms # sphere") + 2
    rows = np.array([[float(v) for v in ln.split()] for ln in lines[start:start + 300]])
    from scipy.spatial import cKDTree

    pairs = cKDTree(rows[:, 4:6]).query_pairs(2 * bench.R)
    assert 2 * len(pairs) / 300 > 4  # most discs have ~6 necks


def test_bench_run_fast(tmp_path):
    out = tmp_path / "run.json"
    assert load("bench_run").main(["--fast", "--steps", "2000", "--output", str(out)]) == 0
    data = json.loads(out.read_text())
    cases = {c["ranks"]: c for c in data["cases"]}
    assert set(cases) == {1, 2}
    for c in cases.values():
        assert c["steps"] == 2000 and c["steps_per_second"] > 0
    assert abs(cases[2]["speedup"] - cases[2]["steps_per_second"] / cases[1]["steps_per_second"]) < 1e-9
