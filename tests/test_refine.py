"""sinternet refine: events of a run, dense re-runs of their windows from restart files.

Checked against independent answers: the coarse run's own dumps (read by the test's parser,
runtools.frames), hand-built dump series with planted events (dumpfactory), and a Python
evaluation of the LAMMPS dump schedule.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from dumpfactory import frame, triangular_patch, write_run
from runtools import frames, load_workflow, sinternet, write_config, write_preset

from sinternet import cli, refine
from sinternet.analyze import analyze_run

DUMP_EVERY = 1000
RESTART_EVERY = 2000
# (to 3e4 s: the 50-disc layer then has a new high force and a decaying chain to refine; to
# 1.2e4 s it had no decaying chain that lives >= 2 coarse frames)
TEND = 30000.0


@pytest.fixture(scope="module")
def coarse(tmp_path_factory) -> Path:
    """The 50-disc benchmark, explicit, 31 coarse frames, restart files every 2000 steps."""
    d = tmp_path_factory.mktemp("refine")
    data = write_preset("random50", d / "random50.data")
    cfg = write_config(
        d / "r50.toml",
        data,
        tend=TEND,
        mass="auto",
        dump_every=DUMP_EVERY,
        restart_every=RESTART_EVERY,
    )
    sinternet("run", cfg, "--output", d / "run", "--quiet")
    analyze_run(d / "run", d / "run" / "network.h5", progress=False)
    return d / "run"


def _by_step(path: Path) -> dict[int, tuple[np.ndarray, list[str]]]:
    return {s: (rows, cols) for s, rows, cols in frames(path)}


def _forces(rows: np.ndarray, cols: list[str]) -> dict[tuple[int, int], float]:
    a, b = rows[:, cols.index("id1")].astype(int), rows[:, cols.index("id2")].astype(int)
    return {(min(x, y), max(x, y)): f for x, y, f in zip(a, b, rows[:, cols.index("N_s")])}


def _sorted_rows(rows: np.ndarray, cols: list[str], key: str = "id") -> np.ndarray:
    if key == "id":
        return rows[np.argsort(rows[:, cols.index("id")])]
    a, b = rows[:, cols.index("id1")], rows[:, cols.index("id2")]
    return rows[np.lexsort((np.maximum(a, b), np.minimum(a, b)))]


# ---------------------------------------------------------------------------------------------
def test_dense_rerun_reproduces_the_coarse_frames(coarse, tmp_path):
    s0, s1 = 5000, 7000
    info = refine.rerun_window(
        coarse,
        tmp_path / "w",
        (s0, s1),
        (float(s0), float(s1)),
        frames=20,
        coarse_steps=range(0, int(TEND) + 1, DUMP_EVERY),
    )
    assert info["start"] == "restart.4000" and info["lead_in_steps"] == 1000
    ca, cc = _by_step(coarse / "atoms.dump"), _by_step(coarse / "contacts.dump")
    da, dc = _by_step(tmp_path / "w" / "atoms.dump"), _by_step(tmp_path / "w" / "contacts.dump")
    # dense: every 100 steps, only inside the window, both dumps on the same steps
    assert sorted(da) == list(range(s0, s1 + 1, 100)) and sorted(dc) == sorted(da)
    assert not list((tmp_path / "w").glob("restart.*"))
    x0 = _sorted_rows(*ca[s0])[:, 2:4]
    moved = np.abs(_sorted_rows(*ca[s1])[:, 2:4] - x0).max()
    for s in (s0, s0 + DUMP_EVERY, s1):
        a, b = _sorted_rows(*ca[s]), _sorted_rows(*da[s])
        cols = ca[s][1]
        xy = [cols.index("x"), cols.index("y")]
        # positions: the dump's 10 significant digits, plus the restart perturbation, which
        # the driver's resume test bounds by 1e-6 of the displacement (doc/findings.md: 1.6e-7)
        assert np.abs(a[:, xy] - b[:, xy]).max() <= 1e-9 * np.abs(a[:, xy]).max() + 1e-6 * moved
        c, e = _sorted_rows(*cc[s], key="pair"), _sorted_rows(*dc[s], key="pair")
        ccols = cc[s][1]
        assert np.array_equal(c[:, :2].min(axis=1), e[:, :2].min(axis=1))  # same contacts
        assert np.array_equal(c[:, :2].max(axis=1), e[:, :2].max(axis=1))
        n_c, n_d = c[:, ccols.index("N_s")], e[:, ccols.index("N_s")]
        mean = np.abs(n_c).mean()
        # N_s: read_restart evaluates the velocity-dependent forces of the restart step with
        # full-step velocities; measured <= 2e-6 <|N_s|> on this benchmark, bound 1e-5
        assert np.abs(n_c - n_d).max() <= 1e-5 * mean
    # ... a bound far below what happens in the window: N_s changes by O(<|N_s|>) per frame
    n0, n1 = _forces(*cc[s0]), _forces(*cc[s0 + DUMP_EVERY])
    change = max(abs(n0[k] - n1[k]) for k in n0.keys() & n1.keys())
    assert change > 1e-2 * np.mean(np.abs(list(n0.values())))
    # the module's own comparison says the same
    agree = refine.compare_with_coarse(coarse, tmp_path / "w", (s0, s1), info["start_step"])
    assert len(agree["frames"]) == 3 and agree["same_contacts"] and agree["dN"] <= 1e-5
    assert agree["dt"] == 0.0


def test_window_before_the_first_restart_reruns_from_the_data_bit_for_bit(coarse, tmp_path):
    info = refine.rerun_window(coarse, tmp_path / "w", (0, 2000), (0.0, 2000.0), frames=8)
    assert info["start"] == "packing.data" and info["lead_in_steps"] == 0
    for name in ("atoms.dump", "contacts.dump"):
        ref, got = _by_step(coarse / name), _by_step(tmp_path / "w" / name)
        assert sorted(got) == list(range(0, 2001, 250))
        for s in (0, 1000, 2000):  # the coarse frames inside: the very same numbers
            assert np.array_equal(ref[s][0], got[s][0]), (name, s)


def test_rerun_on_two_ranks(coarse, tmp_path):
    info = refine.rerun_window(
        coarse, tmp_path / "w", (5000, 7000), (5000.0, 7000.0), frames=4, np=2
    )
    assert info["ranks"] == 2 and info["end_step"] == 7000
    ref, got = _by_step(coarse / "atoms.dump"), _by_step(tmp_path / "w" / "atoms.dump")
    assert sorted(got) == [5000, 5500, 6000, 6500, 7000]
    a, b = _sorted_rows(*ref[6000]), _sorted_rows(*got[6000])
    moved = np.abs(_sorted_rows(*ref[7000])[:, 2:4] - _sorted_rows(*ref[5000])[:, 2:4]).max()
    assert np.abs(a[:, 2:4] - b[:, 2:4]).max() <= 1e-9 * np.abs(a[:, 2:4]).max() + 1e-6 * moved


# ---------------------------------------------------------------------------------------------
def _formula_next(sched: refine.Schedule, x: float) -> float:
    """Evaluate the LAMMPS formula of a schedule in Python (same operators, 1/0 booleans)."""
    name = "step" if sched.mode == "step" else "time"
    return float(eval(sched.formula(), {}, {name: x}))  # noqa: S307 - our own formula


def test_dense_schedule_steps_and_its_lammps_formula():
    coarse = list(range(0, 20001, 1000))
    sched = refine.dense_schedule("step", 11000, 13000, 30, coarse)
    pts = np.array(sched.points)
    assert pts[0] == 11000 and pts[-1] == 13000 and np.all(np.diff(pts) > 0)
    assert {11000, 12000, 13000} <= set(pts.tolist()) and sched.coarse == [11000, 12000, 13000]
    assert np.diff(pts).max() < 1000 and len(pts) >= 31  # denser than the coarse frames
    # the formula gives the next point after any step, and a step past the window at the end
    for x in range(10000, 13001, 7):
        nxt = _formula_next(sched, x)
        later = pts[pts > x]
        assert nxt == (later[0] if len(later) else 13001)
    # a window shorter than the requested frames: every step, once
    short = refine.dense_schedule("step", 100, 110, 30, [100, 110])
    assert short.points == list(range(100, 111))


def test_dense_schedule_times():
    coarse = [0.0, 1000.987, 2005.3, 3002.1]
    sched = refine.dense_schedule("time", 1000.987, 3002.1, 20, coarse)
    pts = np.array(sched.points)
    assert pts[0] == 1000.987 and pts[-1] == 3002.1 and 2005.3 in sched.points
    assert np.all(np.diff(pts) > 0) and np.diff(pts).max() <= (3002.1 - 1000.987) / 20 * 1.0001
    for x in np.linspace(900.0, 3002.1, 157):
        later = pts[pts > x]
        assert _formula_next(sched, x) == pytest.approx(
            later[0] if len(later) else 3002.1 + 2001.113, rel=1e-15
        )
    with pytest.raises(refine.UserError):
        refine.dense_schedule("time", 5.0, 5.0, 10)
    with pytest.raises(refine.UserError):
        refine.dense_schedule("step", 0, 100, 1)


def test_overdamped_window_frames_by_time(tmp_path):
    data = write_preset("random50", tmp_path / "r50.data")
    cfg = write_config(
        tmp_path / "od.toml",
        data,
        integrator="overdamped",
        tend=6000.0,
        frames=6,
        mass=2e10,
        restart_every=50,
    )
    sinternet("run", cfg, "--output", tmp_path / "od", "--quiet")
    times = [float(x) for x in _dump_times(tmp_path / "od" / "contacts.dump")]
    steps = sorted(_by_step(tmp_path / "od" / "contacts.dump"))
    t0, t1 = times[2], times[4]
    info = refine.rerun_window(
        tmp_path / "od",
        tmp_path / "w",
        (steps[2], steps[4]),
        (t0, t1),
        frames=20,
        coarse_times=times,
    )
    assert info["mode"] == "time" and info["start"].startswith("restart.")
    dense = _dump_times(tmp_path / "w" / "contacts.dump")
    # the adaptive fix lands on every scheduled time (in.sinter's landevery, chosen by the
    # re-run so that the dense points are its multiples): 21 frames, every 100 s
    np.testing.assert_allclose(dense, np.linspace(t0, t1, 21), rtol=1e-12)
    agree = refine.compare_with_coarse(
        tmp_path / "od", tmp_path / "w", (steps[2], steps[4]), info["start_step"], "time"
    )
    # the overdamped fix restarts with an Euler step and its own steps: agreement to the
    # integration accuracy (measured <= 4e-5 R over the three coarse frames; the defaults'
    # own error on this layer is 3.2e-4 R at 5000 s, test_driver_overdamped)
    assert len(agree["frames"]) == 3 and agree["dx_R"] < 1e-4, agree["dx_R"]


def _dump_times(path: Path) -> np.ndarray:
    lines = Path(path).read_text().splitlines()
    return np.array([float(lines[k + 1]) for k, ln in enumerate(lines) if ln == "ITEM: TIME"])


# ---------------------------------------------------------------------------------------------
R_FAKE = 1e-5
NX, NY = 10, 6
# particle rows of the patch (index = iy * NX + ix); atom id = index + 1
CHAIN_KEEP = [(0, 1), (1, 2)]  # high in every frame: a chain that lives on
CHAIN_DECAY = [(20, 21), (21, 22), (22, 23)]  # high in frames 0-3, then not: decays
CROSSING = (46, 47)  # low in frames 0-4, high from frame 5
NEW_HIGH = (42, 43)  # absent in frames 0-5, appears high in frame 6
PAIR_DROP = (7, 8)  # high in frames 0-2, then low (2 particles: no chain)
NEW_LOW = (56, 57)  # absent in frames 0-3, appears low in frame 4
N_FRAMES = 8


def _planted_series(tmp_path: Path) -> Path:
    from dumpfactory import touching_pairs

    pos = triangular_patch(NX, NY, R_FAKE, 0.02 * R_FAKE)
    pairs = [tuple(p) for p in touching_pairs(pos, R_FAKE).tolist()]
    fr = []
    for k in range(N_FRAMES):
        use, force = [], []
        for p in pairs:
            if (p == NEW_HIGH and k < 6) or (p == NEW_LOW and k < 4):
                continue
            f = -1.0
            if p in CHAIN_KEEP:
                f = -3.0
            elif p in CHAIN_DECAY and k <= 3:
                f = -3.0
            elif p == CROSSING and k >= 5:
                f = -4.0
            elif p == NEW_HIGH:
                f = -5.0
            elif p == PAIR_DROP and k <= 2:
                f = -3.0
            use.append(p)
            force.append(f)
        fr.append(frame(100 * k, pos, R_FAKE, use, force))
    run = tmp_path / "fake"
    write_run(run, fr, dt=1.0)
    analyze_run(run, run / "network.h5", progress=False)
    return run / "network.h5"


def test_events_of_a_planted_series_are_exactly_the_planted_ones(tmp_path):
    h5 = _planted_series(tmp_path)
    ev = refine.find_events(h5, top=10)
    ids = lambda p: (p[0] + 1, p[1] + 1)  # noqa: E731
    new = ev["new_high"]
    assert [(e.frame, e.contacts) for e in new] == [(6, [ids(NEW_HIGH)]), (5, [ids(CROSSING)])]
    assert new[0].details["new_contact"] and not new[1].details["new_contact"]
    assert new[0].score == pytest.approx(new[0].details["N_norm"] * -1)
    assert new[1].window_frames == (4, 6) and new[1].window_steps == (400, 600)
    assert new[0].window_frames == (5, 7) and new[0].rank == 1 and new[1].rank == 2
    dec = ev["chain_decay"]
    assert len(dec) == 1
    d = dec[0]
    assert d.frame == 3 and d.window_frames == (2, 4) and d.window_times == (200.0, 400.0)
    assert sorted(d.particles) == [21, 22, 23, 24]
    assert sorted(d.contacts) == sorted(ids(p) for p in CHAIN_DECAY)
    assert d.details["still_high_after"] == 0.0 and d.details["lifetime_frames"] == 4
    # top and kinds select
    assert len(refine.find_events(h5, ("new_high",), top=1)["new_high"]) == 1
    with pytest.raises(refine.UserError):
        refine.find_events(h5, ("rings",))


# ---------------------------------------------------------------------------------------------
def test_refine_command_end_to_end(coarse, capsys):
    assert cli.main(["refine", str(coarse), "--top", "1", "--frames", "10", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "refine done" in out and "index" in out
    index = json.loads((coarse / "events" / "index.json").read_text())
    assert [e["kind"] for e in index["events"]] == ["new_high", "chain_decay"]
    for e in index["events"]:
        w = Path(e["dir"])
        assert (w / "network.h5").is_file() and (w / "refine.json").is_file()
        steps = sorted(_by_step(w / "atoms.dump"))
        s0, s1 = e["window_steps"]
        assert steps[0] == s0 and steps[-1] == s1 and len(steps) == 11
        assert e["agreement"]["dN"] <= 1e-5 and e["agreement"]["same_contacts"]
    figs = refine.event_figures(coarse)
    assert set(figs["figures"]) == {"new_high_1", "chain_decay_1"}
    for name, path in figs["figures"].items():
        assert Path(path).is_file() and Path(path).stat().st_size > 10_000
        num = figs["events"][name]
        t0, t1 = num["window"]
        assert num["dense_interval"] < num["coarse_interval"]
        assert t0 <= num["bracket"][0] < num["bracket"][1] <= t1  # the event, resolved
        assert num["bracket"][1] - num["bracket"][0] == pytest.approx(num["dense_interval"])
        assert len(num["panel_times"]) >= 4


def _copy_run(src: Path, dst: Path, drop: str) -> Path:
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns(drop, "events"))
    return dst


@pytest.mark.parametrize(
    "drop,message",
    [
        ("network.h5", "run 'sinternet analyze"),
        ("restart.*", "run.restart_every"),
        ("config.toml", "not a sinternet run directory"),
    ],
)
def test_refine_user_errors_name_the_fix(coarse, tmp_path, capsys, drop, message):
    run = _copy_run(coarse, tmp_path / "run", drop)
    assert cli.main(["refine", str(run)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("sinternet: error: ") and err.count("\n") == 1 and message in err
    assert not (run / "events").exists() or not any((run / "events").iterdir())


def test_refine_bad_arguments_are_one_line(coarse, capsys):
    for argv, message in (
        (["refine", str(coarse), "--kinds", "rings"], "unknown event kind"),
        (["refine", str(coarse), "--frames", "2"], "--frames must be"),
        (["refine", "/nonexistent/run"], "run directory not found"),
    ):
        assert cli.main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err


def test_workflow_script_on_a_run(coarse, tmp_path, capsys):

    wf = load_workflow("paper_fig78")
    run = _copy_run(coarse, tmp_path / "run", "network.h5")  # analysed by the script itself
    assert wf.main([str(run), "--top", "1", "--frames", "6", "--np", "1"]) == 0
    out = capsys.readouterr().out
    assert "analysing" in out and "Fig. 7/8 events:" in out and "event between" in out
    saved = json.loads((run / "events" / "fig78.json").read_text())
    assert len(saved["lines"]) == len(saved["events"]) == 2
    assert (run / "events" / "fig7_new_high_1.png").is_file()


def test_refine_help_shows_its_defaults(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["refine", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "default: 30" in out and "default: 3" in out and "--np" in out
