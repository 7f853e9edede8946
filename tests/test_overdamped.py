"""Tests of ``fix sinter/overdamped``, the inertia-free integrator of the sintering law.

Everything expected here is computed in Python from the physics (``sinternet.physics`` and the
law of Eq. (1) written out in ``odlaw``, independently of the C++): the two-particle closed
form, the force and torque balance, the viscous matrix assembled with ``scipy.sparse`` and
solved directly, the explicit (``fix nve/sphere``) path as the masses go to zero, 1 vs 2 MPI
ranks.  A closing gap (new contacts) is tested in ``test_overdamped_contacts.py``.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from odlaw import (
    R50,
    R_BIG,
    balance,
    direct_velocities,
    fix_vector,
    law_forces,
    packing50,
    setup_script,
    state,
    trajectory,
    trajectory_to,
)
from pairtools import read_custom_dump

from sinternet.lammps_env import new_lammps
from sinternet.physics import COPPER, delta_b, two_particle_overlap

# ---------------------------------------------------------------------------------------------
# the tests
# ---------------------------------------------------------------------------------------------


def two_particle_run(h0, alpha, order=2, amin=0.0, hfloor=1e-6, tend=1e5, chunk=10):
    R = R_BIG
    x = np.array([[-R + 0.5 * h0, 0.0], [R - 0.5 * h0, 0.0]])
    radii = np.full(2, R)
    lmp = new_lammps()
    lmp.commands_string(
        setup_script(
            x,
            radii,
            f"fix od all sinter/overdamped tol 1e-12 adaptive {alpha} hfloor {hfloor} "
            f"order {order}",
            amin=amin,
            half=1e-3,
        )
        + f"timestep 1e-3\nvariable h equal {2 * R!r}-(x[2]-x[1])\n"
    )
    out = []
    while True:
        lmp.command(f"run {chunk} pre no post no")
        out.append((lmp.get_thermo("time"), lmp.extract_variable("h"), lmp.get_thermo("step")))
        if out[-1][0] > tend:
            break
    lmp.close()
    return np.array(out)


@pytest.mark.parametrize("order,alpha", [(2, 0.01), (1, 0.002)])
def test_two_particles_closed_form(order, alpha):
    """h^3 = h0^3 + 27 gamma Delta_b t / (4 R_p) to 0.1 % over four decades (1 s .. 1e5 s) with
    adaptive steps; the time is the LAMMPS 'time' keyword under the changing dt."""
    h0 = 1e-3 * R_BIG
    out = two_particle_run(h0, alpha, order=order, chunk=2)
    t, h, steps = out.T
    ref = two_particle_overlap(t, h0, R_BIG)
    window = (t >= 1.0) & (t <= 1.01e5)
    assert t[window].min() < 10.0 and t[window].max() > 1e4
    err = np.abs(h[window] / ref[window] - 1.0).max()
    assert err <= 1e-3, f"order {order}: relative error {err:.2e} on h"
    assert steps[-1] < 2000


def test_two_particle_steps_grow():
    """The adaptive step follows t: with dh/dt ~ h / (3 t) the step is ~ 3 alpha t."""
    lmp = new_lammps()
    R = R_BIG
    h0 = 1e-3 * R
    x = np.array([[-R + 0.5 * h0, 0.0], [R - 0.5 * h0, 0.0]])
    lmp.commands_string(
        setup_script(
            x,
            np.full(2, R),
            "fix od all sinter/overdamped adaptive 0.01 hfloor 1e-6 growth 2",
            amin=0.0,
            half=1e-3,
        )
        + "timestep 1e-3\n"
    )
    lmp.command("run 300 pre no post no")
    t, dt = lmp.get_thermo("time"), lmp.get_thermo("dt")
    t_eff = t + 4 * R * h0**3 / (27 * COPPER.gamma * delta_b(COPPER))  # time since h = 0
    assert 0.8 < dt / (3 * 0.01 * t_eff) < 1.2
    assert fix_vector(lmp, "od", 2) == pytest.approx(dt)
    lmp.close()


def test_time_is_sum_of_steps_and_stoptime():
    """Each step advances 'time' by the dt it was taken with; stoptime lands on the time."""
    x, radii = packing50()
    lmp = new_lammps()
    lmp.commands_string(
        setup_script(x, radii, "fix od all sinter/overdamped adaptive 0.05 stoptime 123.456")
        + "timestep 1e-3\n"
    )
    lmp.command("run 0 post no")
    total = 0.0
    times = []
    for _ in range(400):
        dt = lmp.get_thermo("dt")
        lmp.command("run 1 pre no post no")
        total += dt
        times.append(lmp.get_thermo("time"))
        assert times[-1] == pytest.approx(total, rel=1e-12)
        if times[-1] > 1.5 * 123.456:
            break
    assert times[-1] > 123.456
    assert np.min(np.abs(np.array(times) / 123.456 - 1.0)) < 1e-12
    lmp.close()


def test_new_contact_regularisation_bias():
    """A contact starting from h -> 0 (amin = 0.01 regularises its viscous terms): the overlap
    follows the singular closed form h^3 = 27 gamma Delta_b t / (4 R) within 3e-4 after 100 s,
    i.e. the regularisation only shifts the contact's clock by a fraction of a second."""
    out = two_particle_run(1e-12, 0.01, amin=0.01, hfloor=1e-6, tend=1e4)
    t, h, _ = out.T
    ref = two_particle_overlap(t, 0.0, R_BIG)
    assert np.all(np.isfinite(h))
    assert np.abs(h / ref - 1.0)[t >= 100.0].max() <= 3e-4
    assert np.abs(h / ref - 1.0)[t >= 10.0].max() <= 3e-3


