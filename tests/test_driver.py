"""sinternet run: same result as lmp, 2 ranks = 1 rank, resume = unbroken, stability guard."""

from __future__ import annotations

import glob
import json
import math
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from runtools import (
    frames,
    last_positions,
    lmp_in_sinter,
    no_traceback,
    sinternet,
    sinternet_exe,
    thermo,
    write_config,
    write_preset,
)

from sinternet import driver, physics
from sinternet.lammps_env import subprocess_env
from sinternet.rundir import restart_files

MASS = 6e7  # kg: stable for the 50-disc benchmark at dt = 1 s up to t ~ 1e4 s


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    d = tmp_path_factory.mktemp("bench")
    return write_preset("random50", d / "random50.data"), d


def test_python_run_equals_lmp(bench):
    data, d = bench
    cfg = write_config(
        d / "same.toml", data, tend=800.0, mass=MASS, dump_every=200, restart_every=400
    )
    sinternet("run", cfg, "--output", d / "py", "--quiet")
    lmp_in_sinter(
        {
            "data": data,
            "tend": "800.0",
            "mass": repr(MASS),
            "dump_every": "200",
            "restart_every": "400",
            "out": d / "lmp",
        },
        "-log",
        "none",
        "-screen",
        "none",
        "-nocite",
        cwd=d,
    )
    # the same script, the same commands: the dumps agree bit for bit
    for name in ("atoms.dump", "contacts.dump", "thermo.dat"):
        assert (d / "py" / name).read_bytes() == (d / "lmp" / name).read_bytes(), name
    s = json.loads((d / "py" / "summary.json").read_text())
    assert s["status"] == "complete" and s["steps"] == 800 and s["simulated_time"] == 800.0
    assert s["mass"] == MASS and s["mass_mode"] == "given" and s["ranks"] == 1
    assert s["contacts"]["start"] > 50 and s["shrinkage"] > 0  # mean coordination > 2
    assert s["frames"] == 5 and "inertia" in s and s["stability"]["start"]["dt_bound"] > 1
    for name in (
        "input.toml",
        "config.toml",
        "packing.data",
        "log.lammps",
        "restart.400",
        "restart.800",
        "progress.json",
    ):
        assert (d / "py" / name).exists(), name


def test_two_ranks_equal_one_rank(bench):
    data, d = bench
    cfg = write_config(d / "np.toml", data, tend=3000.0, mass="auto", frames=3)
    sinternet("run", cfg, "--output", d / "np1", "--quiet")
    sinternet("run", cfg, "--output", d / "np2", "--quiet", np_=2)
    s1 = json.loads((d / "np1" / "summary.json").read_text())
    s2 = json.loads((d / "np2" / "summary.json").read_text())
    assert (s1["ranks"], s2["ranks"]) == (1, 2)
    assert s1["mass"] == s2["mass"]
    x1, x2 = last_positions(d / "np1"), last_positions(d / "np2")
    disp = np.abs(x1 - frames(d / "np1" / "atoms.dump")[0][1][:, 2:4]).max()
    assert np.abs(x1 - x2).max() <= 1e-9 * disp + 1e-15
    assert len(frames(d / "np2" / "contacts.dump")[-1][1]) == len(
        frames(d / "np1" / "contacts.dump")[-1][1]
    )


def _past_first_restart(run_dir: Path) -> bool:
    """Whether a restart file is there and thermo.dat has a row after its step."""
    if not run_dir.is_dir() or not (restarts := restart_files(run_dir)):
        return False
    try:
        rows = (run_dir / "thermo.dat").read_text().splitlines()
    except FileNotFoundError:
        return False
    steps = [float(r.split()[0]) for r in rows[:-1] if r.strip() and not r.startswith("#")]
    return bool(steps) and steps[-1] > restarts[0][0]


