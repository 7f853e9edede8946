"""Same trajectory whatever the decomposition: newton on/off, 1 vs 2 MPI ranks, restart.

A 60-disc jittered triangular patch (contact-rich, every disc with necks of different size),
1000 explicit steps of 1 s with a stable mass scaling, run with the ``lmp`` command of the wheel
(under ``mpiexec -n 2`` for the parallel case).
"""

from __future__ import annotations

import numpy as np
import pytest
from pairtools import (
    HEADER_2D,
    atoms_commands,
    box_command,
    hex_patch,
    pair_lines,
    read_custom_dump,
    read_local_dump,
    run_lmp,
)

R = 127e-6
STEPS = 1000


def setup_commands(newton: str = "on") -> str:
    rng = np.random.default_rng(11)
    x = hex_patch(60, R, 0.02 * R, 0.01 * R, seed=11)
    radii = R * rng.uniform(0.95, 1.05, size=len(x))
    return (
        HEADER_2D
        + f"newton {newton}\n"
        + box_command(4e-3)
        + atoms_commands(x, radii, mass=2e11)
        + pair_lines()
        + "neighbor 2e-5 bin\nneigh_modify every 1 delay 0 check yes\n"
        "fix 1 all nve/sphere\nfix 2 all enforce2d\ntimestep 1.0\n"
        "thermo 500\nthermo_style custom step time ke press\n"
    )


FINAL = (
    "write_dump all custom final.dump id x y vx vy omegaz fx fy modify sort id format float %.17g\n"
)


def final_state(tmp_path, name, script, np_ranks=1):
    d = tmp_path / name
    d.mkdir()
    run_lmp(script, d, np_ranks=np_ranks)
    return read_custom_dump(d / "final.dump")


INITIAL = "write_dump all custom initial.dump id x y modify sort id format float %.17g\n"


def rel_diff(a, b, key, origin=None):
    """Largest difference relative to the largest value; for positions relative to the largest
    displacement from ``origin`` (a much stricter measure than relative to |x|)."""
    if origin is not None:
        scale = np.abs(a[key] - origin[key]).max()
    else:
        scale = np.abs(a[key]).max()
    return np.abs(a[key] - b[key]).max() / scale


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ref")
    state = final_state(tmp, "serial", setup_commands("on") + INITIAL + f"run {STEPS}\n" + FINAL)
    state["initial"] = read_custom_dump(tmp / "serial" / "initial.dump")
    return state


def test_reference_moves(reference):
    """The comparison means something: the patch moved (by ~1e-5 R in 1000 s at these late-stage necks)."""
    disp = np.hypot(
        reference["x"] - reference["initial"]["x"], reference["y"] - reference["initial"]["y"]
    )
    assert disp.max() > 1e-5 * R


def compare(reference, other, tol):
    for key in ("x", "y"):
        assert rel_diff(reference, other, key, reference["initial"]) <= tol, key
    for key in ("vx", "vy", "omegaz"):
        assert rel_diff(reference, other, key) <= tol, key


def test_newton_off_equals_newton_on(tmp_path, reference):
    other = final_state(tmp_path, "off", setup_commands("off") + f"run {STEPS}\n" + FINAL)
    compare(reference, other, 1e-9)


def test_two_ranks_equal_one(tmp_path, reference):
    other = final_state(
        tmp_path, "mpi2", setup_commands("on") + f"run {STEPS}\n" + FINAL, np_ranks=2
    )
    assert len(other["id"]) == len(reference["id"])
    compare(reference, other, 1e-9)


def test_restart_split_equals_unbroken(tmp_path, reference):
    """write_restart at half time, read_restart, finish: the same trajectory.

    LAMMPS's setup step after read_restart evaluates the forces with the full-step velocities
    stored in the restart file, whereas the unbroken run used half-step velocities at that
    point; with a velocity-dependent law this perturbs one step, measured here to stay far
    below 1e-5 relative (positions) after the remaining 500 steps.
    """
    d = tmp_path / "split"
    d.mkdir()
    run_lmp(
        setup_commands("on") + f"run {STEPS // 2}\nwrite_restart half.restart\n", d, name="in.a"
    )
    second = (
        "read_restart half.restart\ncomm_modify vel yes\nneighbor 2e-5 bin\n"
        "neigh_modify every 1 delay 0 check yes\n"
        "fix 1 all nve/sphere\nfix 2 all enforce2d\ntimestep 1.0\n"
        f"run {STEPS // 2}\n" + FINAL
    )
    run_lmp(second, d, name="in.b", np_ranks=2)
    split = read_custom_dump(d / "final.dump")
    # pair style settings and coefficients came from the restart file (none were given)
    assert "sinter/coble" in (d / "log.lammps").read_text()
    for key in ("x", "y"):
        assert rel_diff(reference, split, key, reference["initial"]) <= 1e-5, key


