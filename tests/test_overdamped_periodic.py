"""fix sinter/overdamped in a periodic box (single rank: the periodic images are ghosts, so
these tests exercise the fix's ghost communication without MPI).

A layer periodic along x, free along y: a row of discs of radius R in contact with each other
(row A), and under it a row of smaller discs (row B, radius 0.9 R, apart from each other), each
resting on two discs of A.  All discs of a row are equivalent, and each is on a mirror line of
the layer, so: equal velocities along a row, no spin, no motion along x, equal neck growth, and
zero net momentum.  The closing rate of the A-B necks follows from the y balance of one disc
(two mirror contacts, normal and tangential terms):

    u = v_B - v_A = F_s n_y / (c_n n_y^2 + c_t n_x^2),   m_A v_A + m_B v_B = 0.

A jittered layer checks the same through the images: shifted by a fraction of the period it
must sinter identically.
"""

from __future__ import annotations

import numpy as np
import pytest
from odtools import atoms, box, fix_line, geometry, header, lammps_state, pair

from sinternet.lammps_env import new_lammps
from sinternet.physics import COPPER, normal_viscosity, sintering_force, tangential_viscosity

R = 40e-6
RB = 0.9 * R
MASS = 4.5e-11
NCOL = 6
D = 2 * R - 1e-3 * R  # spacing along the row (A-A overlap 1e-3 R)
H0 = 2e-3 * 2 * R * RB / (R + RB)  # A-B overlap 2e-3 R_p
LX = NCOL * D


def layer(jitter: float = 0.0, shift: float = 0.0, seed: int = 4):
    dy = np.sqrt((R + RB - H0) ** 2 - (0.5 * D) ** 2)
    xa = np.column_stack([np.arange(NCOL) * D, np.zeros(NCOL), np.zeros(NCOL)])
    xb = np.column_stack([(np.arange(NCOL) + 0.5) * D, np.full(NCOL, -dy), np.zeros(NCOL)])
    x = np.vstack([xa, xb])
    radii = np.r_[np.full(NCOL, R), np.full(NCOL, RB)]
    masses = MASS * (radii / R) ** 2
    if jitter:
        x[:, :2] += np.random.default_rng(seed).uniform(-jitter, jitter, size=(2 * NCOL, 2))
    x[:, 0] = np.mod(x[:, 0] + shift, LX)
    return x, radii, masses


def layer_lammps(x, radii, masses, fix, newton: str = "on", log: str = "none"):
    """The periodic layer with ``fix`` (before the first run); ``log``: LAMMPS's log file."""
    lmp = new_lammps(["-screen", "none", "-log", log, "-nocite"])
    lmp.commands_string(
        header(2, boundary="p f p", newton=newton)
        + box((0.0, -6 * R, -R), (LX, 4 * R, R))
        + atoms(x, radii, masses)
        + pair(amin=0.01, skin=0.05 * R)
        + fix
        + "\nfix e2d all enforce2d\ntimestep 1e-2\nthermo 0\n"
    )
    return lmp


PRECONDS = ["precond globalmass", "precond factor"]


@pytest.mark.parametrize("precond", PRECONDS)
def test_symmetric_layer_rate_and_symmetry(precond):
    """The setup solve: the closed-form closing rate, equal velocities along each row, no
    spin and no x motion, zero momentum; also with the factor, whose matrix holds the
    contacts through the images by atom ID."""
    x, radii, masses = layer()
    lmp = layer_lammps(x, radii, masses, fix_line(1e-13, 0.0, precond))
    lmp.command("run 0")
    s = lammps_state(lmp)
    assert lmp.numpy.extract_fix("od", 0, 1, 3) == 3 * NCOL  # contacts, across the images
    assert lmp.numpy.extract_fix("od", 0, 1, 5) == 1  # one cluster through the images
    lmp.close()
    g = geometry(x, radii, COPPER, 0.01, np.array([[0, NCOL]]))  # one A-B contact
    n = g["n"][0]
    h = g["h"][0]
    rp = g["rp"][0]
    u = (
        sintering_force(rp)
        * abs(n[1])
        / (normal_viscosity(h, rp) * n[1] ** 2 + tangential_viscosity(h, rp) * n[0] ** 2)
    )
    va, vb = s["v"][:NCOL, 1], s["v"][NCOL:, 1]
    scale = abs(u)
    assert np.abs(va - va.mean()).max() <= 1e-10 * scale
    assert np.abs(vb - vb.mean()).max() <= 1e-10 * scale
    # the B row rises towards A (A at y = 0, B below): v_B - v_A = +u
    assert abs((vb.mean() - va.mean()) / u - 1.0) <= 1e-9
    assert abs(masses[0] * va.mean() + masses[-1] * vb.mean()) <= 1e-10 * masses[0] * scale
    assert np.abs(s["v"][:, 0]).max() <= 1e-10 * scale
    assert np.abs(s["w"][:, 2]).max() * R <= 1e-10 * scale


