"""fix sinter/overdamped with atoms outside its group (walls, anchored discs) and with external
forces (fix addforce), which the solve balances together with the sintering forces.

Independent answers: the direct solve of the viscous system of Eq. (1) (numpy, ``odtools``) on
the group's velocity components, with the walls' velocities given; Newton's third law (the wall
carries the external load); the closed-form rate of a pair pulled apart, hdot = (F_s - F) / c_n.
"""

from __future__ import annotations

import numpy as np
import pytest
from odtools import (
    atoms,
    box,
    cluster_momenta,
    contacts,
    dofs,
    fix_line,
    geometry,
    header,
    lammps_state,
    law_forces,
    mass_diagonal,
    min_mass_solution,
    pair,
    viscous_system,
)

from sinternet.lammps_env import new_lammps
from sinternet.physics import COPPER, normal_viscosity, sintering_force

R = 40e-6
MASS = 4.5e-11  # ~ a copper disc of 40 um, 1 um thick: only the metric of the solve
NWALL = 6


def on_two(c0, c1, d0, d1):
    """The point above the line c0 -> c1 (in the plane) at distances d0, d1 from them."""
    ex = (c1 - c0) / np.linalg.norm(c1 - c0)
    dd = np.linalg.norm(c1 - c0)
    x = (d0**2 - d1**2 + dd**2) / (2 * dd)
    ey = np.array([-ex[1], ex[0], 0.0])
    return c0 + x * ex + np.sqrt(d0**2 - x**2) * ey


def wall_and_heap():
    """A row of 6 wall discs (ids 1-6, in contact with each other), on it two discs in notches
    (7, 8, touching each other), one on those two (9) and one hanging on that one (10, a
    mechanism: it can roll on 9); far away a free pair (11, 12).  Unequal overlaps."""
    radii = R * np.array([1.0] * NWALL + [0.95, 1.05, 1.0, 0.9, 1.0, 1.1])
    hr = lambda i, j, f: f * 2 * radii[i] * radii[j] / (radii[i] + radii[j])
    dist = lambda i, j, f: radii[i] + radii[j] - hr(i, j, f)
    x = np.zeros((len(radii), 3))
    for k in range(1, NWALL):
        x[k] = x[k - 1] + [dist(k - 1, k, 1e-3 * (1 + 0.3 * k)), 0.0, 0.0]
    x[6] = on_two(x[1], x[2], dist(1, 6, 2e-3), dist(2, 6, 1.2e-3))
    # 7 sits on wall disc 3 and touches 6
    x[7] = on_two(x[6], x[3], dist(6, 7, 1.5e-3), dist(3, 7, 2.5e-3))
    x[8] = on_two(x[6], x[7], dist(6, 8, 1e-3), dist(7, 8, 2e-3))
    up = x[8] - 0.5 * (x[6] + x[7])
    up /= np.linalg.norm(up)
    hang = 0.8 * up + np.array([0.6, 0.0, 0.0])
    x[9] = x[8] + dist(8, 9, 1.7e-3) * hang / np.linalg.norm(hang)
    x[10] = np.array([-8 * R, 8 * R, 0.0])
    x[11] = x[10] + [dist(10, 11, 1.3e-3) * 0.6, dist(10, 11, 1.3e-3) * 0.8, 0.0]
    return x, radii


def heap_lammps(x, radii, before="", extra="", adaptive=0.05):
    """The wall and heap; ``before``: commands (force fixes) defined before the fix, whose
    setup then sees their forces; ``extra``: after it."""
    lmp = new_lammps()
    lmp.commands_string(
        header(2)
        + box((-20 * R, -20 * R, -R), (20 * R, 20 * R, R))
        + atoms(x, radii, np.full(len(radii), MASS))
        + pair(amin=0.01, skin=0.05 * R)
        + f"group wall id 1:{NWALL}\ngroup mobile subtract all wall\n"
        + before
        + fix_line(1e-13, adaptive, group="mobile")
        + "\nfix e2d all enforce2d\n"
        + extra
        + "timestep 1e-2\nthermo 0\n"
    )
    return lmp


