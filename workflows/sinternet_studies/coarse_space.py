"""Two-level preconditioners for the solve of fix sinter/overdamped, and whether they can keep
the m -> 0 limit of explicit DEM (study ``coarse_space_study``).

The fix solves C V = b (C: the viscous matrix of Eq. (1a,b), b: the sintering forces) by CG
preconditioned with the inverse mass matrix M^-1, so that every solution is mass-orthogonal to
the mechanisms (the null space of C), as the limit m -> 0 of explicit DEM makes it. Its CG
iterations grow as about sqrt(N). A coarse space Z cuts them if it holds the slow modes of
M^-1 C. It keeps the mass-orthogonality only if Z^T M n = 0 for every mechanism n: then the
balancing preconditioner of :class:`TwoLevel` maps M n to a multiple of n.

Such a Z can be built without knowing the mechanisms: inside a set B that is rigid by itself
(:mod:`sinternet_studies.rigid_sets`) every mechanism moves rigidly, so any vector supported on
B and mass-orthogonal, within B, to B's three rigid motions is safe (:func:`safe_projection`).
This module builds the viscous system in Python (independently of the C++), such coarse spaces
(aggregates' rigid motions, aggregates' slowest local modes, or the exact slowest modes for
comparison) and CG with any preconditioner.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sl
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from sinternet.physics import COPPER, COPPER_DENSITY, Material, delta_b

INERTIA = 0.4  # the fix's default: I = 0.4 m R^2


@dataclass
class ViscousSystem:
    """C V = b for discs in the plane (entries vx, vy, omega_z per disc), with the masses.

    ``live``: the entries with a positive diagonal (the fix's unknowns); ``weights``: the
    fix's residual norm (1 for forces, 1 / R^2 for torques); ``force_scale``: the norm of the
    contacts' sintering forces (the fix's ``tol`` is relative to it); ``i, j, pins``: the
    discs and the pin (neck-plane centre) of every neck.
    """

    C: sp.csr_matrix
    b: np.ndarray
    mass: np.ndarray
    weights: np.ndarray
    live: np.ndarray
    force_scale: float
    i: np.ndarray
    j: np.ndarray
    pins: np.ndarray
    blocks: np.ndarray
    neck_dofs: np.ndarray
    lambda_max: float | None = None  # of M^-1 C, once largest_eigenvalue has run


def viscous_system(
    x: np.ndarray,
    radii: np.ndarray,
    material: Material = COPPER,
    amin: float = 0.01,
    density: float = COPPER_DENSITY,
) -> ViscousSystem:
    """C and b of Eq. (1a,b) at positions ``x``, with the fix's neck floor ``amin``.

    Per neck C gets c_n g_n g_n^T + c_t g_t g_t^T with g_n = (n, 0, -n, 0), g_t = (t, -l_i, -t,
    -l_j), t = z x n, and b gets -F_s g_n. Masses are LAMMPS's for atom_style sphere,
    rho 4/3 pi R^3.

    Parameters
    ----------
    x : ndarray, shape (n, 2)
        Disc centres, m.
    radii : ndarray, shape (n,)
        Disc radii, m.
    material : Material
        The law's data (default: Table 1 copper).
    amin : float
        The floor of the neck radius of the viscous terms, in R_p (the fix's default 0.01).
    density : float
        kg/m^3, for the masses.

    Returns
    -------
    ViscousSystem
    """
    pairs = cKDTree(x).query_pairs(2.0 * radii.max(), output_type="ndarray")
    d = x[pairs[:, 0]] - x[pairs[:, 1]]
    r = np.hypot(d[:, 0], d[:, 1])
    touch = r < radii[pairs[:, 0]] + radii[pairs[:, 1]]
    i, j, d, r = pairs[touch, 0], pairs[touch, 1], d[touch], r[touch]
    n = d / r[:, None]
    zero = np.zeros(len(i))
    rp = 2.0 * radii[i] * radii[j] / (radii[i] + radii[j])
    a2 = np.maximum(2.0 * (radii[i] + radii[j] - r) * rp, (amin * rp) ** 2)
    db = delta_b(material)
    cn = np.pi * a2**2 / (8.0 * db)
    ct = material.eta * np.pi * a2 * rp**2 / (8.0 * db)
    li = (r**2 + radii[i] ** 2 - radii[j] ** 2) / (2.0 * r)
    gn = np.stack([n[:, 0], n[:, 1], zero, -n[:, 0], -n[:, 1], zero], axis=1)
    gt = np.stack([-n[:, 1], n[:, 0], -li, n[:, 1], -n[:, 0], -(r - li)], axis=1)
    blocks = np.einsum("k,ka,kb->kab", cn, gn, gn) + np.einsum("k,ka,kb->kab", ct, gt, gt)
    dofs = np.stack([3 * i, 3 * i + 1, 3 * i + 2, 3 * j, 3 * j + 1, 3 * j + 2], axis=1)
    nd = 3 * len(x)
    C = neck_matrix(blocks, dofs, nd)
    fs = 9.0 / 8.0 * np.pi * rp * material.gamma
    b = np.bincount(dofs.ravel(), (-fs[:, None] * gn).ravel(), minlength=nd)
    m = density * 4.0 / 3.0 * np.pi * radii**3
    mass = np.stack([m, m, INERTIA * m * radii**2], axis=1).ravel()
    weights = np.stack([np.ones(len(x)), np.ones(len(x)), radii**-2.0], axis=1).ravel()
    live = C.diagonal() > 0.0
    pins = x[i] - li[:, None] * n
    scale = float(np.linalg.norm(fs))
    return ViscousSystem(C, b, mass, weights, live, scale, i, j, pins, blocks, dofs)


def neck_matrix(blocks: np.ndarray, dofs: np.ndarray, nd: int) -> sp.csr_matrix:
    """The sum of the necks' 6 x 6 blocks at their entries ``dofs`` (k, 6), as (nd, nd)."""
    rows = np.repeat(dofs[:, :, None], 6, axis=2)
    return sp.csr_matrix((blocks.ravel(), (rows.ravel(), rows.swapaxes(1, 2).ravel())), (nd, nd))


def rigid_motions(members: np.ndarray, x: np.ndarray, n: int, centre=None) -> sp.csr_matrix:
    """The three rigid motions of the discs ``members`` (translations x, y and the rotation
    about ``centre``, default their centroid, spins included) as columns of a (3n, 3)
    matrix."""
    dx = x[members] - (x[members].mean(axis=0) if centre is None else centre)
    k = len(members)
    rows = np.concatenate([3 * members, 3 * members + 1, 3 * members, 3 * members + 1])
    rows = np.concatenate([rows, 3 * members + 2])
    cols = np.repeat([0, 1, 2, 2, 2], k)
    vals = np.concatenate([np.ones(2 * k), -dx[:, 1], dx[:, 0], np.ones(k)])
    return sp.csr_matrix((vals, (rows, cols)), shape=(3 * n, 3))


def safe_projection(z: sp.csr_matrix, members: np.ndarray, x: np.ndarray, mass: np.ndarray):
    """Vectors ``z`` supported on the set ``members``, made mass-orthogonal within it to its
    rigid motions: z - R (R^T M R)^-1 R^T M z, as the low-rank pair (R, G) with z - R G."""
    rm = rigid_motions(members, x, len(mass) // 3)
    mr = sp.csr_matrix(rm.multiply(mass[:, None]))
    g = np.linalg.solve((rm.T @ mr).toarray(), (mr.T @ z).toarray())
    return rm, g


def aggregates(members: np.ndarray, x: np.ndarray, cell: float) -> list[np.ndarray]:
    """The discs ``members`` split by a square grid of side ``cell``."""
    key = np.floor(x[members] / cell).astype(np.int64)
    _, which = np.unique(key, axis=0, return_inverse=True)
    return [members[which.ravel() == a] for a in range(which.max() + 1)]


def local_modes(system: ViscousSystem, agg: np.ndarray, count: int) -> list[np.ndarray]:
    """The ``count`` slowest modes of C_A v = lambda M v on the aggregate ``agg``, where C_A has
    only the necks inside it (the aggregate floating free: its rigid motions come first), as
    columns of length 3n."""
    inside = np.flatnonzero(np.isin(system.i, agg) & np.isin(system.j, agg))
    dofs = np.sort(np.concatenate([3 * agg, 3 * agg + 1, 3 * agg + 2]))
    dofs = dofs[system.live[dofs]]
    if len(inside) == 0:
        return []
    local = np.searchsorted(dofs, system.neck_dofs[inside])
    ca = neck_matrix(system.blocks[inside], local, len(dofs)).toarray()
    ma = system.mass[dofs]
    k = int(min(count, len(dofs)))
    # (a floating aggregate is singular: shift by a little of M to factorise)
    shift = 1e-10 * np.trace(ca) / np.sum(ma)
    _, vec = sl.eigh(ca + shift * np.diag(ma), np.diag(ma), subset_by_index=[0, k - 1])
    out = []
    for a in range(k):
        col = np.zeros(len(system.mass))
        col[dofs] = vec[:, a]
        out.append(col)
    return out


def coarse_space(
    system: ViscousSystem,
    x: np.ndarray,
    labels: np.ndarray,
    cell: float,
    per_aggregate: int = 0,
    min_set: int = 6,
) -> tuple[sp.csr_matrix, sp.csr_matrix | None, np.ndarray | None]:
    """A mechanism-safe coarse space Z - R G: the aggregates (grid ``cell``) of every rigid set
    of at least ``min_set`` discs give their rigid motions (``per_aggregate`` 0) or their
    ``per_aggregate`` slowest local modes, made mass-orthogonal within their set to its rigid
    motions. One aggregate per set is left out (with rigid motions its vectors would be a
    combination of the others'). Labels of one set for all discs give plain aggregation,
    which is not safe where the discs are not rigid as a whole."""
    n = len(x)
    ids, counts = np.unique(labels, return_counts=True)
    zcols, rblocks, gblocks = [], [], []
    for s_ in ids[counts >= min_set]:
        members = np.flatnonzero(labels == s_)
        aggs = sorted(aggregates(members, x, cell), key=len)
        if per_aggregate == 0:
            cols = [rigid_motions(agg, x, n) for agg in aggs[:-1]]
        else:
            modes = [local_modes(system, agg, per_aggregate) for agg in aggs[:-1]]
            cols = [sp.csr_matrix(np.array(m).T) for m in modes if m]
        if not cols:
            continue
        z = sp.hstack(cols).tocsr()
        rm, g = safe_projection(z, members, x, system.mass)
        zcols.append(z)
        rblocks.append(rm)
        gblocks.append(g)
    if not zcols:
        return sp.csr_matrix((3 * n, 0)), None, None
    z = sp.hstack(zcols).tocsr()
    return z, sp.hstack(rblocks).tocsr(), sl.block_diag(*gblocks)


def smoothed(system: ViscousSystem, z, r=None, g=None, steps: int = 3) -> sp.csr_matrix:
    """(I - 4/3 S C)^steps Zt with S = M^-1 / lambda_max(M^-1 C), as one sparse matrix.

    The smoothing keeps Zt^T M n = 0 for every mechanism n (n^T M S C = n^T C / lambda_max =
    0), and makes the vectors smoother, as in smoothed aggregation."""
    zt = z.toarray() if r is None else z.toarray() - r @ g
    step = 4.0 / 3.0 * np.where(system.live, 1.0 / system.mass, 0.0) / largest_eigenvalue(system)
    for _ in range(steps):
        zt = zt - step[:, None] * (system.C @ zt)
    return sp.csr_matrix(zt)


def largest_eigenvalue(system: ViscousSystem, iterations: int = 40) -> float:
    """lambda_max of M^-1 C by power iteration (kept in ``system.lambda_max``)."""
    if system.lambda_max is not None:
        return system.lambda_max
    minv = np.where(system.live, 1.0 / system.mass, 0.0)
    v = np.random.default_rng(0).standard_normal(len(minv)) * system.live
    lam = 1.0
    for _ in range(iterations):
        v = minv * (system.C @ v)
        lam = float(np.linalg.norm(v))
        v /= lam
    system.lambda_max = lam
    return lam


def clusters(system: ViscousSystem, n: int) -> np.ndarray:
    """The label of every disc's cluster of touching discs."""
    touching = sp.csr_matrix((np.ones(len(system.i)), (system.i, system.j)), (n, n))
    return connected_components(touching, directed=False)[1]


class TwoLevel:
    """The balancing preconditioner P = Q + (I - Q C) S (I - C Q), Q = Zt E^-1 Zt^T with
    Zt = Z - R G and E = Zt^T C Zt, S = M^-1 / lambda_max(M^-1 C). If Zt^T M n = 0 for every
    mechanism n then P M n = n / lambda_max: CG keeps the mass-orthogonality of M^-1."""

    def __init__(self, system: ViscousSystem, z, r=None, g=None):
        self.C, self.z, self.r, self.g = system.C, z, r, g
        cz = self.C @ z
        e = np.asarray((z.T @ cz).todense())
        if r is not None:  # E = Z^T C Z - Z^T C R G - (..)^T + G^T R^T C R G, all small
            zcr = np.asarray((z.T @ (self.C @ r)).todense())
            rcr = np.asarray((r.T @ (self.C @ r)).todense())
            e = e - zcr @ g - (zcr @ g).T + g.T @ rcr @ g
        e = 0.5 * (e + e.T)
        try:
            chol = sl.cho_factor(e)
            self.solve = lambda y: sl.cho_solve(chol, y)
        except np.linalg.LinAlgError:  # a singular coarse matrix (unsafe spaces): E^+
            lam, u = np.linalg.eigh(e)
            keep = lam > 1e-12 * lam.max()
            u, inv = u[:, keep], 1.0 / lam[keep]
            self.solve = lambda y: u @ (inv * (u.T @ y))
        minv = np.where(system.live, 1.0 / system.mass, 0.0)
        self.smoother = minv / largest_eigenvalue(system)

    def project_t(self, y: np.ndarray) -> np.ndarray:
        """Zt^T y."""
        out = self.z.T @ y
        if self.r is not None:
            out = out - self.g.T @ (self.r.T @ y)
        return out

    def project(self, c: np.ndarray) -> np.ndarray:
        """Zt c."""
        out = self.z @ c
        if self.r is not None:
            out = out - self.r @ (self.g @ c)
        return out

    def __call__(self, res: np.ndarray) -> np.ndarray:
        c = self.solve(self.project_t(res))
        s = self.smoother * (res - self.C @ self.project(c))
        c2 = self.solve(self.project_t(self.C @ s))
        return self.project(c) + s - self.project(c2)


def pcg(system: ViscousSystem, precondition, tol: float, maxiter: int = 100000):
    """CG from 0 on C V = b, stopped as the fix stops it (||r||_w <= tol * force_scale).

    Parameters
    ----------
    system : ViscousSystem
    precondition : callable
        r -> P r (:func:`mass_preconditioner`, or a :class:`TwoLevel`).
    tol : float
        Relative to the contacts' sintering forces, as the fix's ``tol``.
    maxiter : int

    Returns
    -------
    v : ndarray
        The solution (3 entries per disc).
    iterations : int
        ``maxiter`` + 1 if it did not converge.
    """
    C, b, w = system.C, system.b, system.weights
    x = np.zeros_like(b)
    r = b.copy()
    z = precondition(r)
    p = z.copy()
    rz = r @ z
    for k in range(1, maxiter + 1):
        q = C @ p
        alpha = rz / (p @ q)
        x += alpha * p
        r -= alpha * q
        if np.sqrt(np.sum(w * r * r)) <= tol * system.force_scale:
            return x, k
        z = precondition(r)
        rz, rz_old = r @ z, rz
        p = z + (rz / rz_old) * p
    return x, maxiter + 1


def mass_preconditioner(system: ViscousSystem):
    """The fix's default, M^-1 on the live entries."""
    minv = np.where(system.live, 1.0 / system.mass, 0.0)
    return lambda r: minv * r


def mass_error(v: np.ndarray, ref: np.ndarray, mass: np.ndarray) -> float:
    """||v - ref||_M / ||ref||_M."""
    return float(np.sqrt(np.sum(mass * (v - ref) ** 2) / np.sum(mass * ref**2)))