@pytest.mark.parametrize("newton", ["on", "off"])
def test_cg_equals_direct_sparse_solve(newton):
    """50 discs: the CG velocities equal a direct sparse solve of C V = F_s assembled here from
    the positions (with the same null-space choice), to 1e-8 relative (spins as w R)."""
    x, radii = packing50()
    lmp = new_lammps()
    lmp.commands_string(
        setup_script(
            x, radii, "fix od all sinter/overdamped tol 1e-14 maxiter 20000", newton=newton
        )
    )
    lmp.command("run 0")
    s = state(lmp)
    iters = fix_vector(lmp, "od", 0)
    lmp.close()
    ref, C, b = direct_velocities(s["x"], s["radius"], s["mass"], COPPER, amin=0.01)
    ours = np.column_stack([s["v"], s["w"]])
    scale = np.array([1.0, 1.0, R50])
    rel = np.linalg.norm((ours - ref) * scale) / np.linalg.norm(ref * scale)
    assert rel <= 1e-8, f"relative difference {rel:.2e} ({iters:.0f} CG iterations)"
    # the two Python formulations agree: F(V) = b - C V
    force, torque = law_forces(s["x"], s["radius"], ref[:, :2], ref[:, 2], COPPER, 0.01)
    assert np.abs(force).max() <= 1e-9 * np.abs(b).max()


def test_balance_after_every_solve():
    """Forces and torques balance on every disc after each step (the Python law evaluated with
    the fix's x, v, omega) to the solver tolerance, and the force arrays show it too."""
    x, radii = packing50(seed=5)
    lmp = new_lammps()
    lmp.commands_string(
        setup_script(x, radii, "fix od all sinter/overdamped tol 1e-10 adaptive 0.05 hfloor 1e-3")
        + "timestep 1e-2\n"
    )
    lmp.command("run 0 post no")
    worst = 0.0
    for _ in range(25):
        lmp.command("run 1 pre no post no")
        s = state(lmp)
        worst = max(worst, balance(s))
        fs = 9.0 / 8.0 * np.pi * R50 * COPPER.gamma
        assert np.abs(s["f"]).max() <= 1e-8 * fs
        assert fix_vector(lmp, "od", 1) <= 1e-10
    # the adaptive steps grew from the initial 1e-2 s (25 of those would be 0.25 s)
    assert lmp.get_thermo("time") > 0.5
    lmp.close()
    assert worst <= 1e-8, f"largest imbalance {worst:.2e} F_s"


def test_one_vs_two_ranks(tmp_path):
    """1 rank, 2 ranks (newton on) and 2 ranks (newton off): the same trajectory (40 adaptive
    steps) within the solver tolerance."""
    x, radii = packing50(seed=7)
    fix = "fix od all sinter/overdamped tol 1e-12 adaptive 0.05\ntimestep 1e-2\n"
    one, _ = trajectory(tmp_path, "one", setup_script(x, radii, fix), 1)
    two, log2 = trajectory(tmp_path, "two", setup_script(x, radii, fix), 2)
    off, _ = trajectory(tmp_path, "off", setup_script(x, radii, fix, newton="off"), 2)
    assert "2 by 1 by 1 MPI processor grid" in log2 or "1 by 2 by 1 MPI processor grid" in log2
    for other in (two, off):
        dx = np.hypot(one["x"] - other["x"], one["y"] - other["y"]).max()
        assert dx <= 1e-9 * R50, f"positions differ by {dx / R50:.2e} R"
        dv = np.hypot(one["vx"] - other["vx"], one["vy"] - other["vy"]).max()
        assert dv <= 1e-7 * np.hypot(one["vx"], one["vy"]).max()