def test_resume_equals_unbroken(bench):
    data, d = bench
    cfg = write_config(
        d / "long.toml",
        data,
        tend=150000.0,
        mass=4e8,
        frames=15,
        restart_every=10000,
        progress_every=2000,
    )
    sinternet("run", cfg, "--output", d / "full", "--quiet")
    # a real run, killed (SIGKILL) once its first restart file is complete: the run has gone
    # on past it (a thermo row after its step; killed while LAMMPS writes it, the file is
    # empty and the run cannot resume, as the driver says).  On a loaded machine the poll may
    # not run before the run ends: then again, in a fresh folder
    for attempt in range(3):
        kill = d / f"kill{attempt}"
        proc = subprocess.Popen(
            [sinternet_exe(), "run", str(cfg), "--output", str(kill), "--quiet"],
            env=subprocess_env(),
        )
        deadline = time.time() + 120
        while not _past_first_restart(kill) and proc.poll() is None:
            assert time.time() < deadline
            time.sleep(0.005)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        if not (kill / "summary.json").exists():
            break
    assert glob.glob(str(kill / "restart.*")), "the run ended before its first restart"
    assert not (kill / "summary.json").exists(), "the run ended before it could be killed"
    sinternet("run", "--resume", kill, "--quiet")
    s = json.loads((kill / "summary.json").read_text())
    assert s["status"] == "complete" and s["steps"] == 150000 and s["resumed_from"]
    # the resumed run has the same frames and rows as the unbroken one ...
    fa, fb = frames(kill / "atoms.dump"), frames(d / "full" / "atoms.dump")
    assert [f[0] for f in fa] == [f[0] for f in fb]
    ta, tb = thermo(kill), thermo(d / "full")
    assert ta.shape == tb.shape and (ta[:, 0] == tb[:, 0]).all()
    assert [f[0] for f in frames(kill / "contacts.dump")] == [f[0] for f in fa]
    # ... and the same end state: read_restart recomputes the forces of the restart step with
    # full-step velocities (the law is viscous), a round-off-sized difference that decays
    xa, xb = last_positions(kill), last_positions(d / "full")
    moved = np.abs(xb - fb[0][1][:, 2:4]).max()
    # LAMMPS re-evaluates the velocity-dependent forces with full-step velocities after
    # read_restart: ~1e-7 of the displacement (doc/findings.md), far below this bound
    assert np.abs(xa - xb).max() < 1e-6 * moved
    assert math.isclose(
        s["shrinkage"],
        json.loads((d / "full" / "summary.json").read_text())["shrinkage"],
        rel_tol=1e-7,
    )


def test_resume_of_a_complete_run_is_refused(bench, capsys):
    from sinternet import cli

    data, d = bench
    cfg = write_config(d / "short.toml", data, tend=400.0, mass=MASS, restart_every=200)
    assert cli.main(["run", str(cfg), "--output", str(d / "done"), "--quiet"]) == 0
    assert cli.main(["run", "--resume", str(d / "done"), "--quiet"]) == 2
    assert "already complete" in capsys.readouterr().err
    # ... but it can be extended
    assert cli.main(["run", "--resume", str(d / "done"), "--tend", "600", "--quiet"]) == 0
    s = json.loads((d / "done" / "summary.json").read_text())
    assert s["steps"] == 600 and [f[0] for f in frames(d / "done" / "atoms.dump")][-1] == 600
    # an occupied output folder is refused
    assert cli.main(["run", str(cfg), "--output", str(d / "done"), "--quiet"]) == 2
    assert "already holds a run" in capsys.readouterr().err


def test_stiffness_of_a_pair_matches_physics():
    r = 40e-6
    h = 1e-3 * r
    x = np.array([[0.0, 0.0, 0.0], [2 * r - h, 0.0, 0.0]])
    st = driver.stiffness(
        x, np.array([r, r]), np.array([1.0, 1.0]), np.array([1, 2]), physics.COPPER
    )
    cn = physics.normal_viscosity(h, r)
    ct = physics.tangential_viscosity(h, r)
    c = max(cn, driver.TANGENTIAL_WEIGHT * ct)
    assert st.contacts == 1 and st.coordination == 1
    assert math.isclose(st.c_max, c, rel_tol=1e-9)
    assert math.isclose(st.dt_bound, physics.explicit_stable_dt(1.0, c, 1), rel_tol=1e-9)
    # predicted growth: the closed form
    later = driver.stiffness(
        x, np.array([r, r]), np.array([1.0, 1.0]), np.array([1, 2]), physics.COPPER, grow_for=1e4
    )
    h2 = physics.two_particle_overlap(1e4, h, r)
    assert math.isclose(
        later.c_max,
        max(physics.normal_viscosity(h2, r), 3.5 * physics.tangential_viscosity(h2, r)),
        rel_tol=1e-9,
    )


