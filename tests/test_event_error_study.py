"""workflows/event_error_study.py --fast: the implicit setting against an event-resolving
reference on 50-disc layers; the reference is checked against a finer run of itself, and the
reported errors against a hand-built case."""

from __future__ import annotations

import json

import numpy as np
import pytest
from runtools import load_workflow


@pytest.fixture(scope="module")
def fast(tmp_path_factory):
    out = tmp_path_factory.mktemp("events") / "events.json"
    study = load_workflow("event_error_study")
    return study, study.main(["--fast", "--output", str(out)]), out


def test_the_reference_is_converged_and_the_cases_steps_are_few(fast):
    """The reference (adaptive 0.01) ends within 1e-4 R of the same at adaptive 0.003, far
    closer than any case to it; the implicit setting takes a fraction of its steps; and the
    layers' discs move (the errors are relative to a real displacement)."""
    study, res, _ = fast
    assert [r["seed"] for r in res["rows"]] == [58, 47]
    assert res["cases"] == study.CASES
    for r in res["rows"]:
        assert r["steps"]["implicit"] * 5 <= r["steps"]["reference"]
        assert sorted(r["errors"]) == sorted(study.CASES)
        for e in r["errors"].values():
            assert e["rms_displacement_over_R"] > 1e-3
    (checked,) = [r for r in res["rows"] if "reference_check_error" in r]
    c = checked["reference_check_error"]
    assert c["max_dx_over_R"] < 1e-4
    assert c["max_dx_over_R"] < 0.1 * min(e["max_dx_over_R"] for e in checked["errors"].values())
    assert checked["steps"]["reference_check"] > 2 * checked["steps"]["reference"]


def test_outputs_and_the_goal_counts(fast):
    study, res, out = fast
    assert json.loads(out.read_text())["rows"] == json.loads(json.dumps(res["rows"]))
    md = out.with_suffix(".md").read_text()
    assert sum(ln.startswith("| 58 ") or ln.startswith("| 47 ") for ln in md.splitlines()) == 2
    for case in study.CASES:
        count = sum(
            r["errors"][case]["rms_dx_over_rms_displacement"] <= 0.01
            and r["errors"][case]["max_dx_over_R"] <= 0.01
            for r in res["rows"]
        )
        assert res["within_goal"][case] == count
        assert f"{case} {count}" in md.splitlines()[-1]
        assert f"- `{case}`: {study.SETTINGS[case]}" in md


def test_an_unknown_case_is_a_clear_error(capsys):
    with pytest.raises(SystemExit) as exc:
        load_workflow("event_error_study").main(["--cases", "implicit,nonsense"])
    assert exc.value.code != 0
    assert "--cases 'implicit,nonsense': choose from implicit" in capsys.readouterr().err


def test_error_of_a_hand_built_case():
    """Two of four discs 3e-3 R off a reference that moved every disc by 0.1 R: RMS 3e-3 /
    sqrt(2) over 0.1, max 3e-3.  Forces: of the reference's contacts (1,2): -2, (2,3): 1,
    (3,4): -1, the run has (1,2): -2, (2,3): -1 and (1,4): 1 (on the two shared contacts the
    differences 0 and 2: RMS sqrt(2), over the reference's mean |N_s| there, 3/2)."""
    study = load_workflow("event_error_study")
    R = study.R
    x0 = np.zeros((4, 2))
    ref = x0 + [0.1 * R, 0.0]
    xy = ref.copy()
    xy[:2, 1] += 3e-3 * R
    ref_contacts = {(1, 2): -2.0, (2, 3): 1.0, (3, 4): -1.0}
    contacts = {(1, 2): -2.0, (2, 3): -1.0, (1, 4): 1.0}
    e = study.error_of({"xy": xy, "contacts": contacts}, {"xy": ref, "contacts": ref_contacts}, x0)
    assert e["rms_displacement_over_R"] == pytest.approx(0.1)
    assert e["rms_dx_over_rms_displacement"] == pytest.approx(3e-3 / np.sqrt(2) / 0.1)
    assert e["max_dx_over_R"] == pytest.approx(3e-3)
    assert e["ns_rms_over_mean_abs"] == pytest.approx(np.sqrt(2.0) / 1.5)
    assert e["contacts_differ"] == pytest.approx(0.5)  # 2 shared of 4 in either
    assert e["attractive"] == pytest.approx(2 / 3) and e["attractive_ref"] == pytest.approx(2 / 3)


def test_the_layer_is_the_tests_packing50():
    """The study's layer is the one of the fix's tests (tests/odlaw.py packing50)."""
    from odlaw import packing50

    study = load_workflow("event_error_study")
    x, radii = study.layer(58)
    xt, rt = packing50(seed=58)
    np.testing.assert_array_equal(x, xt)
    np.testing.assert_array_equal(radii, rt)
