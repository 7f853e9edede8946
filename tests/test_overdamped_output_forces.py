"""fix sinter/overdamped with young contacts: the forces that the dumps report (issue #11).

With young contacts (``young``, the implicit setting of ``run.od_events = "implicit"``) a step's
velocities balance each young neck's mean c_n over the step, not its c_n now, so the pair's law
at the step's start with those velocities leaves every young neck a force that nothing
balances.  On the steps with dump output, and after a run, the fix solves the balance of the
pair's own law at the positions of the frame, and ``compute pair/local`` (contacts.dump)
reports its N_s and dh/dt.  Checked against the least-squares balance of the law written out in
Python (``odlaw.viscous_system``; N_s does not depend on the mechanisms' undetermined part),
and the trajectory against the same run without dumps.
"""

from __future__ import annotations

import numpy as np
import pytest
from odlaw import contact_geometry, packing50, setup_script, state, viscous_system

from sinternet.lammps_env import new_lammps
from sinternet.physics import COPPER

FIX = (
    "fix od all sinter/overdamped tol 1e-10 maxiter 50000 adaptive 0.1 hfloor 3e-4 "
    "young 0.5 gaps implicit resume yes"
)
COMPUTES = (
    "compute ids all property/local patom1 patom2 cutoff radius\n"
    "compute pc all pair/local dist p1 p2 p3 p4 p5 cutoff radius\n"
)
EVERY, FRAMES = 4, 4


def run_frames(dump_path=None, seed: int = 58) -> list[dict]:
    """The 50-disc layer from timestep 1 s in runs of EVERY steps: per frame the state and
    compute pair/local (ids, N_s, dh/dt); with ``dump_path`` a dump of it every EVERY steps."""
    x, radii = packing50(seed)
    dump = f"dump c all local {EVERY} {dump_path} c_ids[1] c_ids[2] c_pc[2]\n" if dump_path else ""
    lmp = new_lammps()
    lmp.commands_string(
        setup_script(x, radii, FIX, newton="off", extra=COMPUTES + dump) + "timestep 1\n"
    )
    out = []
    for _ in range(FRAMES):
        lmp.command(f"run {EVERY} pre no post no")
        ids = np.array(lmp.numpy.extract_compute("ids", 2, 2), dtype=int)
        loc = np.array(lmp.numpy.extract_compute("pc", 2, 2))
        out.append({"state": state(lmp), "ids": ids, "N_s": loc[:, 1], "hdot": loc[:, 5]})
    lmp.close()
    return out


def balanced_contacts(s: dict) -> dict:
    """N_s and dh/dt per contact (keyed by 1-based id pairs) at the velocities that balance the
    law at the positions of ``s`` (least squares: the mechanisms' part leaves N_s unchanged)."""
    x, radii = s["x"], s["radius"]
    C, b, g = viscous_system(x, radii, COPPER, 0.01)
    V = np.linalg.lstsq(C.toarray(), b, rcond=1e-13)[0].reshape(-1, 3)
    assert np.abs(C @ V.ravel() - b).max() < 1e-9 * np.abs(b).max(), "no balance at this state"
    return contact_values(g, V[:, :2])


def contact_values(g: dict, v: np.ndarray) -> dict:
    """{(id1, id2): (N_s, dh/dt)} of the law at the disc velocities v (dh/dt does not depend on
    the spins)."""
    i, j, n = g["i"], g["j"], g["n"]
    hdot = -np.sum((v[i] - v[j]) * n, axis=1)
    ns = g["cn"] * hdot - g["fs"]
    return {(int(a) + 1, int(c) + 1): (ns[k], hdot[k]) for k, (a, c) in enumerate(zip(i, j))}


@pytest.fixture(scope="module")
def frames_with_dump(tmp_path_factory):
    return run_frames(tmp_path_factory.mktemp("forces") / "contacts.dump")


@pytest.fixture(scope="module")
def frames_without_dump():
    return run_frames(None)


def check_balance(frames: list[dict]) -> float:
    """Every frame's compute pair/local is the balance at its positions to 1e-4 of F_s (N_s)
    and of the largest rate (dh/dt); returns the largest distance of the law at the step's own
    velocities from that balance, over F_s."""
    fs = 9.0 / 8.0 * np.pi * 40e-6 * COPPER.gamma
    worst_step = 0.0
    for fr in frames:
        s = fr["state"]
        ref = balanced_contacts(s)
        keys = [tuple(sorted(p)) for p in fr["ids"]]
        assert sorted(keys) == sorted(ref), "compute pair/local has other contacts"
        ns_ref = np.array([ref[k][0] for k in keys])
        hdot_ref = np.array([ref[k][1] for k in keys])
        assert np.abs(fr["N_s"] - ns_ref).max() <= 1e-4 * fs
        assert np.abs(fr["hdot"] - hdot_ref).max() <= 1e-4 * np.abs(hdot_ref).max()
        g = contact_geometry(s["x"], s["radius"], COPPER, 0.01)
        step = contact_values(g, s["v"])
        ns_step = np.array([step[k][0] for k in keys])
        worst_step = max(worst_step, np.abs(ns_step - ns_ref).max() / fs)
    return worst_step


def test_dumped_forces_are_the_balance_at_the_frame(frames_with_dump):
    """On every dump step compute pair/local gives the balance of the law at the frame's
    positions, to 1e-4 of the sintering force F_s (measured: 5e-7 to 1.1e-5; the N_s are 7-12 %
    of F_s on average), while the step's own velocities (the young necks' mean c_n over the
    step) give N_s 8-16 % of F_s off it."""
    assert check_balance(frames_with_dump) > 0.05


def test_after_a_run_the_forces_are_the_balance_too(frames_without_dump):
    """Without dumps, compute pair/local read after each run (write_dump, Python) is the
    balance at the last positions as well (the fix solves it after the run)."""
    assert check_balance(frames_without_dump) > 0.05


def test_the_balance_for_output_leaves_the_steps_as_they_were(
    frames_with_dump, frames_without_dump
):
    """The output solves (on the dump steps, or after each run) leave the steps bit for bit as
    they are."""
    for a, b in zip(frames_with_dump, frames_without_dump):
        assert np.array_equal(a["state"]["x"], b["state"]["x"])
        assert np.array_equal(a["state"]["v"], b["state"]["v"])