def test_explicit_converges_to_overdamped(tmp_path):
    """fix nve/sphere with mass scaling: the error against the overdamped trajectory falls
    as the mass and the step go down together, by about 2 per quartering (measured RMS errors
    over the RMS displacement: 0.131, 0.064, 0.029 for m = 2e5, 5e4, 1.25e4 kg)."""
    x, radii = packing50(seed=3)
    T = 100.0
    stop = "variable t equal time\nfix halt all halt 1 v_t >= {T} error continue\nrun 100000000\n"
    ref, _ = trajectory_to(
        tmp_path,
        "ref",
        setup_script(
            x, radii, f"fix od all sinter/overdamped tol 1e-10 adaptive 0.005 stoptime {T}"
        )
        + "timestep 1e-3\n"
        + stop.format(T=T * (1 - 1e-12)),
    )
    x0 = read_custom_dump(tmp_path / "ref" / "initial.dump")
    disp = np.sqrt(np.mean((ref["x"] - x0["x"]) ** 2 + (ref["y"] - x0["y"]) ** 2))
    errors = []
    for k, (mass, dt) in enumerate([(2e5, 1e-2), (5e4, 2.5e-3), (1.25e4, 6.25e-4)]):
        out, _ = trajectory_to(
            tmp_path,
            f"ex{k}",
            setup_script(x, radii, "fix nve all nve/sphere", mass=mass)
            + f"timestep {dt}\nrun {int(round(T / dt))}\n",
        )
        err = np.sqrt(np.mean((out["x"] - ref["x"]) ** 2 + (out["y"] - ref["y"]) ** 2)) / disp
        errors.append(err)
    # each quartering of the mass about halves the error (measured: / 2.06, / 2.19) ...
    assert errors[1] < 0.55 * errors[0] and errors[2] < 0.55 * errors[1], errors
    # ... so mass / 16 cuts it by 4.5 (measured 0.222 of the first); the lightest is 2.9 %
    assert errors[2] < 0.25 * errors[0], errors
    assert errors[2] < 0.032, errors


def test_errors():
    """Non-convergence and bad input stop the run with a clear message."""
    x, radii = packing50()
    lmp = new_lammps()
    lmp.commands_string(setup_script(x, radii, "fix od all sinter/overdamped tol 1e-12 maxiter 2"))
    with pytest.raises(Exception, match="did not converge"):
        lmp.command("run 0")
    lmp.close()
    for bad, msg in [
        ("tol 2", "tol must be"),
        ("order 3", "order must be"),
        ("adaptive 1.5", "adaptive is"),
        ("speed 1", "unknown keyword"),
    ]:
        lmp = new_lammps()
        with pytest.raises(Exception, match=re.escape(msg)):
            lmp.commands_string(setup_script(x, radii, f"fix od all sinter/overdamped {bad}"))
        lmp.close()
    lmp = new_lammps()
    script = (
        setup_script(x, radii, "fix od all sinter/overdamped")
        .replace("pair_style sinter/coble amin 0.01", "pair_style zero 1e-4")
        .replace(f"pair_coeff * * {COPPER.pair_coeff_args()}", "pair_coeff * *")
    )
    lmp.commands_string(script)
    with pytest.raises(Exception, match="needs pair style sinter/coble"):
        lmp.command("run 0")
    lmp.close()


def test_hinge_takes_the_explicit_limit():
    """A free three-disc chain (a hinge: a mechanism of three particles, free of dissipation).
    Explicit DEM converges as m -> 0 to a definite motion of the hinge; 'precond globalmass'
    makes every CG increment exactly mass-orthogonal to the mechanisms, as the m -> 0 limit of
    explicit DEM does, and reproduces that limit.  The per-particle scaled mass preconditioner
    ('mass') takes the hinge differently (a few 1e-4 R on the gap)."""
    from sinternet_studies.common import rule_mass, simulate
    from sinternet_studies.transient import AMIN, three_discs

    x, r = three_discs()
    R, T = float(r[0]), 100.0
    gap = lambda res: (
        (float(np.linalg.norm(res.snapshots[-1].pos[0] - res.snapshots[-1].pos[2])) - 2 * R) / R
    )
    h_end = float(two_particle_overlap(T, 1e-3 * R, R))
    from sinternet.physics import normal_viscosity

    m1 = rule_mass(1.0, normal_viscosity(h_end, R), 2.0)
    explicit = []
    for k in (16, 64, 256):
        res = simulate(x, r, mass=m1 / k, dt=0.5 / k, times=[T], amin=AMIN, checks=2)
        assert res.ok, res.message
        explicit.append(gap(res))
    d1, d2 = explicit[1] - explicit[0], explicit[2] - explicit[1]
    assert abs(d2) < abs(d1)  # explicit DEM converges as the mass falls
    limit = explicit[2] + d2 * (d2 / d1) / (1 - d2 / d1)
    od = {}
    for pc in ("globalmass", "mass"):
        res = simulate(
            x,
            r,
            mass=1.0,
            dt=1e-3,
            times=[T],
            integrator="overdamped",
            amin=AMIN,
            od={"tol": 1e-12, "adaptive": 1e-2, "hfloor": 1e-3, "precond": pc},
            checks=1,
        )
        assert res.ok, res.message
        od[pc] = gap(res)
    # globalmass: the explicit limit to within the extrapolation's own uncertainty
    assert abs(od["globalmass"] - limit) <= max(2 * abs(d2), 2e-6), (od, limit, explicit)
    # the scaled mass preconditioner does not: this is what the test can tell apart
    assert abs(od["mass"] - limit) > 10 * abs(od["globalmass"] - limit)
