"""workflows/network_agreement_study.py --fast: the network measures of one layer through the
main command with settings that should agree.  The implicit setting's force network (young
contacts, the step's mean law) against the run that resolves every event with the global step
(the pair's law at every step): an independent run, and the check that its dumps report the
balance at the frame, not the step's mean law."""

from __future__ import annotations

import doctest
import json

import pytest
from runtools import load_workflow


@pytest.fixture(scope="module")
def fast(tmp_path_factory):
    out = tmp_path_factory.mktemp("agreement") / "agreement.json"
    study = load_workflow("network_agreement_study")
    return study, study.main(["--fast", "--output", str(out)]), out


def test_the_implicit_force_network_is_the_event_resolving_ones(fast):
    """150 discs to 1e3 s: the implicit settings (13 steps), the global step (18) and the
    converged run (the fix's step rule at adaptive 0.01, tol 1e-8) give the same force network:
    N_s correlated to 0.99, the mean |N_s|, the attractive share and the
    high-force contacts within a few % (measured: 1.6 %, 0.012, all alike).  The dumps of the
    implicit setting used to report the step's mean law: 100 % attractive against 53 %, a
    mean |N_s| 20 times too large."""
    _, res, _ = fast
    (row,) = res["rows"]
    cases = row["cases"]
    assert row["reference"] == "converged"  # (adaptive 0.01: 83 steps, 13 implicit)
    step, implicit = cases["step"], cases["implicit"]
    assert implicit["steps"] < step["steps"] < cases["converged"]["steps"]
    conv = cases["converged"]["final"]["mean_abs_N"]
    assert abs(implicit["final"]["mean_abs_N"] - conv) <= 0.05 * conv  # (measured 0.7 %)
    for c in ("step", "implicit"):
        f = cases[c]["forces"]  # against the converged run
        assert f["correlation"] >= 0.99 and f["high_jaccard"] >= 0.9, (c, f)
    a, b = step["final"], implicit["final"]
    assert abs(a["mean_abs_N"] - b["mean_abs_N"]) <= 0.05 * a["mean_abs_N"]
    assert abs(a["frac_attractive"] - b["frac_attractive"]) <= 0.05
    assert 0.2 < a["frac_attractive"] < 0.8  # (a mixed network: the share is informative)
    # explicit DEM at the automatic mass: a force network of inertia, far larger
    assert cases["explicit"]["final"]["mean_abs_N"] > 20 * a["mean_abs_N"]


def test_outputs_and_the_spread_of_each_measure(fast):
    study, res, out = fast
    # (compared as text: NaN, a spread without a reference value, is not equal to itself)
    saved = json.dumps(json.loads(out.read_text())["rows"], sort_keys=True)
    assert saved == json.dumps(res["rows"], sort_keys=True, default=str)
    (row,) = res["rows"]
    for m in study.MEASURES:
        values = {c: row["cases"][c]["final"][m] for c in row["cases"] if c != "explicit"}
        ref = row["cases"][row["reference"]]["final"][m]
        assert row["measures"][m]["spread_overdamped"] == study.spread(values, ref)
    md = out.with_suffix(".md").read_text()
    assert "## 150 discs" in md and md.count("\n| implicit | ") == 1


def test_the_helpers_examples():
    failures, tried = doctest.testmod(load_workflow("network_agreement_study"))
    assert tried >= 3 and failures == 0


@pytest.mark.parametrize(
    "args, message",
    [
        (["--cases", "implicit,nonsense"], "--cases 'implicit,nonsense': choose from implicit"),
        (["--cases", "implicit", "--reference", "step"], "--reference 'step' is not among"),
        (["--cases", "step,converged", "--reference", "step"], "converged run on the packing"),
    ],
)
def test_bad_cases_are_a_clear_error(capsys, args, message):
    with pytest.raises(SystemExit) as exc:
        load_workflow("network_agreement_study").main(args)
    assert exc.value.code != 0
    assert message in capsys.readouterr().err