def reference(s, radii, known=None, fext=None):
    """The direct solve on the mobile discs' (v_x, v_y, w_z), wall velocities ``known``."""
    C, b, g = viscous_system(s["x"], radii, COPPER, 0.01)
    if fext is not None:
        b = b + fext.ravel()
    active = dofs(2, len(radii))
    kn = {6 * k + d: 0.0 for k in range(NWALL) for d in (0, 1, 5)}
    if known is not None:
        for k in range(NWALL):
            for d in range(3):
                kn[6 * k + d] = known[k][d]
    V = min_mass_solution(C, b, mass_diagonal(s["mass"], radii), active, kn)
    return V.reshape(-1, 6), g


def rel_diff(ours, ref):
    scale = np.r_[np.ones(3), np.full(3, R)]
    return np.linalg.norm((ours - ref) * scale) / np.linalg.norm(ref * scale)


def test_static_wall_anchors_the_heap():
    """Wall discs outside the group stay at rest where they are; the heap on them is solved
    as the direct solve with the wall at rest says (no projection of an anchored cluster:
    its momentum is not zero), the free pair is projected; after steps the wall has not moved
    and the contacts balance on every mobile disc."""
    x, radii = wall_and_heap()
    assert len(contacts(x, radii)) == (NWALL - 1) + 8 + 1
    lmp = heap_lammps(x, radii)
    lmp.command("run 0 post no")
    s = lammps_state(lmp)
    assert lmp.numpy.extract_fix("od", 0, 1, 5) == 1  # only the pair is free
    ref, _ = reference(s, radii)
    ours = np.column_stack([s["v"], s["w"]])
    assert rel_diff(ours, ref) <= 1e-8
    # the heap sinks onto the wall: not a free cluster's zero momentum
    p, _ = cluster_momenta(s["x"], s["v"], s["w"], s["mass"], radii, np.arange(6, 10))
    assert p[1] < -0.1 * MASS * np.abs(s["v"][6:10]).max()
    p, L = cluster_momenta(s["x"], s["v"], s["w"], s["mass"], radii, np.array([10, 11]))
    assert np.abs(p).max() <= 1e-9 * MASS * np.abs(s["v"][10:]).max()
    for _ in range(10):
        lmp.command("run 1 pre no post no")
    s = lammps_state(lmp)
    lmp.close()
    assert np.array_equal(s["x"][:NWALL], x[:NWALL]) and np.all(s["v"][:NWALL] == 0.0)
    f, t = law_forces(s["x"], radii, s["v"], s["w"], COPPER, 0.01)
    fs = sintering_force(R)
    assert np.abs(f[NWALL:, :2]).max() <= 1e-8 * fs
    assert np.abs(t[NWALL:, 2] / radii[NWALL:]).max() <= 1e-8 * fs
    g0 = geometry(x, radii, COPPER, 0.01)
    h1 = geometry(s["x"], radii, COPPER, 0.01)["h"]
    walls = g0["j"] < NWALL
    assert walls.sum() == NWALL - 1
    assert np.all(h1[~walls] > g0["h"][~walls])  # the heap's necks grew
    assert np.array_equal(h1[walls], g0["h"][walls])  # the wall's did not


def rates(V, g):
    """Normal rate and slip at the neck of every contact (2D): unique where V is not."""
    vr = V[g["i"], :3] - V[g["j"], :3]
    normal = np.sum(vr * g["n"], axis=1)
    slip = (
        vr[:, 0] * -g["n"][:, 1]
        + vr[:, 1] * g["n"][:, 0]
        - g["li"] * V[g["i"], 5]
        - g["lj"] * V[g["j"], 5]
    )
    return np.concatenate([normal, slip])


LOAD = 0.3


