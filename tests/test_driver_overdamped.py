"""The overdamped integrator through in.sinter and sinternet run (integrator = "overdamped").

Adaptive steps: the run must end exactly at tend, the frames spread evenly in simulated time,
the forces balance, and the result must not depend on the decomposition (1 vs 2 ranks) nor on
the way it is run (lmp vs sinternet run), and a killed run resumes to the same end.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from runtools import (
    frame_positions,
    frames,
    last_positions,
    lmp_in_sinter,
    sinternet,
    write_config,
    write_preset,
)

from sinternet.physics import sintering_force

R50 = 40e-6
TEND = 5000.0
FRAMES = 10


def od_config(path, data, **run):
    """The overdamped run of this module (to TEND, FRAMES frames, in.sinter's mass) with ``run``
    keys on top."""
    keys = {"integrator": "overdamped", "tend": TEND, "frames": FRAMES, "mass": 2e10}
    return write_config(path, data, **{**keys, **run})


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return write_preset("random50", tmp_path_factory.mktemp("od") / "random50.data")


@pytest.fixture(scope="module")
def serial(data, tmp_path_factory):
    d = tmp_path_factory.mktemp("od1")
    # the mass plays no role in the balance, but it scales the preconditioner; in.sinter's
    # default (2e10 kg) is given so that lmp and sinternet run solve the very same systems
    cfg = od_config(d / "od.toml", data)
    sinternet("run", cfg, "--output", d / "run", "--quiet")
    return d / "run"


def contact_times(run_dir):
    text = (run_dir / "contacts.dump").read_text().splitlines()
    return [float(text[k + 1]) for k, ln in enumerate(text) if ln == "ITEM: TIME"]


def test_adaptive_run_ends_at_tend_with_frames_in_time(serial):
    s = json.loads((serial / "summary.json").read_text())
    assert s["status"] == "complete" and s["integrator"] == "overdamped"
    assert s["simulated_time"] == pytest.approx(TEND, rel=1e-12)
    times = contact_times(serial)
    assert len(times) == FRAMES + 1
    assert times[-1] == pytest.approx(TEND, rel=1e-12)
    # the steps land on every output time (landevery), so the frames are at k tend / frames
    np.testing.assert_allclose(times, np.arange(FRAMES + 1) * TEND / FRAMES, rtol=1e-12, atol=1e-9)
    # adaptive: fewer steps than a fixed 1 s step would take, and the step grew
    th = np.loadtxt(serial / "thermo.dat", comments="#", ndmin=2)
    assert s["steps"] < TEND and th[:, 2].max() > 5.0


def test_forces_balance_in_every_frame(serial):
    """The residual forces meet the solver's criterion: |r| <= od_tol sqrt(sum_contacts F_s^2)
    (r over forces and torques / R; the forces alone must satisfy it too)."""
    fs = sintering_force(R50)
    tol = 1e-5  # od_tol, the driver's default
    contacts = {step: len(rows) for step, rows, _ in frames(serial / "contacts.dump")}
    for step, rows, cols in frames(serial / "atoms.dump"):
        f = np.hypot(rows[:, cols.index("fx")], rows[:, cols.index("fy")])
        assert np.sqrt(np.sum(f**2)) <= tol * fs * np.sqrt(contacts[step]), step
        assert f.max() < 1e-3 * fs, step
    # and the contact forces themselves are not zero (they balance, they do not vanish)
    _, c, ccols = frames(serial / "contacts.dump")[-1]
    assert np.abs(c[:, ccols.index("N_s")]).max() > 1e-9 * fs


@pytest.fixture(scope="module")
def reference(data, tmp_path_factory):
    """The same run converged: od_tol 1e-10, od_adaptive 0.01 (1109 steps against ~150)."""
    d = tmp_path_factory.mktemp("odref")
    cfg = od_config(d / "od.toml", data, od_tol=1e-10, od_adaptive=0.01)
    sinternet("run", cfg, "--output", d / "run", "--quiet")
    return last_positions(d / "run")


def _error(run_dir, reference) -> float:
    """Max position error against the converged run, in R."""
    return float(np.abs(last_positions(run_dir) - reference).max() / R50)


def test_two_ranks_equal_one_at_a_tight_tolerance(data, tmp_path):
    """The decomposition does not change the solution: at od_tol 1e-8 (the defaults' step
    rule, od_adaptive 0.1) 1 and 2 ranks take the same steps and end at the same positions to
    the solver's tolerance (measured 2.5e-9 R at 5000 s; the CG sums its dot products in
    another order on 2 ranks)."""
    ends = []
    for np_ in (0, 2):
        cfg = od_config(tmp_path / f"od{np_}.toml", data, od_tol=1e-8)
        sinternet("run", cfg, "--output", tmp_path / f"run{np_}", "--quiet", np_=np_)
        s = json.loads((tmp_path / f"run{np_}" / "summary.json").read_text())
        ends.append((s["steps"], last_positions(tmp_path / f"run{np_}")))
    assert ends[0][0] == ends[1][0]
    d = np.abs(ends[0][1] - ends[1][1]).max()
    assert d < 2e-8 * R50, f"1 vs 2 ranks differ by {d / R50:.2e} R"


def test_two_ranks_at_the_defaults_within_their_accuracy(serial, reference, data, tmp_path):
    """At the driver's defaults (od_tol 1e-5, od_adaptive 0.1) the CG stops on another iterate
    within the tolerance on 2 ranks, so the two runs differ (measured: 1.8e-6 R at 5000 s,
    both 145 steps; at od_tol 1e-4 the step sequences branched, 152 vs 145 steps, 5.2e-5 R).
    Both are as accurate as the defaults are: their error against the converged run is
    1.9e-4 R each, and the two runs are closer to each other than either is to the converged
    answer."""
    cfg = od_config(tmp_path / "od.toml", data)
    sinternet("run", cfg, "--output", tmp_path / "run", "--quiet", np_=2)
    e1, e2 = _error(serial, reference), _error(tmp_path / "run", reference)
    assert e1 < 5e-4 and e2 < 5e-4, (e1, e2)
    # the end-of-run check runs on rank 0 and its figures reach the summary
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert s["solve_check"]["resolved"] is True and s["solve_check"]["discs"] == 50
    d = np.abs(last_positions(serial) - last_positions(tmp_path / "run")).max() / R50
    assert d < e1, f"1 vs 2 ranks differ by {d:.2e} R, more than the defaults' error {e1:.2e} R"


def test_end_of_run_checks_the_solve(serial, data, tmp_path):
    """The summary has the final state's solve check (sinternet.soft_modes.check) at the run's
    od_tol; sinternet check-solve finds the same from the run directory's last frame; and
    od_check = "off" skips it."""
    s = json.loads((serial / "summary.json").read_text())
    check = s["solve_check"]
    assert check["resolved"] is True and check["tol"] == 1e-5 and check["discs"] == 50
    assert check["missed"] < 1e-2 and check["iterations"] > 0
    p = sinternet("check-solve", serial, "--json", tmp_path / "c.json")
    assert "atoms.dump, step" in p.stdout and "resolved at tol 1e-05" in p.stdout
    again = json.loads((tmp_path / "c.json").read_text())
    assert again["iterations"] == pytest.approx(check["iterations"], abs=2)
    assert again["missed"] == pytest.approx(check["missed"], rel=0.05)
    # every 5th frame and the last: frames 0, 5, 10 of the 11
    p = sinternet("check-solve", serial, "--every", "5", "--json", tmp_path / "f.json")
    frames_checked = json.loads((tmp_path / "f.json").read_text())["frames"]
    assert [f["source"].rsplit(" ", 1)[1] for f in frames_checked] == [
        str(s) for s in sorted({step for step, _, _ in frames(serial / "atoms.dump")})[::5]
    ]
    assert p.stdout.count("check-solve: ") == 3 and all(f["resolved"] for f in frames_checked)
    cfg = od_config(tmp_path / "off.toml", data, od_check="off", tend=200.0)
    sinternet("run", cfg, "--output", tmp_path / "off", "--quiet")
    assert "solve_check" not in json.loads((tmp_path / "off" / "summary.json").read_text())


def test_lmp_equals_sinternet_run(serial, data, tmp_path):
    lmp_in_sinter(
        {
            "data": data,
            "integrator": "overdamped",
            "tend": TEND,
            "frames": FRAMES,
            "out": tmp_path / "lmp",
        },
        "-log",
        "none",
        cwd=tmp_path,
    )
    # the driver runs in chunks of steps; the fix keeps its step control across runs
    np.testing.assert_allclose(
        last_positions(tmp_path / "lmp"), last_positions(serial), rtol=0, atol=1e-6 * R50
    )
    np.testing.assert_allclose(contact_times(tmp_path / "lmp"), contact_times(serial), rtol=1e-8)


def test_resume_extends_to_the_same_end(serial, reference, data, tmp_path):
    """A run to tend/2, resumed from its last restart to tend: the same end state to the
    integration accuracy of the defaults (od_adaptive 0.1).  After read_restart the first step
    is an Euler step and the step sequence differs from the unbroken run's: measured at 5000 s
    the resumed run is 9.2e-5 R from the unbroken one, whose own error against the converged
    run is 3.2e-4 R; the resumed run is as accurate."""
    cfg = od_config(tmp_path / "od.toml", data, tend=TEND / 2, restart_every=50)
    sinternet("run", cfg, "--output", tmp_path / "run", "--quiet")
    sinternet("run", "--resume", tmp_path / "run", "--tend", TEND, "--quiet")
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert s["status"] == "complete"
    assert s["simulated_time"] == pytest.approx(TEND, rel=1e-12)
    e_unbroken, e_resumed = _error(serial, reference), _error(tmp_path / "run", reference)
    assert e_resumed < 5e-4, e_resumed
    d = np.abs(last_positions(serial) - last_positions(tmp_path / "run")).max() / R50
    assert d < e_unbroken, (
        f"resumed run differs by {d:.2e} R, the defaults' error {e_unbroken:.2e} R"
    )


def test_events_implicit_takes_fewer_steps_at_the_same_accuracy(serial, reference, data, tmp_path):
    """run.od_events = "implicit" (young 0.5 gaps implicit resume yes): new necks and gaps
    closing within a step solved inside it, in fewer steps (measured 54 against 152 to 5000 s)
    and on this loose 50-disc cluster as accurately as the default: 0.17 % of the RMS
    displacement and 1.4e-4 R max against the converged run (the default: 0.32 %, 3.2e-4 R;
    with gaps pass instead, 10 steps but 3.1 %, 2.8e-3 R; on random layers of 500-2000 discs
    at area fraction 0.8 the setting is 0.1-0.8 %, bench_scaling).  lmp with an unknown
    od_events stops at the fix, naming it."""
    cfg = od_config(tmp_path / "od.toml", data, od_events="implicit")
    sinternet("run", cfg, "--output", tmp_path / "run", "--quiet")
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    base = json.loads((serial / "summary.json").read_text())
    assert s["status"] == "complete" and s["simulated_time"] == pytest.approx(TEND, rel=1e-12)
    assert contact_times(tmp_path / "run") == pytest.approx(contact_times(serial), rel=1e-12)
    e_default, e_events = _error(serial, reference), _error(tmp_path / "run", reference)
    x0 = frame_positions(serial, 0)
    disp = np.sqrt(np.mean(np.sum((reference - x0) ** 2, axis=1)))
    rms = lambda run: np.sqrt(np.mean(np.sum((last_positions(run) - reference) ** 2, axis=1)))
    assert rms(serial) / disp < 0.005 and e_default < 5e-4
    assert rms(tmp_path / "run") / disp < 0.005 and e_events < 5e-4
    assert s["steps"] < 0.5 * base["steps"]
    proc = lmp_in_sinter(
        {
            "data": data,
            "integrator": "overdamped",
            "tend": TEND,
            "od_events": "local",
            "out": tmp_path / "bad",
        },
        "-log",
        "none",
        cwd=tmp_path,
        check=False,
    )
    assert (
        proc.returncode != 0 and "od_events_must_be_step_or_implicit" in proc.stdout + proc.stderr
    )
