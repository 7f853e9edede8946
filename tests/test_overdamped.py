"""Tests of ``fix sinter/overdamped``, the inertia-free integrator of the sintering law.

Everything expected here is computed in Python from the physics (``sinternet.physics`` and the
law of Eq. (1) written out below, independently of the C++): the two-particle closed form, the
force and torque balance, the viscous matrix assembled with ``scipy.sparse`` and solved directly,
the explicit (``fix nve/sphere``) path as the masses go to zero, 1 vs 2 MPI ranks.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from pairtools import HEADER_2D, atoms_commands, box_command, read_custom_dump, run_lmp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from sinternet.lammps_env import new_lammps
from sinternet.physics import COPPER, Material, delta_b, two_particle_overlap

R_BIG = 127e-6  # the paper's particles (two-particle tests)
R50 = 40e-6  # the 50-particle packing
INERTIA = 0.4  # fix nve/sphere and fix sinter/overdamped default: I = 0.4 m R^2


# ---------------------------------------------------------------------------------------------
# the law of Eq. (1) in Python (2D: velocities vx, vy and spin w = omega_z)
# ---------------------------------------------------------------------------------------------


def contacts(x, radii):
    """Overlapping pairs (i < j) of discs at ``x``."""
    tree = cKDTree(x)
    pairs = np.array(sorted(tree.query_pairs(2.0 * radii.max())), dtype=int).reshape(-1, 2)
    if len(pairs) == 0:
        return pairs
    i, j = pairs.T
    dist = np.hypot(*(x[i] - x[j]).T)
    return pairs[dist < radii[i] + radii[j]]


def contact_geometry(x, radii, m: Material, amin: float):
    pairs = contacts(x, radii)
    i, j = pairs.T
    d = x[i] - x[j]
    r = np.hypot(*d.T)
    n = d / r[:, None]
    t = np.stack([-n[:, 1], n[:, 0]], axis=1)  # z x n
    h = radii[i] + radii[j] - r
    rp = 2 * radii[i] * radii[j] / (radii[i] + radii[j])
    a2 = np.maximum(2 * h * rp, (amin * rp) ** 2)
    db = delta_b(m)
    cn = np.pi * a2**2 / (8 * db)
    ct = m.eta * np.pi * a2 * rp**2 / (8 * db)
    fs = 9.0 / 8.0 * np.pi * rp * m.gamma
    li = (r**2 + radii[i] ** 2 - radii[j] ** 2) / (2 * r)  # centres to the neck plane
    lj = r - li
    return dict(i=i, j=j, n=n, t=t, h=h, cn=cn, ct=ct, fs=fs, li=li, lj=lj)


def law_forces(x, radii, v, w, m: Material = COPPER, amin: float = 0.0):
    """Total force (N, 2) and torque (N,) of Eq. (1a,b) on every disc."""
    g = contact_geometry(x, radii, m, amin)
    i, j, n, t = g["i"], g["j"], g["n"], g["t"]
    vr = v[i] - v[j] - (g["li"] * w[i] + g["lj"] * w[j])[:, None] * t
    hdot = -np.sum(vr * n, axis=1)
    slip = np.sum(vr * t, axis=1)
    ns = g["cn"] * hdot - g["fs"]
    ts = -(g["ct"] * slip)[:, None] * t
    fi = ns[:, None] * n + ts
    nxts = n[:, 0] * ts[:, 1] - n[:, 1] * ts[:, 0]
    force = np.zeros_like(x)
    torque = np.zeros(len(x))
    np.add.at(force, i, fi)
    np.add.at(force, j, -fi)
    np.add.at(torque, i, -g["li"] * nxts)
    np.add.at(torque, j, -g["lj"] * nxts)
    return force, torque


def viscous_system(x, radii, m: Material = COPPER, amin: float = 0.0):
    """C (3N x 3N, DOFs vx, vy, w per disc) and the sintering forces b, so that F = b - C V.

    Per contact C = c_n g_n g_n^T + c_t g_t g_t^T with g_n = (n, 0, -n, 0) (normal rate) and
    g_t = (t, -l_i, -t, -l_j) (slip at the neck), t = z x n.
    """
    g = contact_geometry(x, radii, m, amin)
    rows, cols, vals = [], [], []
    b = np.zeros(3 * len(x))
    for k in range(len(g["i"])):
        i, j = g["i"][k], g["j"][k]
        n, t = g["n"][k], g["t"][k]
        idx = [3 * i, 3 * i + 1, 3 * i + 2, 3 * j, 3 * j + 1, 3 * j + 2]
        gn = np.array([n[0], n[1], 0.0, -n[0], -n[1], 0.0])
        gt = np.array([t[0], t[1], -g["li"][k], -t[0], -t[1], -g["lj"][k]])
        block = g["cn"][k] * np.outer(gn, gn) + g["ct"][k] * np.outer(gt, gt)
        rr, cc = np.meshgrid(idx, idx, indexing="ij")
        rows.append(rr.ravel())
        cols.append(cc.ravel())
        vals.append(block.ravel())
        b[idx] += -g["fs"][k] * gn
    nd = 3 * len(x)
    C = sp.coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(nd, nd)
    ).tocsr()
    return C, b, g


def direct_velocities(x, radii, masses, m: Material = COPPER, amin: float = 0.0):
    """Solve C V = b directly (sparse LU of the KKT system) with the physical choice of the null
    space: zero momentum and angular momentum per cluster, V = 0 without contacts, w = 0 where
    there is no tangential term (eta = 0)."""
    N = len(x)
    C, b, g = viscous_system(x, radii, m, amin)
    adj = sp.coo_matrix((np.ones(len(g["i"])), (g["i"], g["j"])), shape=(N, N))
    ncomp, comp = connected_components(adj, directed=False)
    cons = []
    inertia = INERTIA * masses * radii**2
    for c in range(ncomp):
        members = np.flatnonzero(comp == c)
        if len(members) == 1:
            k = members[0]
            for d in range(3):
                e = np.zeros(3 * N)
                e[3 * k + d] = 1.0
                cons.append(e)
            continue
        mm = masses[members]
        com = (mm[:, None] * x[members]).sum(0) / mm.sum()
        dd = x[members] - com
        for d in range(2):
            e = np.zeros(3 * N)
            e[3 * members + d] = mm
            cons.append(e)
        e = np.zeros(3 * N)
        e[3 * members] = -mm * dd[:, 1]
        e[3 * members + 1] = mm * dd[:, 0]
        e[3 * members + 2] = inertia[members] if m.eta > 0 else 0.0
        cons.append(e)
        if m.eta == 0:
            for k in members:
                e = np.zeros(3 * N)
                e[3 * k + 2] = 1.0
                cons.append(e)
    G = sp.csr_matrix(np.array(cons).T)
    K = sp.bmat([[C, G], [G.T, None]]).tocsc()
    rhs = np.concatenate([b, np.zeros(G.shape[1])])
    sol = spla.spsolve(K, rhs)
    return sol[: 3 * N].reshape(N, 3), C, b


# ---------------------------------------------------------------------------------------------
# LAMMPS set-ups
# ---------------------------------------------------------------------------------------------


def packing50(seed: int = 3, jitter: float = 0.5):
    """50 discs of 40 um: the packing module's random layer (the random50 preset's size and
    circle), positions moved by up to ``jitter`` h0 so that overlaps differ.  A packing that
    fails raises: there is no fallback to another case."""
    from sinternet.packing import random_packing

    h0 = 1e-3 * R50
    p = random_packing(n=50, radius=R50, circle_diameter=640e-6, seed=seed)
    x, radii = np.array(p.positions, dtype=float), np.array(p.radii, dtype=float)
    assert x.shape == (50, 2) and np.all(radii == R50), "random_packing gave another layer"
    rng = np.random.default_rng(seed)
    x = x + rng.uniform(-jitter * h0, jitter * h0, size=x.shape)
    return x, radii


def setup_script(
    x,
    radii,
    fix: str,
    m: Material = COPPER,
    amin: float = 0.01,
    mass: float = 1.0,
    newton: str = "on",
    half: float | None = None,
    extra: str = "",
) -> str:
    if half is None:
        half = 3.0 * float(np.abs(x).max() + radii.max())
    skin = 0.1 * float(radii.max())
    return (
        HEADER_2D
        + f"newton {newton}\natom_modify map array\n"
        + box_command(float(half))
        + atoms_commands(x, radii, mass=mass)
        + f"pair_style sinter/coble amin {amin!r}\npair_coeff * * {m.pair_coeff_args()}\n"
        + f"neighbor {skin!r} bin\nneigh_modify delay 0 every 1 check yes\n"
        + f"{fix}\nfix e2d all enforce2d\n{extra}"
        + "thermo_style custom step time dt\nthermo 0\n"
    )


def state(lmp):
    """Per-atom arrays (serial), sorted by atom ID."""
    nlocal = lmp.extract_global("nlocal")
    ids = np.array(lmp.numpy.extract_atom("id")[:nlocal])
    o = np.argsort(ids)
    get = lambda name: np.array(lmp.numpy.extract_atom(name)[:nlocal])[o]
    return dict(
        x=get("x")[:, :2],
        v=get("v")[:, :2],
        w=get("omega")[:, 2],
        f=get("f")[:, :2],
        t=get("torque")[:, 2],
        radius=get("radius"),
        mass=get("rmass"),
    )


def fix_vector(lmp, fid: str, k: int) -> float:
    return lmp.numpy.extract_fix(fid, 0, 1, k)


def balance(s, m: Material = COPPER, amin: float = 0.01):
    """Largest force and torque/R imbalance (Python law at LAMMPS's x, v, w) over the largest
    sintering force of a contact."""
    force, torque = law_forces(s["x"], s["radius"], s["v"], s["w"], m, amin)
    fs = 9.0 / 8.0 * np.pi * s["radius"].max() * m.gamma
    return max(np.abs(force).max(), np.abs(torque / s["radius"]).max()) / fs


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


def trajectory(tmpdir, name, script, np_ranks):
    d = tmpdir / name
    d.mkdir()
    run_lmp(
        script + "run 40\nwrite_dump all custom final.dump id x y vx vy omegaz modify sort id "
        "format float %.17g\n",
        d,
        np_ranks=np_ranks,
    )
    log = (d / "log.lammps").read_text()
    return read_custom_dump(d / "final.dump"), log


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


def trajectory_to(tmpdir, name, script):
    d = tmpdir / name
    d.mkdir()
    script = script.replace(
        "thermo 0\n",
        "thermo 0\nwrite_dump all custom initial.dump id x y modify sort id format float %.17g\n",
        1,
    )
    run_lmp(
        script + "write_dump all custom final.dump id x y vx vy modify sort id format float "
        "%.17g\n",
        d,
    )
    return read_custom_dump(d / "final.dump"), (d / "log.lammps").read_text()


def three_discs_closing(R: float = R50) -> np.ndarray:
    """Centres of three discs: necks 1-2 and 2-3 of overlap 1e-3 R, discs 1 and 3 a gap of
    5e-3 R apart (they touch as the necks grow)."""
    h0 = 1e-3 * R
    d = 2 * R - h0
    gap = 5e-3 * R
    half_angle = np.arcsin((2 * R + gap) / (2 * d))
    return np.array(
        [
            [-d * np.sin(half_angle), -d * np.cos(half_angle)],
            [0.0, 0.0],
            [d * np.sin(half_angle), -d * np.cos(half_angle)],
        ]
    )


def test_new_contact_forms():
    """Three discs: 1-2 and 2-3 sinter, 1 and 3 start 0.005 R apart and touch as the necks
    grow; the new contact forms without NaN or blow-up, forces stay balanced, the new neck
    then grows."""
    R = R50
    x = three_discs_closing(R)
    radii = np.full(3, R)
    lmp = new_lammps()
    lmp.commands_string(
        setup_script(
            x,
            radii,
            "fix od all sinter/overdamped tol 1e-12 adaptive 0.02 stoptime 1000",
            half=1e-3,
        )
        + "timestep 1e-2\nvariable h13 equal "
        f"{2 * R!r}-sqrt((x[1]-x[3])^2+(y[1]-y[3])^2)\n"
    )
    lmp.command("run 0 post no")
    seen = []
    while lmp.get_thermo("time") < 1000.0:
        lmp.command("run 2 pre no post no")
        s = state(lmp)
        assert all(np.all(np.isfinite(a)) for a in s.values())
        assert balance(s) <= 1e-9
        seen.append((lmp.get_thermo("time"), fix_vector(lmp, "od", 3), lmp.extract_variable("h13")))
    seen = np.array(seen)
    assert seen[0, 1] == 2 and seen[-1, 1] == 3
    formed = np.flatnonzero(seen[:, 1] == 3)[0]
    assert np.all(np.diff(seen[formed:, 2]) > 0)  # the new neck grows
    assert seen[-1, 2] < 0.1 * R  # no blow-up
    lmp.close()


def three_disc_contact(gaps: str, alpha: float = 0.02, hfloor: float = 1e-2):
    """The three discs of test_new_contact_forms: (steps, time) when 1-3 first overlap, and
    that overlap / R."""
    R = R50
    x = three_discs_closing(R)
    lmp = new_lammps()
    lmp.commands_string(
        setup_script(
            x,
            np.full(3, R),
            f"fix od all sinter/overdamped tol 1e-12 adaptive {alpha} "
            f"hfloor {hfloor} gaps {gaps} stoptime 1000",
            half=1e-3,
        )
        + f"timestep 1e-2\nvariable h13 equal {2 * R!r}-sqrt((x[1]-x[3])^2+(y[1]-y[3])^2)\n"
    )
    lmp.command("run 0 post no")
    t_before = 0.0
    while lmp.get_thermo("time") < 1000.0:
        t_before = lmp.get_thermo("time")
        lmp.command("run 1 pre no post no")
        if lmp.extract_variable("h13") > 0.0:
            break
    out = (
        lmp.get_thermo("step"),
        t_before,
        lmp.get_thermo("time"),
        lmp.extract_variable("h13") / R,
    )
    lmp.close()
    return out


def test_gap_lands_on_contact():
    """'gaps land': a closing gap closes in one step, landing with the overlap 0.1 alpha hfloor R_p
    (to the accuracy of the predicted closing speed), at the time at which the geometric
    approach of 'gaps floor' (hundreds of steps) finds the contact."""
    alpha, hfloor = 0.02, 1e-3
    steps_land, t0_land, t_land, h_land = three_disc_contact("land", alpha, hfloor)
    steps_floor, t0_floor, t_floor, h_floor = three_disc_contact("floor", alpha, hfloor)
    assert 0.0 < h_land <= 0.15 * alpha * hfloor
    assert h_floor <= 1.5 * alpha * hfloor
    # the contact time: both runs bracket it; the landing step ends within a small overlap's
    # travel after it, the floor run resolves it to within its last (small) step
    assert t0_land < t_floor and t_land > t0_floor
    assert t_land == pytest.approx(t_floor, rel=0.02)
    assert steps_land < 0.7 * steps_floor  # (most of the steps follow the two necks)


def test_new_contact_stays_closed_with_coarse_steps():
    """A new neck with a coarse step control (hfloor 1e-2, adaptive 0.2, growth 1.5): once the
    discs 1 and 3 touch they stay in contact and the neck grows.  (AB2 extrapolating the fast
    motion of the first instants of a neck moved the pair backwards and opened the contact
    again, step after step; such steps are explicit Euler.)"""
    R = R50
    lmp = new_lammps()
    lmp.commands_string(
        setup_script(
            three_discs_closing(R),
            np.full(3, R),
            "fix od all sinter/overdamped tol 1e-10 "
            "adaptive 0.2 hfloor 1e-2 growth 1.5 stoptime 2000",
            half=1e-3,
        )
        + f"timestep 1e-2\nvariable h13 equal {2 * R!r}-sqrt((x[1]-x[3])^2+(y[1]-y[3])^2)\n"
    )
    lmp.command("run 0 post no")
    h13, steps = [], 0
    while lmp.get_thermo("time") < 2000.0 and steps < 5000:
        lmp.command("run 1 pre no post no")
        steps += 1
        h13.append(lmp.extract_variable("h13"))
    lmp.close()
    h13 = np.array(h13)
    first = np.flatnonzero(h13 > 0.0)[0]
    assert np.all(h13[first:] > 0.0), "the new contact opened again"
    assert np.all(np.diff(h13[first:]) >= 0.0)
    assert steps < 200  # (with the contact chattering: thousands)


def test_landevery_lands_on_output_times():
    """'landevery T': the adaptive steps land on every multiple of T (to a few ulp past it) and
    no step is a sliver: the ones next to such a time are at least half the one before."""
    x, radii = packing50()
    lmp = new_lammps()
    lmp.commands_string(
        setup_script(
            x, radii, "fix od all sinter/overdamped adaptive 0.05 landevery 7.5 stoptime 60"
        )
        + "timestep 1e-3\n"
    )
    lmp.command("run 0 post no")
    times, dts = [], []
    while lmp.get_thermo("time") < 60.0 * (1 - 1e-12):
        dts.append(lmp.get_thermo("dt"))
        lmp.command("run 1 pre no post no")
        times.append(lmp.get_thermo("time"))
    lmp.close()
    times, dts = np.array(times), np.array(dts)
    for k in range(1, 9):
        hit = np.abs(times - 7.5 * k)
        j = int(hit.argmin())
        assert hit[j] <= 1e-12 * 7.5 * k, f"no step lands on {7.5 * k}"
        assert times[j] >= 7.5 * k  # on or just past: time >= T holds
        # no sliver: a landing step is at least half the step before it (the one that would
        # have stopped just short was halved instead)
        assert dts[j] >= 0.5 * dts[j - 1] * (1 - 1e-9), (k, dts[j - 1], dts[j])
    assert len(times) > 30  # the steps between landings are the controller's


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
