"""Helpers of the fix sinter/overdamped tests on spheres, walls, periodic boxes and MPI.

Everything expected is computed here from Eq. (1) written out in numpy, independently of the
C++: the viscous matrix C of all contacts over the generalised velocities (v, omega) of the
particles, assembled densely for small systems, and its solve with the physical choice of the
undetermined part.  The 3D form restricted to (v_x, v_y, omega_z) is the 2D one.

Per contact (n = (x_i - x_j) / r, lever arms l_i = (r^2 + R_i^2 - R_j^2) / (2 r), l_j = r - l_i,
t_1, t_2 an orthonormal pair perpendicular to n), over (v_i, w_i, v_j, w_j)::

    g_n  = (n, 0, -n, 0)                             normal rate  -hdot
    g_tk = (t_k, -l_i n x t_k, -t_k, -l_j n x t_k)    slip at the neck along t_k
    C    = c_n g_n g_n^T + c_t (g_t1 g_t1^T + g_t2 g_t2^T),   b = -F_s g_n

so that the generalised force of the contact is b - C V.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from sinternet.physics import COPPER, Material, delta_b

INERTIA = 0.4  # I = 0.4 m R^2, passed explicitly to the fix as 'inertia 0.4'
#: the fix's keywords the tests pin (its defaults are not what the tests are about)
OD_KEYS = "maxiter 20000 hfloor 3e-4 precond globalmass inertia 0.4 gaps land growth 1.2"


def fix_line(
    tol: float = 1e-12, adaptive: float = 0.0, extra: str = "", group: str = "all", fid: str = "od"
) -> str:
    """``fix od <group> sinter/overdamped`` with every keyword the tests rely on explicit."""
    return (
        f"fix {fid} {group} sinter/overdamped tol {tol!r} adaptive {adaptive!r} {OD_KEYS} {extra}"
    ).strip()


def header(dim: int = 2, boundary: str | None = None, newton: str = "on") -> str:
    if boundary is None:
        boundary = "f f p" if dim == 2 else "f f f"
    return (
        f"units si\ndimension {dim}\natom_style sphere\ncomm_modify vel yes\n"
        f"boundary {boundary}\nnewton {newton}\natom_modify map array\n"
    )


def atoms(x: np.ndarray, radii: np.ndarray, masses: np.ndarray, types=None) -> str:
    """``create_atoms single`` + ``set`` lines (ids 1..N; x is (N, 2) or (N, 3))."""
    lines = []
    for k in range(len(radii)):
        z = float(x[k, 2]) if x.shape[1] > 2 else 0.0
        ty = 1 if types is None else int(types[k])
        lines.append(
            f"create_atoms {ty} single {float(x[k, 0])!r} {float(x[k, 1])!r} {z!r} units box"
        )
    for k in range(len(radii)):
        lines.append(f"set atom {k + 1} diameter {float(2 * radii[k])!r}")
        lines.append(f"set atom {k + 1} mass {float(masses[k])!r}")
    return "\n".join(lines) + "\n"


def box(lo, hi, ntypes: int = 1) -> str:
    return (
        f"region box block {lo[0]!r} {hi[0]!r} {lo[1]!r} {hi[1]!r} {lo[2]!r} {hi[2]!r}\n"
        f"create_box {ntypes} box\n"
    )


def pair(m: Material = COPPER, amin: float = 0.01, skin: float = 4e-6) -> str:
    return (
        f"pair_style sinter/coble amin {amin!r}\npair_coeff * * {m.pair_coeff_args()}\n"
        f"neighbor {skin!r} bin\nneigh_modify delay 0 every 1 check yes\n"
    )


def lammps_state(lmp) -> dict[str, np.ndarray]:
    """Per-atom arrays of a serial instance, sorted by atom ID (3 components each)."""
    nlocal = lmp.extract_global("nlocal")
    ids = np.array(lmp.numpy.extract_atom("id")[:nlocal])
    order = np.argsort(ids)

    def get(name):
        return np.array(lmp.numpy.extract_atom(name)[:nlocal])[order]

    return dict(
        id=ids[order],
        x=get("x"),
        v=get("v"),
        w=get("omega"),
        f=get("f"),
        t=get("torque"),
        radius=get("radius"),
        mass=get("rmass"),
    )


# ----------------------------------------------------------------------------- the law


def contacts(x: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Overlapping pairs (i < j) of spheres or discs at ``x`` (N, 3), no periodic images."""
    pairs = np.array(sorted(cKDTree(x).query_pairs(2.0 * radii.max())), dtype=int).reshape(-1, 2)
    if len(pairs) == 0:
        return pairs
    d = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
    return pairs[d < radii[pairs[:, 0]] + radii[pairs[:, 1]]]