LOCAL = (
    "compute ids all property/local patom1 patom2\n"
    "compute pc all pair/local p1 p2 p3 p4 p5\n"
    "dump loc all local {every} contacts.dump c_ids[1] c_ids[2] c_pc[1] c_pc[2] c_pc[3] c_pc[4]\n"
    "dump_modify loc format float %.17g\n"
)


def contact_forces(d):
    """Last frame of contacts.dump as {(id1, id2): (N_s, |T_s|)} with id1 < id2."""
    c = read_local_dump(d / "contacts.dump")
    keys = zip(
        np.minimum(c["c_ids[1]"], c["c_ids[2]"]).astype(int),
        np.maximum(c["c_ids[1]"], c["c_ids[2]"]).astype(int),
    )
    return {k: (n, t) for k, n, t in zip(keys, c["c_pc[1]"], c["c_pc[2]"])}


OVERDAMPED = {
    "overdamped": "tol 1e-12 adaptive 0",
    # young contacts: the balance the fix solves for the dump steps (solve_instant)
    "overdamped_young": "tol 1e-12 adaptive 0.1 hfloor 3e-4 young 0.5 gaps implicit resume yes",
}


@pytest.mark.parametrize("integrator", ["explicit", *OVERDAMPED])
def test_dumped_contact_forces_same_on_two_ranks(tmp_path, integrator):
    """compute pair/local (the contacts.dump of every run) reports the same N_s and |T_s| on 1
    and 2 ranks, also for contacts between particles owned by different ranks: single() uses
    the velocities the step's forces were computed with (explicit), the solved ones
    (overdamped) or, with young contacts, the balance solved for the dump, not a mix of
    updated owned and stale ghost velocities."""
    # (young contacts need newton off)
    script = setup_commands("off" if integrator == "overdamped_young" else "on")
    if integrator in OVERDAMPED:
        script = script.replace(
            "fix 1 all nve/sphere", f"fix 1 all sinter/overdamped {OVERDAMPED[integrator]}"
        )
    script += LOCAL.format(every=50) + "run 200\n"
    (ns1, ts1), (ns2, ts2) = forces_on_one_and_two_ranks(tmp_path, integrator, script)
    scale = np.abs(ns1).mean()
    # (adaptive steps: the rounding of 1 and 2 ranks moves the trajectories apart by ~2e-7 of
    # the forces in 200 steps; a stale ghost velocity would be an error of the force's size)
    rel = 1e-5 if integrator == "overdamped_young" else 1e-7
    assert np.abs(ns1 - ns2).max() <= rel * scale
    assert np.abs(ts1 - ts2).max() <= rel * max(ts1.max(), scale)


def forces_on_one_and_two_ranks(tmp_path, name: str, script: str):
    """(N_s, |T_s|) of the last frame of contacts.dump from ``script`` on 1 and on 2 ranks, in
    the contacts' order of the 1-rank run (the same contacts on both, more than 100)."""
    forces = {}
    for ranks in (1, 2):
        d = tmp_path / f"{name}{ranks}"
        d.mkdir()
        run_lmp(script, d, np_ranks=ranks)
        forces[ranks] = contact_forces(d)
    assert forces[1].keys() == forces[2].keys() and len(forces[1]) > 100
    return [tuple(np.array([f[k][c] for k in forces[1]]) for c in (0, 1)) for f in forces.values()]


def test_forces_after_a_run_same_on_two_ranks(tmp_path):
    """With young contacts, write_dump after a run whose last step wrote no dump reports the
    balance the fix solves after the run (the pair's forces recomputed with the last step's
    velocities, newton off): the same N_s on 1 and 2 ranks, also across the ranks' border."""
    script = setup_commands("off").replace(
        "fix 1 all nve/sphere", f"fix 1 all sinter/overdamped {OVERDAMPED['overdamped_young']}"
    )
    script += (
        "compute ids all property/local patom1 patom2\n"
        "compute pc all pair/local p1 p2 p3 p4 p5\n"
        "run 190\n"
        "write_dump all local contacts.dump c_ids[1] c_ids[2] c_pc[1] c_pc[2] "
        "modify format float %.17g\n"
    )
    (ns1, _), (ns2, _) = forces_on_one_and_two_ranks(tmp_path, "after", script)
    assert np.abs(ns1 - ns2).max() <= 1e-5 * np.abs(ns1).mean()
