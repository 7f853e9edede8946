"""Two-level preconditioners for the solve of fix sinter/overdamped, and whether they can keep
the m -> 0 limit of explicit DEM (study ``coarse_space_study``).

The fix solves C V = b (C: the viscous matrix of Eq. (1a,b), b: the sintering forces) by CG
preconditioned with the inverse mass matrix M^-1, so that every solution is mass-orthogonal to
the mechanisms (the null space of C), as the limit m -> 0 of explicit DEM makes it. Its CG
iterations grow as about sqrt(N). A coarse space Z cuts them if it holds the slow modes of
M^-1 C. It keeps the mass-orthogonality only if Z^T M n = 0 for every mechanism n: then the
balancing preconditioner of :class:`TwoLevel` maps M n to a multiple of n.

Such a Z can be built without knowing the mechanisms: inside a set B that is rigid by itself
(:mod:`sinternet.soft_modes.rigid_sets`) every mechanism moves rigidly, so any vector supported on
B and mass-orthogonal, within B, to B's three rigid motions is safe (:func:`safe_projection`).
This module builds such coarse spaces (aggregates' rigid motions, aggregates' slowest local
modes) for the viscous system of :mod:`sinternet.soft_modes.viscous_system` and the CG of
:mod:`sinternet.soft_modes.solvers`.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sl
import scipy.sparse as sp

from sinternet.soft_modes.viscous_system import (
    ViscousSystem,
    largest_eigenvalue,
    neck_matrix,
    rigid_motions,
)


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
