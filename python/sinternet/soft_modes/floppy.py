"""The mechanisms and near-mechanisms of a layer, found locally.

Hold the largest rigid set B of :mod:`sinternet.soft_modes.rigid_sets` fixed. The other discs
fall into small connected components (the *floppy components*). Every mechanism of the layer
is then a rigid motion of B's cluster plus mechanisms of the single components with B (and
every other component) fixed: a mechanism vanishes on B after its rigid part is taken off, and
the components do not touch one another. So the null space of C comes from eigenproblems
C_F v = lambda M_F v, one per component (dense; the smallest modes by subspace iteration for
large ones), with its zero modes as the local mechanisms. Their
smallest nonzero modes are the near-mechanisms that CG at a practical tolerance misses
(doc/findings.md, "near-mechanisms at the rim").

:func:`soft_space` turns those modes into a coarse space for
:class:`sinternet.soft_modes.solvers.TwoLevel`: made mass-orthogonal to the whole null space,
so they keep the m -> 0 limit. The null basis is sparse (each local mechanism lives on its
component; only the three rigid motions span the cluster), and the coarse space is kept as the
low-rank pair Z - R G, so that the memory grows as N.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sl
import scipy.sparse as sp
import scipy.sparse.linalg as spl
from scipy.sparse.csgraph import connected_components

from sinternet.errors import UserError
from sinternet.soft_modes.viscous_system import (
    ViscousSystem,
    clusters,
    largest_eigenvalue,
    rigid_motions,
)

#: local eigenvalues below this fraction of lambda_max(M^-1 C) are mechanisms (zero up to the
#: rounding of the dense eigensolver)
NULL_SHARE = 1e-14
#: components with more live entries than this get their smallest modes only, by subspace
#: iteration (:func:`_smallest_modes`; dense eigh is cubic in the size)
DENSE_MAX = 1500
#: and no component beyond this many discs (the subspace block grows with its mechanisms)
MAX_COMPONENT = 10000
#: its shift (over lambda_max), block margin over the Maxwell count, the residual of its null
#: Ritz pairs (over lambda_max) and its iteration limit
SHIFT = 1e-10
MARGIN = 48
RITZ_TOL = 1e-12
MAX_SUBSPACE_ITERATIONS = 40


@dataclass
class FloppyModes:
    """The local eigenpairs of every floppy component and the null basis they give."""

    components: int  # floppy components (including single discs)
    largest: int  # discs in the largest one
    values: list  # per component: eigenvalues over lambda_max(M^-1 C)
    vectors: list  # per component: (dofs, eigenvectors as columns)
    null: sp.csc_matrix  # (3n, k): the local mechanisms and the rigid motions of B's cluster
    null_parts: list  # per component with mechanisms: (dofs, its mechanisms as columns)
    mass: np.ndarray  # the system's mass diagonal, which the mass-orthogonality is of
    gram: object = field(default=None, repr=False)  # SuperLU of N^T M N, once needed


def floppy_modes(
    system: ViscousSystem, x: np.ndarray, labels: np.ndarray, rings: int = 0
) -> FloppyModes:
    """Solve the local eigenproblem of every floppy component (B = the largest label set).

    Parameters
    ----------
    system : sinternet.soft_modes.viscous_system.ViscousSystem
    x : ndarray, shape (n, 2)
    labels : ndarray of int
        Rigid sets, as :func:`sinternet.soft_modes.rigid_sets.rigid_sets` gives them.
    rings : int
        The soft modes (``values``, ``vectors``) come from each component grown by this many
        rings of touching discs of B, the rest held fixed; a near-mechanism also moves B's
        discs next to it. The null basis always comes from the components themselves (B's
        discs take no part in a mechanism once B's rigid motion is off).

    Returns
    -------
    FloppyModes
    """
    n = len(x)
    core = labels == np.argmax(np.bincount(labels))
    free = ~core
    inside = free[system.i] & free[system.j]
    adj = sp.csr_matrix((np.ones(inside.sum()), (system.i[inside], system.j[inside])), (n, n))
    comp = connected_components(adj, directed=False)[1]
    lmax = largest_eigenvalue(system)
    touching = sp.csr_matrix((np.ones(len(system.i)), (system.i, system.j)), (n, n))
    touching = touching + touching.T
    values, vectors, null, parts = [], [], [], []
    for c in np.unique(comp[free]):
        members = (comp == c) & free
        dofs, lam, vec = _local_eigen(system, members, lmax)
        if len(dofs) == 0:
            continue
        zero = np.flatnonzero(lam / lmax < NULL_SHARE)
        if len(zero):
            null.append(_columns(dofs, vec[:, zero], 3 * n))
            parts.append((dofs, vec[:, zero]))
        for _ in range(rings):
            members = members | (touching @ members.astype(float) > 0)
        if rings:
            dofs, lam, vec = _local_eigen(system, members, lmax)
        values.append(lam / lmax)
        vectors.append((dofs, vec))
    # the rigid motions of the cluster of touching discs that holds B
    cluster = clusters(system, n)
    members = np.flatnonzero(cluster == cluster[np.flatnonzero(core)[0]])
    basis = sp.hstack(null + [rigid_motions(members, x, n)]).tocsc()
    largest = int(np.bincount(comp[free]).max()) if free.any() else 0
    return FloppyModes(len(values), largest, values, vectors, basis, parts, system.mass)


def _local_eigen(system: ViscousSystem, members: np.ndarray, lmax: float):
    """C_F v = lambda M_F v over the live entries of the discs ``members`` (a mask), every
    other disc held fixed: every eigenpair (dense) up to DENSE_MAX entries, the smallest ones
    (:func:`_smallest_modes`) above."""
    disc = np.flatnonzero(members)
    dofs = np.sort(np.concatenate([3 * disc, 3 * disc + 1, 3 * disc + 2]))
    dofs = dofs[system.live[dofs]]
    if len(dofs) == 0:
        return dofs, np.zeros(0), np.zeros((0, 0))
    c, m = system.C[dofs][:, dofs], system.mass[dofs]
    if len(dofs) <= DENSE_MAX:
        lam, vec = sl.eigh(c.toarray(), np.diag(m))
        return dofs, lam, vec
    if len(disc) > MAX_COMPONENT:
        raise UserError(
            f"check-solve: a floppy component of {len(disc)} discs (the rules certify too small "
            f"a rigid core here); the check handles up to {MAX_COMPONENT}"
        )
    necks = np.count_nonzero(members[system.i] | members[system.j])
    lam, vec = _smallest_modes(c.tocsc(), m, lmax, max(3 * len(disc) - 2 * necks, 0))
    return dofs, lam, vec


def _smallest_modes(c: sp.csc_matrix, m: np.ndarray, lmax: float, maxwell: int):
    """The null space of a large component and its softest modes by subspace iteration with
    (C + s M)^-1 M, s = SHIFT lambda_max (SuperLU): a null mode converges by s / lambda_k+1 per
    iteration. The block starts at the Maxwell count (a lower bound of the nullity: 3 per disc
    less 2 per neck) plus a margin, and doubles until at least half the margin of its Ritz
    values is not null (one spare was too few: a block of 102 found 101 of a component's 437
    mechanisms). It iterates until the Ritz vectors of the null modes are null to RITZ_TOL
    lambda_max.

    Raises
    ------
    UserError
        Not converged in MAX_SUBSPACE_ITERATIONS.
    """
    lu = spl.splu(
        (c + SHIFT * lmax * sp.diags(m)).tocsc(),
        permc_spec="MMD_AT_PLUS_A",
        diag_pivot_thresh=0.0,
        options={"SymmetricMode": True},
    )
    rng = np.random.default_rng(0)
    sq = np.sqrt(m)
    k = min(maxwell + MARGIN, len(m) - 1)
    while True:
        x = rng.standard_normal((len(m), k))
        for _ in range(MAX_SUBSPACE_ITERATIONS):
            # mass-orthonormal block (the columns align as they converge), then Rayleigh-Ritz
            y = np.linalg.qr(sq[:, None] * lu.solve(m[:, None] * x))[0] / sq[:, None]
            lam, w = np.linalg.eigh(y.T @ (c @ y))
            x = y @ w
            null = lam < NULL_SHARE * lmax
            # ||M^-1/2 (C x - lam M x)|| of each null Ritz pair (x mass-normalised)
            res = np.linalg.norm(
                (c @ x[:, null] - m[:, None] * x[:, null] * lam[null]) / sq[:, None], axis=0
            )
            if not np.any(res > RITZ_TOL * lmax):
                break
        else:
            raise UserError(
                f"check-solve: the subspace iteration of a floppy component of {len(m)} entries "
                f"did not converge in {MAX_SUBSPACE_ITERATIONS} iterations"
            )
        # the null modes converge fast only with soft modes to spare in the block: at least
        # half the margin of non-null Ritz values, else the block doubles
        if np.count_nonzero(~null) >= MARGIN // 2 or k == len(m) - 1:
            return lam, x
        k = min(2 * k, len(m) - 1)


def _columns(dofs: np.ndarray, vec: np.ndarray, nd: int) -> sp.csc_matrix:
    """Local vectors (rows ``dofs``) as sparse columns of length ``nd``."""
    rows = np.repeat(dofs, vec.shape[1])
    cols = np.tile(np.arange(vec.shape[1]), len(dofs))
    return sp.csc_matrix((vec.ravel(), (rows, cols)), shape=(nd, vec.shape[1]))


def soft_space(modes: FloppyModes, below: float):
    """The local modes with eigenvalues from NULL_SHARE up to ``below`` (over lambda_max),
    made mass-orthogonal to the null basis: a coarse space that keeps the m -> 0 limit.

    Returns
    -------
    z : scipy.sparse.csc_matrix, shape (3n, k)
        The local modes as they are.
    r, g : scipy.sparse.csc_matrix and ndarray
        The null basis and its coefficients: the space is Z - R G (``TwoLevel(system, z, r,
        g)``).
    """
    nd = len(modes.mass)
    cols = []
    for lam, (dofs, vec) in zip(modes.values, modes.vectors):
        soft = np.flatnonzero((lam >= NULL_SHARE) & (lam < below))
        if len(soft):
            cols.append(_columns(dofs, vec[:, soft], nd))
    if not cols:
        return sp.csc_matrix((nd, 0)), None, None
    z = sp.hstack(cols).tocsc()
    nb = modes.null
    mz = sp.csc_matrix(z.multiply(modes.mass[:, None]))
    return z, nb, _solve_gram(modes, (nb.T @ mz).toarray())


def _solve_gram(modes: FloppyModes, rhs: np.ndarray) -> np.ndarray:
    """(N^T M N)^-1 rhs for the null basis N. The Gram matrix is block-diagonal by component
    but for the three rigid motions: sparse, factorised once per FloppyModes (SuperLU)."""
    if modes.gram is None:
        nb = modes.null
        mn = sp.csc_matrix(nb.multiply(modes.mass[:, None]))  # (a COO product is 50x slower)
        modes.gram = spl.splu(sp.csc_matrix(nb.T @ mn))
    return modes.gram.solve(np.asarray(rhs, dtype=float))


def null_part(modes: FloppyModes, v: np.ndarray) -> np.ndarray:
    """The mass-orthogonal projection of ``v`` on the null basis."""
    nb = modes.null
    return nb @ _solve_gram(modes, nb.T @ (modes.mass * v))


def null_content(modes: FloppyModes, v: np.ndarray) -> float:
    """The share of ``v``'s mass norm along the null basis."""
    part = null_part(modes, v)
    m = modes.mass
    return float(np.sqrt(np.sum(m * part**2) / np.sum(m * v**2)))