def geometry(
    x: np.ndarray,
    radii: np.ndarray,
    m: Material = COPPER,
    amin: float = 0.0,
    pairs: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Per contact: i, j, n, h, R_p, c_n, c_t, F_s, l_i, l_j (Eq. 1, amin in c_n, c_t only)."""
    if pairs is None:
        pairs = contacts(x, radii)
    i, j = pairs.T
    d = x[i] - x[j]
    r = np.linalg.norm(d, axis=1)
    n = d / r[:, None]
    h = radii[i] + radii[j] - r
    rp = 2 * radii[i] * radii[j] / (radii[i] + radii[j])
    a2 = np.maximum(2 * h * rp, (amin * rp) ** 2)
    db = delta_b(m)
    li = (r**2 + radii[i] ** 2 - radii[j] ** 2) / (2 * r)
    return dict(
        i=i,
        j=j,
        n=n,
        h=h,
        rp=rp,
        cn=np.pi * a2**2 / (8 * db),
        ct=m.eta * np.pi * a2 * rp**2 / (8 * db),
        fs=9.0 / 8.0 * np.pi * rp * m.gamma,
        li=li,
        lj=r - li,
    )


def tangents(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """An orthonormal pair perpendicular to the unit vector ``n``."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t1 = np.cross(n, helper)
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(n, t1)


def viscous_system(
    x: np.ndarray,
    radii: np.ndarray,
    m: Material = COPPER,
    amin: float = 0.0,
    pairs: np.ndarray | None = None,
):
    """Dense C (6N x 6N, per particle v_x v_y v_z w_x w_y w_z) and b, F = b - C V."""
    g = geometry(x, radii, m, amin, pairs)
    N = len(x)
    C = np.zeros((6 * N, 6 * N))
    b = np.zeros(6 * N)
    for k in range(len(g["i"])):
        i, j, n = g["i"][k], g["j"][k], g["n"][k]
        idx = np.r_[6 * i : 6 * i + 6, 6 * j : 6 * j + 6]
        gn = np.concatenate([n, np.zeros(3), -n, np.zeros(3)])
        block = g["cn"][k] * np.outer(gn, gn)
        for t in tangents(n):
            nt = np.cross(n, t)
            gt = np.concatenate([t, -g["li"][k] * nt, -t, -g["lj"][k] * nt])
            block += g["ct"][k] * np.outer(gt, gt)
        C[np.ix_(idx, idx)] += block
        b[idx] += -g["fs"][k] * gn
    return C, b, g


def law_forces(x, radii, v, w, m: Material = COPPER, amin: float = 0.0, pairs=None):
    """Force (N, 3) and torque (N, 3) of Eq. (1a,b) on every particle at velocities v, w."""
    C, b, _ = viscous_system(x, radii, m, amin, pairs)
    V = np.column_stack([v, w]).ravel()
    F = (b - C @ V).reshape(-1, 6)
    return F[:, :3], F[:, 3:]


def dofs(dim: int, n: int) -> np.ndarray:
    """Indices of the active components: 2D (v_x, v_y, w_z), 3D all six."""
    per = [0, 1, 5] if dim == 2 else list(range(6))
    return np.array([6 * k + d for k in range(n) for d in per])


def mass_diagonal(masses: np.ndarray, radii: np.ndarray, inertia: float = INERTIA) -> np.ndarray:
    rot = inertia * masses * radii**2
    return np.column_stack([masses, masses, masses, rot, rot, rot]).ravel()


def min_mass_solution(
    C: np.ndarray,
    b: np.ndarray,
    mdiag: np.ndarray,
    active: np.ndarray,
    known: dict[int, float] | None = None,
) -> np.ndarray:
    """V with C V = b on the ``active`` components (others: 0, or the ``known`` values of atoms
    outside the group), and of least kinetic energy V^T M V among all such V: every
    undetermined part (rigid motions of free clusters, mechanisms) zero in the mass metric, as
    the limit of explicit DEM started from rest takes it."""
    V = np.zeros(len(b))
    rhs = b.copy()
    if known:
        for k, val in known.items():
            V[k] = val
        rhs = rhs - C @ V
    a = np.array([k for k in active if not (known and k in known)])
    s = 1.0 / np.sqrt(mdiag[a])
    Cs = C[np.ix_(a, a)] * s[:, None] * s[None, :]
    lam, U = np.linalg.eigh(Cs)
    keep = lam > 1e-11 * lam.max()
    gap = lam[keep].min() / max(np.abs(lam[~keep]).max(initial=0.0), 1e-300)
    assert gap > 1e3, f"no clear null space (gap {gap:.2e}): the reference is ill-defined"
    y = U[:, keep] @ ((U[:, keep].T @ (rhs[a] * s)) / lam[keep])
    V[a] = s * y
    return V


def cluster_momenta(x, v, w, masses, radii, members, inertia: float = INERTIA):
    """Momentum (3) and angular momentum about the centre of mass (3) of a set of particles."""
    m = masses[members]
    p = (m[:, None] * v[members]).sum(0)
    com = (m[:, None] * x[members]).sum(0) / m.sum()
    d = x[members] - com
    L = (m[:, None] * np.cross(d, v[members])).sum(0) + (
        (inertia * m * radii[members] ** 2)[:, None] * w[members]
    ).sum(0)
    return p, L
