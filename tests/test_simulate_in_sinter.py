"""The studies' engine runs the model through in.sinter: ``sinternet_studies.simulate`` sets up
``inputs/in.sinter`` (:class:`sinternet.simulation.Simulation`) and builds no LAMMPS commands of
its own.  Independent answer: the two-particle closed form h^3 = h0^3 + 27 gamma Delta_b t /
(4 R_p), in 2D and in 3D, for both integrators.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import sinternet_studies as report
from sinternet import physics, simulation
from sinternet.physics import COPPER
from sinternet_studies import simcore

T = 98.0


def _closed_form(h0: float, m=COPPER) -> float:
    return float(physics.two_particle_overlap(T, h0, report.TWO_RADIUS, m))


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize(
    "kw",
    [
        {"mass": 2e6, "dt": 0.3},
        {
            "mass": 1.0,
            "dt": 1e-3,
            "integrator": "overdamped",
            "od": {"tol": 1e-10, "adaptive": 1e-3},
        },
    ],
    ids=["explicit", "overdamped"],
)
def test_two_particles_follow_the_closed_form(dim, kw):
    x, r, h0 = report.two_particles()
    res = report.simulate(x, r, times=[T], checks=2, dim=dim, **kw)
    assert res.ok, res.message
    snap = res.snapshots[0]
    assert snap.time == pytest.approx(T, rel=1e-12)
    assert len(snap.h) == 1
    exact = _closed_form(h0)
    assert abs(snap.h[0] - exact) / exact < 1e-3
    # symmetric shrinkage along x: the centres stay on the axis (and in the plane in 3D)
    assert np.all(np.abs(snap.pos[:, 1]) < 1e-12 * report.TWO_RADIUS)


def test_simulate_runs_the_script_that_simulation_opens(tmp_path, monkeypatch):
    """A copy of in.sinter whose pair_coeff doubles gamma doubles the rate of the closed form:
    the contact law of simulate is the one in.sinter defines."""
    text = simulation.script_path().read_text()
    assert text.count("gamma ${gamma}") == 1
    copy = tmp_path / "in.sinter"
    copy.write_text(text.replace("gamma ${gamma}", "gamma $(2*v_gamma)"))
    monkeypatch.setattr(simulation, "script_path", lambda: Path(copy))
    x, r, h0 = report.two_particles()
    res = report.simulate(x, r, mass=2e6, dt=0.3, times=[T], checks=2)
    assert res.ok, res.message
    doubled = dataclasses.replace(COPPER, gamma=2 * COPPER.gamma)
    assert abs(res.snapshots[0].h[0] - _closed_form(h0, doubled)) / _closed_form(h0, doubled) < 1e-3
    assert abs(res.snapshots[0].h[0] - _closed_form(h0)) / _closed_form(h0) > 0.1


def test_simulate_builds_no_lammps_commands():
    """Only run control is left in simcore (run, timestep, the velocities at rest)."""
    source = inspect.getsource(simcore)
    model = "pair_style|pair_coeff|create_atoms|create_box|region|fix|boundary|dimension|neighbor"
    assert not re.findall(rf"""f?["'](?:{model}) """, source)


@pytest.mark.parametrize("rotations", ["yes", "no"])
def test_rotations_variable(tmp_path, rotations):
    """rotations no: fix nve, omega stays 0 where the tangential viscosity makes torques."""
    p = report.benchmark_packing("random50")
    data = simcore.write_particles(tmp_path / "p.data", p.positions, p.radii)
    v = simcore.simulate_variables(
        data,
        tmp_path / "out",
        p.radii,
        mass=2e10,
        dt=1.0,
        tend=20.0,
        integrator="explicit",
        od=None,
        eta=COPPER.eta,
        rotations=rotations == "yes",
        dim=2,
        amin=report.AMIN,
        material=COPPER,
    )
    assert v["rotations"] == rotations
    sim = simulation.Simulation(simulation.world(), v)
    try:
        sim.run_to(20)
        omega = np.array(sim.lmp.numpy.extract_atom("omega")[: p.n, :], dtype=float)
        fixes = sim.lmp.available_ids("fix")
    finally:
        sim.close()
    assert "integrate" in fixes and "guard" not in fixes  # halt_every 0: no guard
    if rotations == "yes":
        assert np.abs(omega).max() > 0
    else:
        assert np.abs(omega).max() == 0


def test_lmp_runs_in_sinter_in_3d(tmp_path):
    """lmp -in inputs/in.sinter -var dimension 3: spheres free in z, the z columns in use."""
    from sinternet.lammps_env import executable, subprocess_env

    x, r, _ = report.two_particles()
    data = simcore.write_particles(tmp_path / "two.data", x, r, dim=3)
    script = tmp_path / "in.sinter"
    shutil.copy(simulation.script_path(), script)
    proc = subprocess.run(
        [executable("lmp"), "-in", str(script), "-log", "none", "-screen", "none", "-nocite"]
        + ["-var", "data", str(data), "-var", "dt", "0.3", "-var", "tend", "30", "-var", "mass"]
        + ["2e6", "-var", "dump_every", "50", "-var", "dimension", "3", "-var", "out"]
        + [str(tmp_path / "out")],
        env=subprocess_env(),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    log = (tmp_path / "out" / "log.lammps").read_text().splitlines()
    assert "boundary f f f" in log and not any(q.startswith("fix twod") for q in log)
    rows = (tmp_path / "out" / "thermo.dat").read_text().split("\n")
    assert len([q for q in rows if q.strip() and not q.startswith("#")]) == 3  # steps 0, 50, 100


@pytest.mark.parametrize(
    "integrator, od_events, limit_in_R",
    [("explicit", "step", 0.1), ("overdamped", "step", 0.25), ("overdamped", "implicit", 1.0)],
)
def test_the_guard_allows_the_moves_the_integrator_allows(
    tmp_path, integrator, od_events, limit_in_R
):
    """in.sinter's blow-up guard: explicit DEM stops at a move of 0.1 R in one step (beyond it
    the integration is unstable); the overdamped fix keeps every step within half its skin
    itself, so its guard stops only at a whole skin (0.25 R, or one radius with od_events
    implicit). A 0.1 R limit stopped a 32 000-disc layer with precond factor at step 30, where a
    rim disc that the factor resolves moved 0.1-0.5 R within the fix's own rule."""
    from sinternet.config import config_from_dict

    p = report.benchmark_packing("random50")
    out = tmp_path / "out"
    out.mkdir()
    simcore.write_particles(out / simulation.DATA_NAME, p.positions, p.radii)
    cfg = config_from_dict(
        {
            "packing": {"data": str(out / simulation.DATA_NAME)},
            "run": {"integrator": integrator, "od_events": od_events, "tend": 10.0},
        }
    )
    sim = simulation.Simulation(
        simulation.world(), simulation.lammps_variables(cfg, out, 1.0, None)
    )
    try:
        limit = sim.move_limit
    finally:
        sim.close()
    assert limit == pytest.approx(limit_in_R * float(p.radii[0]), rel=1e-12)