def test_symmetric_layer_sinters_uniformly():
    """Adaptive steps: every A-B neck grows alike, the A-A necks keep their overlap (the row
    cannot shorten in its period), the rows stay rows, the momentum stays zero."""
    x, radii, masses = layer()
    lmp = layer_lammps(x, radii, masses, fix_line(1e-12, 0.05))
    lmp.command("run 0 post no")
    for _ in range(12):
        lmp.command("run 2 pre no post no")
    s = lammps_state(lmp)
    t = lmp.get_thermo("time")
    lmp.close()
    assert t > 10.0
    # A-B overlaps from the positions, with the minimum image along x
    ab = []
    for a in range(NCOL):
        for b in range(NCOL, 2 * NCOL):
            d = s["x"][a, :2] - s["x"][b, :2]
            d[0] -= LX * np.round(d[0] / LX)
            h = R + RB - np.hypot(*d)
            if h > 0:
                ab.append(h)
    ab = np.array(ab)
    assert len(ab) == 2 * NCOL
    assert ab.min() > 1.5 * H0  # the necks grew
    assert ab.max() - ab.min() <= 1e-9 * ab.mean()
    ya, yb = s["x"][:NCOL, 1], s["x"][NCOL:, 1]
    assert np.ptp(ya) <= 1e-12 * R and np.ptp(yb) <= 1e-12 * R
    gaps = np.diff(np.sort(s["x"][:NCOL, 0]))
    assert np.abs(gaps - D).max() <= 1e-12 * R
    p = masses @ s["v"][:, 1]
    assert abs(p) <= 1e-10 * MASS * np.abs(s["v"][:, 1]).max()