def test_guard_refuses_an_unstable_dt(bench, capsys):
    from sinternet import cli

    data, d = bench
    # mass 1e3 kg: the bound is ~1e-2 s, far below dt = 1 s
    cfg = write_config(d / "unstable.toml", data, tend=100.0, mass=1e3)
    assert cli.main(["run", str(cfg), "--output", str(d / "unstable"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "above the explicit stability bound" in err
    assert "use dt <=" in err and "run.mass >=" in err
    assert not (d / "unstable" / "atoms.dump").exists()
    # stable now, unstable once the necks grow: refused up front, with the mass that works
    cfg = write_config(d / "later.toml", data, tend=2e5, mass=MASS)
    assert cli.main(["run", str(cfg), "--output", str(d / "later"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "stable now but not after the necks grow" in err and "run.mass >=" in err
    needed = float(err.split("run.mass >= ")[1].split()[0])
    assert needed > MASS
    # the mass it names (3 digits, rounded) is tight: 1 % below it is refused again ...
    cfg = write_config(d / "below.toml", data, tend=2e5, mass=0.99 * needed)
    assert cli.main(["run", str(cfg), "--output", str(d / "below"), "--quiet"]) == 2
    assert "stable now but not after the necks grow" in capsys.readouterr().err
    # ... and 1 % above it the run starts and runs: killed once its first restart file (step
    # 1000) is written, without an error or a warning before it
    cfg = write_config(
        d / "needed.toml", data, tend=2e5, mass=1.01 * needed, frames=2, restart_every=1000
    )
    proc = subprocess.Popen(
        [sinternet_exe(), "run", str(cfg), "--output", str(d / "needed"), "--quiet"],
        env=subprocess_env(),
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.time() + 120
    while not glob.glob(str(d / "needed" / "restart.*")):
        assert proc.poll() is None, f"the run with the named mass ended: {proc.stderr.read()}"
        assert time.time() < deadline
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    _, err = proc.communicate()
    assert "sinternet: error" not in err and "sinternet: warning" not in err, err


def test_guard_accepts_a_stable_dt_and_auto_mass_is_stable(bench):
    data, d = bench
    cfg = write_config(d / "auto.toml", data, tend=5000.0, mass="auto", frames=5)
    proc = sinternet("run", cfg, "--output", d / "auto")
    assert "mass scaling (auto)" in proc.stdout
    s = json.loads((d / "auto" / "summary.json").read_text())
    assert s["status"] == "complete" and s["mass_mode"] == "auto"
    # dt = safety x the predicted bound at tend, and the bound reached is close to it
    assert s["stability"]["end"]["dt_bound"] >= 1.0 / 0.5 * 0.9
    assert s["stability"]["predicted_end"]["dt_bound"] >= 2.0


def test_blow_up_stops_with_a_clear_error(bench):
    data, d = bench
    # guard off and a mass 1e4 x too small: explicit integration explodes
    cfg = write_config(
        d / "boom.toml",
        data,
        tend=2000.0,
        mass=1e3,
        stability="off",
        progress_every=100,
        dump_every=100,
    )
    proc = sinternet("run", cfg, "--output", d / "boom", "--quiet", check=False)
    assert proc.returncode == 2 and no_traceback(proc.stderr)
    assert proc.stderr.count("\n") == 1
    assert "blown up" in proc.stderr or "flies apart" in proc.stderr
    s = json.loads((d / "boom" / "summary.json").read_text())
    assert s["status"] == "blown up" and s["steps"] < 2000
    # the dumps stop at or before the blow-up: no frame with non-finite numbers
    for _, rows, _ in frames(d / "boom" / "atoms.dump"):
        assert np.isfinite(rows).all()


def test_truncate_dump(tmp_path):
    p = tmp_path / "x.dump"
    frame = "ITEM: TIME\n{t}\nITEM: TIMESTEP\n{s}\nITEM: NUMBER OF ENTRIES\n1\nb\nb\nb\nb\n1 2\n"
    p.write_text("".join(frame.format(t=s * 1.0, s=s) for s in (0, 10, 20, 30)))
    assert driver.truncate_dump(p, 20) == 2
    assert p.read_text() == "".join(frame.format(t=s * 1.0, s=s) for s in (0, 10))