def test_external_load_on_anchored_heap_is_balanced():
    """fix addforce pushes the three heap discs resting on the wall and on each other down
    with 0.3 F_s each (defined before the fix, so that the setup solve sees it): the solve
    balances the load with the sintering forces (direct solve with the load on the right-hand
    side), and the wall discs carry it: the contact forces on them (Eq. 1 at the solved
    velocities) sum to the total load.  (A load on the hanging disc would have no balance:
    it rolls freely; test_load_on_a_mechanism_is_an_error.)"""
    x, radii = wall_and_heap()
    load = LOAD * sintering_force(R)
    push = f"group heap id 7:9\nfix push heap addforce 0.0 {-load!r} 0.0\n"
    lmp = heap_lammps(x, radii, before=push)
    lmp.command("run 0 post no")
    s = lammps_state(lmp)
    lmp.close()
    fext = np.zeros((len(radii), 6))
    fext[6:9, 1] = -load
    ref, _ = reference(s, radii, fext=fext)
    ours = np.column_stack([s["v"], s["w"]])
    assert rel_diff(ours, ref) <= 1e-8
    unloaded, _ = reference(s, radii)
    assert rel_diff(unloaded, ref) > 0.05  # the load matters
    f, _ = law_forces(s["x"], radii, s["v"], s["w"], COPPER, 0.01)
    on_wall = f[:NWALL, :2].sum(0)
    np.testing.assert_allclose(on_wall, [0.0, -3 * load], rtol=0, atol=1e-8 * load)


def test_external_load_defined_after_the_fix_is_balanced_in_steps():
    """The same load from a fix defined after sinter/overdamped: every step's solve (at the
    end of the step, after all forces) balances it: the contact rates after a step are those
    of the direct solve with the load."""
    x, radii = wall_and_heap()
    load = LOAD * sintering_force(R)
    push = f"group heap id 7:9\nfix push heap addforce 0.0 {-load!r} 0.0\n"
    lmp = heap_lammps(x, radii, extra=push)
    lmp.command("run 0 post no")
    lmp.command("run 2 pre no post no")
    s = lammps_state(lmp)
    lmp.close()
    fext = np.zeros((len(radii), 6))
    fext[6:9, 1] = -load
    ref, g = reference(s, radii, fext=fext)
    r_ours, r_ref = rates(np.column_stack([s["v"], s["w"]]), g), rates(ref, g)
    assert np.abs(r_ours - r_ref).max() <= 1e-8 * np.abs(r_ref).max()


def test_moving_wall_drives_the_heap():
    """Two wall discs lifted by fix move (velocity given, not solved) into the heap: after
    steps the mobile discs' contact rates are those of the direct solve with those wall
    velocities (the rates are unique where the hanging disc's rolling is not), and the lifted
    discs moved by v t, the others not at all."""
    x, radii = wall_and_heap()
    vw = 0.5 * sintering_force(R) / normal_viscosity(2e-3 * R, R)  # the heap's own speed
    extra = f"group lift id 3:4\nfix mv lift move linear 0.0 {vw!r} 0.0\n"
    lmp = heap_lammps(x, radii, extra=extra, adaptive=0.0)  # (fix move needs a fixed step)
    lmp.command("run 0 post no")
    lmp.command("run 3 pre no post no")
    s = lammps_state(lmp)
    t = lmp.get_thermo("time")
    lmp.close()
    lifted = np.array([2, 3])
    np.testing.assert_allclose(s["x"][lifted, 1], x[lifted, 1] + vw * t, rtol=0, atol=1e-12 * R)
    rest = np.setdiff1d(np.arange(NWALL), lifted)
    assert np.array_equal(s["x"][rest], x[rest])
    known = [(0.0, vw if k in lifted else 0.0, 0.0) for k in range(NWALL)]
    ref, g = reference(s, radii, known=known)
    r_ours, r_ref = rates(np.column_stack([s["v"], s["w"]]), g), rates(ref, g)
    assert np.abs(r_ours - r_ref).max() <= 1e-8 * np.abs(r_ref).max()
    still, _ = reference(s, radii)
    assert np.abs(rates(still, g) - r_ref).max() > 0.1 * np.abs(r_ref).max()  # the wall matters


