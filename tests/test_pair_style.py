"""Physics of pair style sinter/coble against independent answers.

Closed form of free two-particle sintering, Newton's third law and angular momentum, the
tangential term against a hand computation, single()/pair-local against the applied forces,
unequal radii, 3d, the virial, restart and fix adapt.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pairtools import HEADER_2D, atoms_commands, box_command, hex_patch, pair_lines

from sinternet.lammps_env import new_lammps
from sinternet.physics import (
    COPPER,
    Material,
    delta_b,
    reduced_radius,
    sintering_force,
    two_particle_overlap,
)

R = 127e-6


def lammps_with(script: str):
    lmp = new_lammps()
    lmp.commands_string(script)
    return lmp


def by_id(lmp, name: str) -> np.ndarray:
    """A per-atom array of a serial instance, rows ordered by atom id."""
    ids = lmp.numpy.extract_atom("id")
    arr = np.array(lmp.numpy.extract_atom(name), dtype=float)
    return arr[np.argsort(ids)]


def expected_pair_forces(xi, xj, ri, rj, vi, vj, wi, wj, m: Material = COPPER):
    """Eq. (1a,b) written out independently of the C++ (force on i, torques on i and j)."""
    d = np.asarray(xi) - np.asarray(xj)
    r = np.linalg.norm(d)
    n = d / r
    h = ri + rj - r
    rp = reduced_radius(ri, rj)
    a = math.sqrt(2 * h * rp)
    db = delta_b(m)
    vr = np.asarray(vi) - np.asarray(vj)
    hdot = -vr @ n
    li = (r * r + ri * ri - rj * rj) / (2 * r)  # centre i to the neck plane
    lj = r - li
    # velocity of the material of i and j at the neck centre
    ui = np.asarray(vi) + np.cross(wi, -li * n)
    uj = np.asarray(vj) + np.cross(wj, lj * n)
    du = ui - uj
    ut = du - (du @ n) * n
    Ns = math.pi * a**4 / (8 * db) * hdot - 9 / 8 * math.pi * rp * m.gamma
    Ts = -m.eta * math.pi * a**2 * rp**2 / (8 * db) * ut
    Fi = Ns * n + Ts
    ti = np.cross(-li * n, Ts)
    tj = np.cross(lj * n, -Ts)
    return Fi, ti, tj, Ns, Ts, a, h, hdot


@pytest.mark.parametrize("radii", [(R, R), (R, 0.5 * R)], ids=["equal", "unequal"])
def test_two_particles_follow_closed_form(radii):
    """h^3 = h0^3 + 27 gamma Delta_b t / (4 R_p) over three decades, inertia made negligible."""
    ri, rj = radii
    rp = reduced_radius(ri, rj)
    h0 = 1e-3 * rp
    x = np.array([[-ri + h0 / 2, 0.0], [rj - h0 / 2, 0.0]])
    # mass scaling: m / c_n ~ 1e-3 s << the times compared (1..1000 s); dt well inside m / c_n
    lmp = lammps_with(
        HEADER_2D
        + box_command(1e-3)
        + atoms_commands(x, np.array(radii), mass=1e4)
        + pair_lines()
        + "neighbor 1e-5 bin\nfix 1 all nve/sphere\nfix 2 all enforce2d\n"
        "timestep 2e-4\n"
    )
    t = 0.0
    for t_next in (1.0, 10.0, 100.0, 1000.0):
        lmp.command(f"run {int(round((t_next - t) / 2e-4))} pre no post no")
        t = t_next
        xs = by_id(lmp, "x")
        h = ri + rj - np.linalg.norm(xs[1] - xs[0])
        expected = two_particle_overlap(t, h0, rp)
        assert abs(h / expected - 1) < 1e-3, (t, h, expected)
    lmp.close()


def random_cluster(n=40, seed=3):
    rng = np.random.default_rng(seed)
    x = hex_patch(n, R, 0.02 * R, 0.01 * R, seed)
    radii = R * rng.uniform(0.9, 1.1, size=n)
    v = rng.normal(scale=1e-9, size=(n, 3))
    w = rng.normal(scale=1e-5, size=(n, 3))
    v[:, 2] = 0.0
    w[:, :2] = 0.0
    return x, radii, v, w


def cluster_instance(dim=2, newton="on"):
    x, radii, v, w = random_cluster()
    z = None
    header = HEADER_2D
    if dim == 3:
        header = HEADER_2D.replace("dimension 2", "dimension 3").replace(
            "boundary f f p", "boundary f f f"
        )
        z = np.random.default_rng(5).uniform(-0.05 * R, 0.05 * R, size=len(radii))
        v[:, 2] = np.random.default_rng(6).normal(scale=1e-9, size=len(radii))
        w = np.random.default_rng(7).normal(scale=1e-5, size=(len(radii), 3))
    lmp = lammps_with(
        header
        + f"newton {newton}\n"
        + box_command(3e-3, zhalf=3e-3, dim=dim)
        + atoms_commands(x, radii, v=v, w=w, mass=1e9, z=z)
        + pair_lines()
        + "neighbor 2e-5 bin\nrun 0 post no\n"
    )
    return lmp, x, radii, v, w, z


@pytest.mark.parametrize("dim", [2, 3])
def test_forces_obey_newton_and_conserve_angular_momentum(dim):
    lmp, *_ = cluster_instance(dim)
    f = by_id(lmp, "f")
    tq = by_id(lmp, "torque")
    x = by_id(lmp, "x")
    scale = np.abs(f).sum()
    assert scale > 0
    assert np.abs(f.sum(axis=0)).max() < 1e-12 * scale
    # internal forces and torques: total torque about the origin vanishes
    total = np.cross(x, f).sum(axis=0) + tq.sum(axis=0)
    assert np.abs(total).max() < 1e-12 * (np.abs(np.cross(x, f)).sum() + np.abs(tq).sum())
    lmp.close()


@pytest.mark.parametrize("dim", [2, 3])
def test_forces_match_independent_sum_over_contacts(dim):
    lmp, *_ = cluster_instance(dim)
    x, radii = by_id(lmp, "x"), by_id(lmp, "radius")
    v, w = by_id(lmp, "v"), by_id(lmp, "omega")
    f_exp = np.zeros_like(x)
    t_exp = np.zeros_like(x)
    n = len(radii)
    contacts = 0
    for i in range(n):
        for j in range(i + 1, n):
            if np.linalg.norm(x[i] - x[j]) < radii[i] + radii[j]:
                Fi, ti, tj, *_ = expected_pair_forces(
                    x[i], x[j], radii[i], radii[j], v[i], v[j], w[i], w[j]
                )
                f_exp[i] += Fi
                f_exp[j] -= Fi
                t_exp[i] += ti
                t_exp[j] += tj
                contacts += 1
    assert contacts > n  # a contact-rich patch
    np.testing.assert_allclose(by_id(lmp, "f"), f_exp, rtol=1e-9, atol=1e-12 * np.abs(f_exp).max())
    np.testing.assert_allclose(
        by_id(lmp, "torque"), t_exp, rtol=1e-9, atol=1e-12 * np.abs(t_exp).max()
    )
    lmp.close()


@pytest.mark.parametrize("motion", ["sliding", "rolling"])
def test_tangential_force_by_hand(motion):
    """One pair along x; the tangential force is -c_t times the slip of the neck."""
    h = 2e-3 * R
    x = np.array([[-R + h / 2, 0.0], [R - h / 2, 0.0]])
    u = 1e-9  # m/s
    if motion == "sliding":
        v = np.array([[0.0, u, 0.0], [0.0, -u, 0.0]])  # relative slip 2u along y
        w = np.zeros((2, 3))
        slip = 2 * u
    else:
        v = np.zeros((2, 3))
        w = np.array([[0.0, 0.0, 1e-5], [0.0, 0.0, 1e-5]])  # both spin the same way
        # neck at l = r/2 from both centres; n = -x (from 2 to 1): the neck material of 1 moves at
        # w l (z cross x) = +w l y, that of 2 at -w l y, so 1 slips by 2 w l relative to 2
        slip = (R - h / 2) * 2e-5
    lmp = lammps_with(
        HEADER_2D
        + box_command(1e-3)
        + atoms_commands(x, np.array([R, R]), v=v, w=w, mass=1.0)
        + pair_lines()
        + "neighbor 1e-5 bin\nrun 0 post no\n"
    )
    f = by_id(lmp, "f")
    tq = by_id(lmp, "torque")
    a2 = 2 * h * R
    ct = COPPER.eta * math.pi * a2 * R**2 / (8 * delta_b())
    # particle 1 is at -x: its slip relative to particle 2 (y component) is `slip`
    assert f[0, 1] == pytest.approx(-ct * slip, rel=1e-12)
    assert f[1, 1] == pytest.approx(ct * slip, rel=1e-12)
    # normal part: pure sintering force (no normal motion), attractive: pulls 1 toward +x
    assert f[0, 0] == pytest.approx(sintering_force(R), rel=1e-12)
    # torques: (-l n) x T with n from 2 to 1 = -x, l = (2R - h)/2 ; both particles equal torque
    l_arm = R - h / 2
    assert tq[0, 2] == pytest.approx(l_arm * (-ct * slip), rel=1e-12)
    assert tq[1, 2] == pytest.approx(tq[0, 2], rel=1e-12)
    lmp.close()


def test_pair_local_values_equal_applied_forces(tmp_path):
    """compute pair/local p1..p5 (N_s, |T_s|, a, h, dh/dt) against the forces the pair applies."""
    x = np.array([[-R * 0.999, 0.0], [R * 0.999, 0.0]])
    v = np.array([[2e-9, 1e-9, 0.0], [-1e-9, 3e-9, 0.0]])
    w = np.array([[0.0, 0.0, 2e-5], [0.0, 0.0, -1e-5]])
    lmp = lammps_with(
        HEADER_2D
        + box_command(1e-3)
        + atoms_commands(x, np.array([R, R]), v=v, w=w, mass=1.0)
        + pair_lines()
        + "neighbor 1e-5 bin\n"
        "compute pc all pair/local dist p1 p2 p3 p4 p5 cutoff radius\n"
        "compute ids all property/local patom1 patom2 cutoff radius\n"
        "run 0 post no\n"
    )
    loc = np.array(lmp.numpy.extract_compute("pc", 2, 2))  # local array
    ids = np.array(lmp.numpy.extract_compute("ids", 2, 2))
    assert loc.shape == (1, 6)
    xs, vs, ws = by_id(lmp, "x"), by_id(lmp, "v"), by_id(lmp, "omega")
    i, j = int(ids[0, 0]) - 1, int(ids[0, 1]) - 1
    Fi, _, _, Ns, Ts, a, h, hdot = expected_pair_forces(
        xs[i], xs[j], R, R, vs[i], vs[j], ws[i], ws[j]
    )
    f = by_id(lmp, "f")
    np.testing.assert_allclose(f[i], Fi, rtol=1e-12, atol=1e-20)
    n = (xs[i] - xs[j]) / np.linalg.norm(xs[i] - xs[j])
    assert loc[0, 1] == pytest.approx(f[i] @ n, rel=1e-12)  # N_s is the normal force on i
    assert loc[0, 1] == pytest.approx(Ns, rel=1e-12)
    assert loc[0, 2] == pytest.approx(np.linalg.norm(f[i] - (f[i] @ n) * n), rel=1e-10)
    assert loc[0, 2] == pytest.approx(np.linalg.norm(Ts), rel=1e-12)
    assert loc[0, 3] == pytest.approx(a, rel=1e-12)
    assert loc[0, 4] == pytest.approx(h, rel=1e-9)
    assert loc[0, 5] == pytest.approx(hdot, rel=1e-12)
    assert loc[0, 0] == pytest.approx(np.linalg.norm(xs[i] - xs[j]), rel=1e-14)
    lmp.close()


def test_virial_gives_layer_stress():
    """compute pressure (virial only) equals -sum(r_ij . F_ij) / (d V) for one contact."""
    h = 2e-3 * R
    x = np.array([[-R + h / 2, 0.0], [R - h / 2, 0.0]])
    lmp = lammps_with(
        HEADER_2D
        + box_command(1e-3)
        + atoms_commands(x, np.array([R, R]), mass=1.0)
        + pair_lines()
        + "neighbor 1e-5 bin\ncompute p all pressure NULL virial\n"
        "thermo_style custom step c_p c_p[1] c_p[2]\nrun 0 post no\n"
    )
    f = by_id(lmp, "f")
    xs = by_id(lmp, "x")
    area = (2e-3) ** 2  # 2d: "volume" is the box area
    pxx = (xs[0, 0] * f[0, 0] + xs[1, 0] * f[1, 0]) / area
    assert lmp.numpy.extract_compute("p", 0, 1)[0] == pytest.approx(pxx, rel=1e-10)
    assert pxx < 0  # attractive sintering force: tensile (negative) pressure
    lmp.close()


def test_fix_adapt_heating_changes_the_law():
    """extract('temperature') lets fix adapt change T; forces follow Delta_b(T)."""
    x = np.array([[-R * 0.999, 0.0], [R * 0.999, 0.0]])
    v = np.array([[1e-9, 0.0, 0.0], [-1e-9, 0.0, 0.0]])
    lmp = lammps_with(
        HEADER_2D
        + box_command(1e-3)
        + atoms_commands(x, np.array([R, R]), v=v, mass=1e30)
        + pair_lines()
        + "neighbor 1e-5 bin\n"
        "variable T equal 1100\n"
        "fix heat all adapt 1 pair sinter/coble temperature * * v_T\n"
        "fix 1 all nve/sphere\nrun 1 post no\n"
    )
    xs, vs = by_id(lmp, "x"), by_id(lmp, "v")
    m = Material(temperature=1100.0)
    Fi, *_ = expected_pair_forces(xs[0], xs[1], R, R, vs[0], vs[1], np.zeros(3), np.zeros(3), m)
    np.testing.assert_allclose(by_id(lmp, "f")[0], Fi, rtol=1e-9)
    lmp.close()
