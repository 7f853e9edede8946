"""Helpers of the fix sinter/overdamped tests in 2D (``test_overdamped*.py``,
``test_fix_*.py``): the law of Eq. (1) written out in Python, independently of the C++ (the
viscous matrix assembled with ``scipy.sparse`` and solved directly), and the LAMMPS set-ups
(the 50-disc packing, the input script, the per-atom state, short runs to a dump).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from pairtools import HEADER_2D, atoms_commands, box_command, read_custom_dump, run_lmp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from sinternet.physics import COPPER, Material, delta_b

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
