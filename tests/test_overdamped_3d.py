"""fix sinter/overdamped on spheres (dimension 3).

Independent answers: the two-sphere closed form h^3 = h0^3 + 27 gamma Delta_b t / (4 R_p) (the
balance N_s = c_n hdot - F_s = 0 of one contact, the same for spheres as for discs), its
regularised start (below a = amin R_p the normal coefficient is constant, so h grows linearly),
and a dense solve of the viscous system of Eq. (1) assembled in numpy (``odtools``) for a small
3D cluster with mechanisms, a new neck, a second cluster and an isolated sphere.
"""

from __future__ import annotations

import numpy as np
from odtools import (
    INERTIA,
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
from sinternet.physics import COPPER, delta_b, two_particle_overlap

DENSITY = 8960.0
R = 40e-6


def sphere_mass(r):
    return DENSITY * 4.0 / 3.0 * np.pi * np.asarray(r) ** 3


def two_spheres(ri: float, rj: float, h0: float, axis=(1.0, 2.0, 2.0)):
    """Centres of two spheres with overlap h0 along an oblique axis (no symmetry of the box)."""
    n = np.array(axis) / np.linalg.norm(axis)
    d = ri + rj - h0
    return np.array([-0.5 * d * n, 0.5 * d * n])


def two_sphere_lammps(ri, rj, h0, amin, fix, half=1e-3):
    x = two_spheres(ri, rj, h0)
    radii = np.array([ri, rj])
    lmp = new_lammps()
    lmp.commands_string(
        header(3)
        + box((-half,) * 3, (half,) * 3)
        + atoms(x, radii, sphere_mass(radii))
        + pair(amin=amin, skin=0.05 * rj)
        + fix
        + "\ntimestep 1e-3\nthermo 0\n"
        + f"variable h equal {ri + rj!r}-sqrt((x[2]-x[1])^2+(y[2]-y[1])^2+(z[2]-z[1])^2)\n"
    )
    return lmp


def follow(lmp, tend, chunk=2):
    out = []
    while True:
        lmp.command(f"run {chunk} pre no post no")
        out.append((lmp.get_thermo("time"), lmp.extract_variable("h")))
        if out[-1][0] > tend:
            return np.array(out)


def test_two_spheres_closed_form():
    """Unequal spheres on an oblique axis: h follows the closed form with R_p = 2 R_i R_j /
    (R_i + R_j) to 0.1 % from 1 s to 1e5 s (AB2, adaptive 0.01; explicit Euler's error at that
    setting is ~ adaptive / 3 = 3e-3); the pair approaches along its axis, without spin, with
    zero momentum."""
    ri, rj = 127e-6, 100e-6
    rp = 2 * ri * rj / (ri + rj)
    h0 = 1e-3 * rp
    lmp = two_sphere_lammps(ri, rj, h0, 0.01, fix_line(1e-12, 0.01, "order 2"))
    lmp.command("run 0 post no")
    t, h = follow(lmp, 1e5).T
    s = lammps_state(lmp)
    lmp.close()
    window = (t >= 1.0) & (t <= 1.01e5)
    assert t[window].min() < 10.0 and t[window].max() > 1e4
    err = np.abs(h[window] / two_particle_overlap(t[window], h0, rp) - 1.0).max()
    assert err <= 1e-3, f"relative error {err:.2e} on h"
    n = (s["x"][1] - s["x"][0]) / np.linalg.norm(s["x"][1] - s["x"][0])
    assert np.allclose(n, np.array([1.0, 2.0, 2.0]) / 3.0, rtol=0, atol=1e-12)
    assert np.abs(s["w"]).max() * ri <= 1e-9 * np.abs(s["v"]).max()
    p = s["mass"] @ s["v"]
    assert np.abs(p).max() <= 1e-10 * s["mass"].max() * np.abs(s["v"]).max()


def test_two_spheres_regularised_start_is_linear():
    """A new neck (h0 = 1e-7 R_p) with amin 0.1: while a < amin R_p the normal coefficient is
    c_n = pi (amin R_p)^4 / (8 Delta_b) and the sintering force the exact F_s, so h grows at
    the constant rate F_s / c_n = 9 gamma Delta_b / (amin^4 R_p^3); afterwards at the Coble rate
    9 gamma Delta_b / (4 h^2 R_p), slower."""
    ri, rj = 50e-6, 40e-6
    rp = 2 * ri * rj / (ri + rj)
    amin, h0 = 0.1, 1e-7 * rp
    rate = 9 * COPPER.gamma * delta_b(COPPER) / (amin**4 * rp**3)
    hc = 0.5 * amin**2 * rp  # a = amin R_p
    lmp = two_sphere_lammps(ri, rj, h0, amin, fix_line(1e-12, 0.1, "order 2"))
    lmp.command("run 0 post no")
    t, h = follow(lmp, 3 * hc / rate, chunk=1).T
    lmp.close()
    early = h < 0.9 * hc
    assert early.sum() > 10 and h.max() > hc
    np.testing.assert_allclose(h[early], h0 + rate * t[early], rtol=1e-9)
    # past a = amin R_p, the Coble law takes over: slower than the linear start
    late = h > 1.2 * hc
    assert np.all(h[late] < h0 + rate * t[late])


# ---------------------------------------------------------------------------------------------
# a small 3D cluster against a direct solve
# ---------------------------------------------------------------------------------------------


def trilaterate(c, d, pick=1):
    """A point at distances d[0..2] from the centres c[0..2] (one of the two solutions)."""
    ex = (c[1] - c[0]) / np.linalg.norm(c[1] - c[0])
    i = ex @ (c[2] - c[0])
    ey = c[2] - c[0] - i * ex
    ey /= np.linalg.norm(ey)
    ez = np.cross(ex, ey)
    dd = np.linalg.norm(c[1] - c[0])
    j = ey @ (c[2] - c[0])
    x = (d[0] ** 2 - d[1] ** 2 + dd**2) / (2 * dd)
    y = (d[0] ** 2 - d[2] ** 2 + i**2 + j**2) / (2 * j) - i * x / j
    z = np.sqrt(d[0] ** 2 - x**2 - y**2)
    return c[0] + x * ex + y * ey + pick * z * ez


def circle_point(c0, c1, d0, d1, up):
    """A point at distances d0, d1 from c0, c1, on the side of ``up``."""
    ex = (c1 - c0) / np.linalg.norm(c1 - c0)
    dd = np.linalg.norm(c1 - c0)
    x = (d0**2 - d1**2 + dd**2) / (2 * dd)
    ey = up - (up @ ex) * ex
    ey /= np.linalg.norm(ey)
    return c0 + x * ex + np.sqrt(d0**2 - x**2) * ey


def cluster3d():
    """A tetrahedron of unequal spheres (rigid), a sphere hanging on one of them and a sphere
    on that one by a new neck below amin R_p (a chain of mechanisms), a separate pair and an
    isolated sphere.  Overlaps differ from neck to neck."""
    radii = R * np.array([1.0, 0.9, 1.1, 0.95, 1.05, 0.85, 1.0, 0.9, 1.0])
    h = lambda i, j, f: f * 2 * radii[i] * radii[j] / (radii[i] + radii[j])  # f R_p
    dist = lambda i, j, f: radii[i] + radii[j] - h(i, j, f)
    x = np.zeros((9, 3))
    x[1] = x[0] + dist(0, 1, 2e-3) * np.array([0.8, 0.6, 0.0])
    x[2] = circle_point(
        x[0], x[1], dist(0, 2, 1.5e-3), dist(1, 2, 3e-3), np.array([0.1, -0.2, 1.0])
    )
    x[3] = trilaterate(x[:3], [dist(0, 3, 2.5e-3), dist(1, 3, 1e-3), dist(2, 3, 2e-3)])
    centre = x[:4].mean(0)
    out = (x[3] - centre) / np.linalg.norm(x[3] - centre)
    x[4] = x[3] + dist(3, 4, 1.8e-3) * out
    side = np.cross(out, [0.3, 0.5, 0.8])
    side = side / np.linalg.norm(side)
    x[5] = x[4] + dist(4, 5, 2e-5) * (0.6 * out + 0.8 * side)  # a = 0.0063 R_p < 0.01 R_p
    x[6] = np.array([8 * R, -6 * R, 1 * R])
    x[7] = x[6] + dist(6, 7, 1.2e-3) * np.array([0.0, 0.6, -0.8])
    x[8] = np.array([-7 * R, 5 * R, -4 * R])
    return x, radii


def cluster_lammps(x, radii, fix):
    lmp = new_lammps()
    half = 20 * R
    lmp.commands_string(
        header(3)
        + box((-half,) * 3, (half,) * 3)
        + atoms(x, radii, sphere_mass(radii))
        + pair(amin=0.01, skin=0.05 * R)
        + fix
        + "\ntimestep 5e-4\nthermo 0\n"
    )
    return lmp


def test_cluster_equals_direct_solve():
    """The solve of the setup step equals the direct solve of C V = F_s (numpy, dense) with
    the undetermined part (rigid motions of the two clusters, the hanging spheres' rolling and
    twisting) of least kinetic energy, to 1e-8 relative (spins as w R); the isolated sphere is
    at rest; both clusters carry zero momentum and angular momentum."""
    x, radii = cluster3d()
    pairs = contacts(x, radii)
    assert len(pairs) == 9  # 6 (tetrahedron) + 2 (the hanging chain) + 1 (the pair)
    g = geometry(x, radii, COPPER, 0.01, pairs)
    assert np.sqrt(2 * g["h"].min() * g["rp"][g["h"].argmin()]) < 0.01 * g["rp"].min()
    lmp = cluster_lammps(x, radii, fix_line(1e-13, 0.0))
    lmp.command("run 0")
    s = lammps_state(lmp)
    assert lmp.numpy.extract_fix("od", 0, 1, 5) == 2  # two free clusters
    lmp.close()
    masses = s["mass"]
    C, b, _ = viscous_system(s["x"], radii, COPPER, 0.01)
    ref = min_mass_solution(C, b, mass_diagonal(masses, radii, INERTIA), dofs(3, len(x)))
    ref = ref.reshape(-1, 6)
    ours = np.column_stack([s["v"], s["w"]])
    scale = np.r_[np.ones(3), np.full(3, R)]
    rel = np.linalg.norm((ours - ref) * scale) / np.linalg.norm(ref * scale)
    assert rel <= 1e-8, f"relative difference {rel:.2e} from the direct solve"
    assert np.all(ours[8] == 0.0)
    for members in (np.arange(6), np.array([6, 7])):
        p, L = cluster_momenta(s["x"], s["v"], s["w"], masses, radii, members)
        vref = np.abs(s["v"][members]).max()
        assert np.abs(p).max() <= 1e-9 * masses[members].sum() * vref
        assert np.abs(L).max() <= 1e-9 * masses[members].sum() * vref * R


def test_cluster_balanced_and_conserving_over_steps():
    """Adaptive steps on the same spheres: after every step the forces and torques of Eq. (1)
    (numpy, at the fix's positions and velocities) balance to the solver tolerance and each
    cluster keeps zero momentum and angular momentum; the necks grow."""
    x, radii = cluster3d()
    lmp = cluster_lammps(x, radii, fix_line(1e-11, 0.05))
    lmp.command("run 0 post no")
    h_start = geometry(x, radii, COPPER, 0.01)["h"]
    fs = 9.0 / 8.0 * np.pi * R * COPPER.gamma
    for _ in range(15):
        lmp.command("run 1 pre no post no")
        s = lammps_state(lmp)
        f, t = law_forces(s["x"], radii, s["v"], s["w"], COPPER, 0.01)
        assert np.abs(f).max() <= 1e-8 * fs and np.abs(t / radii[:, None]).max() <= 1e-8 * fs
        for members in (np.arange(6), np.array([6, 7])):
            p, L = cluster_momenta(s["x"], s["v"], s["w"], s["mass"], radii, members)
            vref = np.abs(s["v"][members]).max()
            assert np.abs(p).max() <= 1e-9 * s["mass"][members].sum() * vref
            assert np.abs(L).max() <= 1e-9 * s["mass"][members].sum() * vref * R
    assert lmp.get_thermo("time") > 1e-3  # (the new neck, 2e-5 R_p, sets the steps)
    lmp.close()
    h_end = geometry(s["x"], radii, COPPER, 0.01)["h"]
    assert len(h_end) == len(h_start) and np.all(h_end > h_start)


def test_cluster_newton_off():
    """With newton off (every contact in the lists of both its atoms' owners, each atom's
    share applied once) the 3D solve is the same."""
    newton = "off"
    x, radii = cluster3d()
    lmp = new_lammps()
    half = 20 * R
    lmp.commands_string(
        header(3, newton=newton)
        + box((-half,) * 3, (half,) * 3)
        + atoms(x, radii, sphere_mass(radii))
        + pair(amin=0.01, skin=0.05 * R)
        + fix_line(1e-13, 0.0)
        + "\nthermo 0\n"
    )
    lmp.command("run 0")
    s = lammps_state(lmp)
    lmp.close()
    C, b, _ = viscous_system(s["x"], radii, COPPER, 0.01)
    ref = min_mass_solution(C, b, mass_diagonal(s["mass"], radii), dofs(3, len(x))).reshape(-1, 6)
    ours = np.column_stack([s["v"], s["w"]])
    scale = np.r_[np.ones(3), np.full(3, R)]
    assert np.linalg.norm((ours - ref) * scale) <= 1e-8 * np.linalg.norm(ref * scale)