def test_pair_pulled_apart_by_external_forces():
    """Two free discs pulled apart by opposite external forces F = 0.4 F_s along their axis:
    the balance N_s = -F gives the closing rate hdot = (F_s - F) / c_n exactly."""
    x = np.array([[0.5 * (2 * R - 2e-3 * R), 0.0, 0.0], [-0.5 * (2 * R - 2e-3 * R), 0.0, 0.0]])
    radii = np.full(2, R)
    F = 0.4 * sintering_force(R)
    lmp = new_lammps()
    lmp.commands_string(
        header(2)
        + box((-5 * R, -5 * R, -R), (5 * R, 5 * R, R))
        + atoms(x, radii, np.full(2, MASS))
        + pair(amin=0.01, skin=0.05 * R)
        + f"group one id 1\ngroup two id 2\nfix p1 one addforce {F!r} 0.0 0.0\n"
        + f"fix p2 two addforce {-F!r} 0.0 0.0\n"
        + fix_line(1e-13, 0.0)
        + "\nfix e2d all enforce2d\nthermo 0\n"
    )
    lmp.command("run 0")
    s = lammps_state(lmp)
    lmp.close()
    hdot = -(s["v"][0, 0] - s["v"][1, 0])
    expected = (sintering_force(R) - F) / normal_viscosity(2e-3 * R, R)
    assert hdot == pytest.approx(expected, rel=1e-9)
    assert s["v"][0, 0] == pytest.approx(-s["v"][1, 0], rel=1e-12)  # zero momentum


def test_load_on_a_mechanism_is_an_error():
    """A load on the disc hanging on the heap by one neck: it would roll without resistance,
    there is no balance, and the run stops with a clear error."""
    x, radii = wall_and_heap()
    lmp = heap_lammps(x, radii, extra="group hang id 10\nfix push hang addforce 0.0 -1e-7 0.0\n")
    lmp.command("run 0 post no")
    with pytest.raises(Exception, match="breakdown|stalled") as err:
        lmp.command("run 1 pre no post no")
    lmp.close()
    # the cause named: forces outside the range of C, not the iteration limit
    assert "mechanism" in str(err.value) and "raise maxiter" not in str(err.value)


def test_tiny_net_force_is_removed_as_rounding_with_a_warning(tmp_path):
    """At tol 1e-10 a net force of 1e-9 sintering forces on the free pair (the size of the
    rounding that large cancelling viscous terms leave on a wide layer) is below what a solve
    can balance: the fix removes it with the net torque (mass-weighted) and warns once,
    naming the rounding and the anchor that a real external force needs; f_od[13] reports
    its size, and the velocities are those of the run without it (to 1e-8 of the free pair's
    speed)."""
    x, radii = wall_and_heap()
    tiny = 1e-9 * sintering_force(R)
    log = tmp_path / "log.tiny"

    def final_state(extra: str):
        lmp = heap_lammps(x, radii, extra=extra + "fix_modify od tol 1e-10\n")
        lmp.command(f"log {log} append")
        lmp.command("run 0 post no")
        lmp.command("run 2 pre no post no")
        out = lammps_state(lmp), float(lmp.numpy.extract_fix("od", 0, 1, 12))
        lmp.close()
        return out

    pushed, removed = final_state(f"group lone id 11\nfix push lone addforce {tiny!r} 0 0\n")
    plain, none_removed = final_state("")
    text = log.read_text()
    assert text.count("removed a net force of") == 1, text[-2000:]
    assert "rounding" in text and "anchor" in text
    assert 0.5e-9 < removed < 2e-9 and none_removed == 0.0, (removed, none_removed)
    pair = slice(10, 12)
    speed = np.abs(plain["v"][pair]).max()
    assert speed > 0.0
    assert np.abs(pushed["v"][pair] - plain["v"][pair]).max() <= 1e-8 * speed


def test_net_force_on_free_cluster_is_an_error():
    """A net external force on a free cluster has no balanced solution: the run stops with a
    clear error, not a silent drift."""
    x, radii = wall_and_heap()
    lmp = heap_lammps(x, radii, extra="group lone id 11\nfix push lone addforce 1e-6 0.0 0.0\n")
    lmp.command("run 0 post no")
    # the fix names the cause before it tries to solve (a force this large is no rounding)
    with pytest.raises(Exception, match="a net force of .* acts on the free cluster") as err:
        lmp.command("run 1 pre no post no")
    lmp.close()
    assert "rounding" not in str(err.value)
