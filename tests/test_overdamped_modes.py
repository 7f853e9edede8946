"""fix sinter/overdamped: the singular modes of the balance (isolated discs, free clusters,
eta = 0) get zero momentum and angular momentum."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from odlaw import INERTIA, R50, balance, fix_vector, setup_script, state, viscous_system

from sinternet.lammps_env import new_lammps
from sinternet.physics import COPPER


def cluster_momenta(s, members):
    m = s["mass"][members]
    p = (m[:, None] * s["v"][members]).sum(0)
    com = (m[:, None] * s["x"][members]).sum(0) / m.sum()
    d = s["x"][members] - com
    L = np.sum(
        m * (d[:, 0] * s["v"][members, 1] - d[:, 1] * s["v"][members, 0])
        + INERTIA * m * s["radius"][members] ** 2 * s["w"][members]
    )
    return p, L


@pytest.mark.parametrize("eta", [0.001, 0.0])
def test_singular_modes(eta):
    """An isolated disc, two separate clusters (a pair and a 7-disc flower), eta = 0 or not:
    no NaN, V = 0 without contacts, zero momentum and angular momentum per cluster, balanced
    forces; with eta = 0 the spins are 0."""
    R = R50
    h0 = 2e-3 * R
    d = 2 * R - h0
    flower = [(0.0, 0.0)] + [(d * np.cos(a), d * np.sin(a)) for a in np.arange(6) * np.pi / 3]
    pair = [(10 * R, 0.0), (10 * R + d, 0.0)]
    lonely = [(0.0, 10 * R)]
    x = np.array(flower + pair + lonely)
    x[:7] += np.random.default_rng(1).uniform(-0.2 * h0, 0.2 * h0, size=(7, 2))
    radii = np.full(len(x), R)
    m = dataclasses.replace(COPPER, eta=eta)
    lmp = new_lammps()
    lmp.commands_string(
        setup_script(x, radii, "fix od all sinter/overdamped tol 1e-12 adaptive 0.05", m=m)
        + "timestep 1e-2\n"
    )
    lmp.command("run 30")
    s = state(lmp)
    assert all(np.all(np.isfinite(a)) for a in s.values())
    assert lmp.get_thermo("time") > 1.0
    assert fix_vector(lmp, "od", 5) == 2  # two free clusters
    assert np.all(s["v"][9] == 0.0) and s["w"][9] == 0.0
    assert np.allclose(s["x"][9], x[9], atol=0, rtol=0)
    vscale = np.abs(s["v"]).max()
    for members in (np.arange(7), np.array([7, 8])):
        p, L = cluster_momenta(s, members)
        mass = s["mass"][members].sum()
        assert np.abs(p).max() <= 1e-10 * mass * vscale
        assert abs(L) <= 1e-10 * mass * vscale * R
    if eta == 0.0:
        assert np.all(s["w"] == 0.0)
    assert balance(s, m) <= 1e-9
    # the contact rates (normal rate, and slip at the neck if eta > 0) are unique even where
    # the velocities are not (the pair can roll on itself without resistance)
    C, b, g = viscous_system(s["x"], s["radius"], m, 0.01)
    ref = np.linalg.lstsq(C.toarray(), b, rcond=1e-13)[0].reshape(-1, 3)
    ours = np.column_stack([s["v"], s["w"]])

    def rates(V):
        vr = V[g["i"], :2] - V[g["j"], :2]
        normal = np.sum(vr * g["n"], axis=1)
        slip = np.sum(vr * g["t"], axis=1) - g["li"] * V[g["i"], 2] - g["lj"] * V[g["j"], 2]
        return normal, slip

    (n_ours, s_ours), (n_ref, s_ref) = rates(ours), rates(ref)
    assert np.abs(n_ours - n_ref).max() <= 1e-8 * np.abs(n_ref).max()
    if eta > 0:
        assert np.abs(s_ours - s_ref).max() <= 1e-6 * np.abs(n_ref).max()
    lmp.close()
