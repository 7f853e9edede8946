"""The neck spread of random packings (issue #13): ``h0_spread`` / ``sinternet pack --h0-spread``.

Checks written independently of the packer: overlaps by brute force over all pairs, the
log-uniform law by its quantiles, the option's plumbing and its errors.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from sinternet import cli
from sinternet.errors import UserError
from sinternet.packing import (
    OVERLAP_BOUND,
    make_preset,
    pack_from_options,
    random_packing,
    read_data,
    write_data,
    write_metadata,
)

H0, S = 3.16e-4, 10.0


@pytest.fixture(scope="module")
def spread() -> object:
    """200 discs with necks spread over 1e-4 .. 1e-3 R (the issue's example)."""
    return random_packing(
        n=200, radius=127e-6, area_fraction=0.8, seed=1, h0_over_R=H0, h0_spread=S
    )


def _overlaps(p) -> np.ndarray:
    """h / R_p of every touching pair, by brute force over all pairs."""
    i, j = np.triu_indices(p.n, 1)
    r = np.linalg.norm(p.positions[i] - p.positions[j], axis=1)
    h = p.radii[i] + p.radii[j] - r
    rp = 2 * p.radii[i] * p.radii[j] / (p.radii[i] + p.radii[j])
    x = h / rp
    return x[x > 0]


def test_overlaps_spread_log_uniformly_over_the_range(spread) -> None:
    x = _overlaps(spread)
    lo, hi = H0 / math.sqrt(S), H0 * math.sqrt(S)
    assert len(x) > 250
    # within the documented bound of the range, and filling it
    assert x.min() >= (1 - OVERLAP_BOUND) * lo and x.max() <= (1 + OVERLAP_BOUND) * hi
    assert x.min() < 1.3 * lo and x.max() > hi / 1.3
    # log-uniform: log10(x) has its quartiles at -3.75, -3.5, -3.25 (+- sampling and relaxation)
    q = np.percentile(np.log10(x / (H0 / math.sqrt(S))), [25, 50, 75])  # uniform on [0, 1]
    assert np.allclose(q, [0.25, 0.5, 0.75], atol=0.08)
    # a real spread, not the +-15 % of the default packing
    assert x.max() / x.min() > 6


def test_spread_recorded_and_round_trips(tmp_path: Path, spread) -> None:
    assert spread.params["h0_spread"] == S
    meta = json.loads(write_metadata(spread, tmp_path / "p.json").read_text())
    assert meta["h0_spread"] == S and meta["params"]["h0_spread"] == S
    back = read_data(write_data(spread, tmp_path / "p.data"))
    assert back.params["h0_spread"] == S and np.array_equal(back.positions, spread.positions)


def test_spread_reproducible_and_none_is_the_default() -> None:
    a = random_packing(n=40, radius=40e-6, area_fraction=0.78, seed=2, h0_spread=4.0)
    b = random_packing(n=40, radius=40e-6, area_fraction=0.78, seed=2, h0_spread=4.0)
    assert np.array_equal(a.positions, b.positions)
    c = random_packing(n=40, radius=40e-6, area_fraction=0.78, seed=2)
    d = random_packing(n=40, radius=40e-6, area_fraction=0.78, seed=2, h0_spread=None)
    assert np.array_equal(c.positions, d.positions) and c.params["h0_spread"] is None
    assert not np.array_equal(a.positions, c.positions)
    # S = 1 is no spread: every neck h0
    e = random_packing(n=40, radius=40e-6, area_fraction=0.78, seed=2, h0_spread=1.0)
    x = _overlaps(e) / 1e-3
    assert 1 - OVERLAP_BOUND <= x.min() and x.max() <= 1 + OVERLAP_BOUND


def test_preset_and_options_pass_the_spread_on() -> None:
    a = make_preset("random50", seed=3, h0_spread=5.0)
    b = pack_from_options("random50", seed=3, h0_spread=5.0)
    assert a.params["h0_spread"] == b.params["h0_spread"] == 5.0
    assert np.array_equal(a.positions, b.positions)
    x = _overlaps(a)
    assert x.max() / x.min() > 2.5


@pytest.mark.parametrize(
    "value, words",
    [
        (0.5, ">= 1"),
        (-2.0, ">= 1"),
        (float("nan"), ">= 1"),
        ("wide", "number"),
        (1e6, "not a small initial neck"),
    ],
)
def test_bad_spread_is_refused(value, words: str) -> None:
    with pytest.raises(UserError) as err:
        random_packing(n=10, radius=40e-6, area_fraction=0.5, h0_spread=value)
    assert words in str(err.value) and "\n" not in str(err.value)


def test_regular_preset_refuses_a_spread() -> None:
    with pytest.raises(UserError, match="equal necks"):
        make_preset("regular50", h0_spread=3.0)


def test_cli_h0_spread(tmp_path: Path, capsys) -> None:
    out = tmp_path / "s.data"
    assert (
        cli.main(
            [
                "pack",
                "--preset",
                "random50",
                "--h0",
                "3.16e-4",
                "--h0-spread",
                "10",
                "--output",
                str(out),
            ]
        )
        == 0
    )
    assert "h0 spread 10" in capsys.readouterr().out
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["h0_spread"] == 10.0
    assert (
        cli.main(
            [
                "pack",
                "--preset",
                "random50",
                "--h0-spread",
                "0.5",
                "--output",
                str(tmp_path / "bad.data"),
            ]
        )
        != 0
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("sinternet: error:") and "h0 spread" in err[0]