def _displacement(x_now: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """In-plane displacements from x0 to x_now, the minimum image along the periodic x."""
    d = x_now[:, :2] - x0[:, :2]
    d[:, 0] -= LX * np.round(d[:, 0] / LX)
    return d


def jittered_run(shift: float, precond: str) -> dict:
    """The jittered layer shifted by ``shift`` along x, 10 x 2 adaptive steps: the
    displacements (minimum image), velocities, spins, time, masses, factorisations
    (f_od[12]), cumulative CG iterations (f_od[5]) and steps."""
    x, radii, masses = layer(jitter=2e-4 * R, shift=shift)
    lmp = layer_lammps(x, radii, masses, fix_line(1e-12, 0.05, precond))
    lmp.command("run 0 post no")
    for _ in range(10):
        lmp.command("run 2 pre no post no")
    s = lammps_state(lmp)
    d = _displacement(s["x"], x)
    out = {
        "d": d,
        "v": s["v"][:, :2],
        "w": s["w"][:, 2],
        "time": lmp.get_thermo("time"),
        "masses": masses,
        "factors": int(lmp.numpy.extract_fix("od", 0, 1, 11)),
        "iters": int(lmp.numpy.extract_fix("od", 0, 1, 4)),
        "steps": lmp.get_thermo("step"),
    }
    lmp.close()
    return out


@pytest.mark.parametrize("precond", PRECONDS)
def test_jittered_layer_is_shift_invariant(precond):
    """An irregular periodic layer and the same layer shifted by 0.37 of its period (other
    discs straddle the boundary, other contacts go through images): the same motion, with
    either preconditioner."""
    a, b = jittered_run(0.0, precond), jittered_run(0.37 * LX, precond)
    assert abs(b["time"] / a["time"] - 1.0) <= 1e-9
    assert np.abs(a["d"]).max() > 1e-4 * R  # it moved
    for key in ("d", "v", "w"):
        assert np.abs(b[key] - a[key]).max() <= 1e-8 * np.abs(a[key]).max(), key
    assert np.abs(a["masses"] @ a["v"]).max() <= 1e-9 * MASS * np.abs(a["v"]).max()


def test_factor_through_the_images_matches_globalmass():
    """The jittered layer with contacts through the periodic images (ghosts of the same rank):
    the factor (its matrix keyed by atom ID, image contacts on their owners' rows) follows the
    default preconditioner's motion to the solver tolerance, factorising at least once per
    step, and its solves take one or two iterations (an exact inverse; a block lost at the
    images would cost more)."""
    ref, ours = (jittered_run(0.37 * LX, precond) for precond in PRECONDS)
    assert ref["factors"] == 0 and ours["factors"] >= ours["steps"] == ref["steps"] == 20
    assert ours["iters"] <= 3 * ours["factors"]
    assert np.abs(ref["d"]).max() > 1e-4 * R
    assert np.abs(ours["d"] - ref["d"]).max() <= 1e-8 * np.abs(ref["d"]).max()


def _chain_log(tmp_path, x, radii, name: str) -> str:
    """A periodic layer run for 60 adaptive steps (the default preconditioner, tol 1e-10,
    gaps land); its log."""
    log = tmp_path / f"{name}.log"
    lmp = layer_lammps(x, radii, MASS * (radii / R) ** 2, fix_line(1e-10, 0.1), log=str(log))
    lmp.command("run 60")
    lmp.close()
    return log.read_text()


def test_a_bent_bridge_that_the_step_throws_from_side_to_side_is_reported(tmp_path):
    """Row A alone (a periodic chain of touching discs, a bridge held at both ends) with disc 2
    moved by 1e-3 R across it.  Its necks are in tension (the period keeps them from
    growing) and rolling at a neck costs nothing, so the bend straightens, at a speed that
    diverges as it goes to zero (y dy/dt = -K: straight within ~2e-4 s).  The first balance
    says so: disc 2 moves back towards the row, its neighbours towards it, and rolling without
    sliding keeps the row's mean and its alternating sum, sum_i (-1)^i y_i (the zigzag that
    rolling cannot undo).  The step throws the disc across instead (measured: to -2.4e-2 R in
    the first step, then between about +-2e-2 R); not resolved yet, the run says so.  Row A
    on row B (each B disc on two A discs: no bridge), jittered, does not warn."""
    x = np.column_stack([np.arange(NCOL) * D, np.zeros(NCOL), np.zeros(NCOL)])
    x[2, 1] = 1e-3 * R
    lmp = layer_lammps(x, np.full(NCOL, R), np.full(NCOL, MASS), fix_line(1e-10, 0.1))
    lmp.command("run 0 post no")
    vy = lammps_state(lmp)["v"][:, 1]
    lmp.close()
    assert vy[2] < 0 and vy[1] > 0 and vy[3] > 0, vy
    assert abs(vy.sum()) < 1e-6 * abs(vy[2])
    assert abs(np.sum(vy * (-1.0) ** np.arange(NCOL))) < 1e-3 * abs(vy[2]), vy
    text = _chain_log(tmp_path, x, np.full(NCOL, R), "chain")
    warned = [ln for ln in text.splitlines() if "went back and forth" in ln]
    assert len(warned) == 1, warned
    assert "a bent bridge straightens" in warned[0], warned
    xr, radii, _ = layer(jitter=2e-4 * R, shift=0.37 * LX)
    assert "went back and forth" not in _chain_log(tmp_path, xr, radii, "rows")


def _hinge_step(shift: float, precond: str) -> dict:
    """Row A with one more disc E above the valley between A_5 and A_0, on A_5 (overlap
    4e-3 R) and 1e-3 R from A_0, the layer shifted by ``shift`` along x (at 0 that gap is
    through the periodic images); one adaptive step with young contacts and gaps implicit
    (newton off), in which the gap closes: the displacements, f_od[19], f_od[12], f_od[5]."""
    xa = np.column_stack([np.arange(NCOL) * D, np.zeros(NCOL), np.zeros(NCOL)])
    r1, r2 = 2 * R - 4e-3 * R, 2 * R + 1e-3 * R
    xe = (r1**2 - r2**2 + D**2) / (2 * D)
    x = np.vstack([xa, [[5 * D + xe, np.sqrt(r1**2 - xe**2), 0.0]]])
    x[:, 0] = np.mod(x[:, 0] + shift, LX)
    radii = np.full(NCOL + 1, R)
    keys = f"young 0.5 gaps implicit resume yes {precond}"
    fix = fix_line(1e-8, 0.1, keys)
    lmp = layer_lammps(x, radii, MASS * np.ones(NCOL + 1), fix, newton="off")
    lmp.command("run 1")
    s = lammps_state(lmp)
    d = _displacement(s["x"], x)
    out = {
        "d": d,
        "updated": lmp.numpy.extract_fix("od", 0, 1, 18),
        "factors": lmp.numpy.extract_fix("od", 0, 1, 11),
        "iterations": lmp.numpy.extract_fix("od", 0, 1, 4),
    }
    lmp.close()
    return out


def test_factor_update_serves_a_gap_closing_through_the_images():
    """A gap that closes within a step through the periodic images (the disc E of _hinge_step):
    the factor's Woodbury update maps the image to its owner and serves the round (f_od[19])
    with as many CG iterations as for the same layer shifted, the gap inside the box (26: a
    column lost at the image would cost more), and the step ends where the default
    preconditioner's does and where the shifted layer's does, to 1e-6 of the displacement
    (measured 1.9e-7 and 1.6e-7)."""
    ours = _hinge_step(0.0, "precond factor")
    ref = _hinge_step(0.0, "precond globalmass")
    shifted = _hinge_step(0.37 * LX, "precond factor")
    assert ours["updated"] >= 1 and ref["updated"] == 0 and ours["factors"] >= 1, ours
    assert ours["updated"] == shifted["updated"], (ours, shifted)
    assert ours["iterations"] == shifted["iterations"], (ours, shifted)
    scale = np.abs(ref["d"]).max()
    assert scale > 1e-5 * R
    assert np.abs(ours["d"] - ref["d"]).max() <= 1e-6 * scale
    assert np.abs(ours["d"] - shifted["d"]).max() <= 1e-6 * scale
