"""The mechanisms and near-mechanisms of a layer, found locally.

Hold the largest rigid set B of :mod:`sinternet.soft_modes.rigid_sets` fixed. The other discs
fall into small connected components (the *floppy components*). Every mechanism of the layer
is then a rigid motion of B's cluster plus mechanisms of the single components with B (and
every other component) fixed: a mechanism vanishes on B after its rigid part is taken off, and
the components do not touch one another. So the null space of C comes from dense eigenproblems
C_F v = lambda M_F v, one per component, with its zero modes as the local mechanisms. Their
smallest nonzero modes are the near-mechanisms that CG at a practical tolerance misses
(doc/findings.md, "near-mechanisms at the rim").

:func:`soft_space` turns those modes into a coarse space for
:class:`sinternet.soft_modes.solvers.TwoLevel`: made mass-orthogonal to the whole null space,
so they keep the m -> 0 limit. The null basis is sparse (each local mechanism lives on its
component; only the three rigid motions span the cluster), and the coarse space is kept as the
low-rank pair Z - R G, so that the memory grows as N.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sl
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from sinternet.soft_modes.viscous_system import (
    ViscousSystem,
    clusters,
    largest_eigenvalue,
    rigid_motions,
)

#: local eigenvalues below this fraction of lambda_max(M^-1 C) are mechanisms (zero up to the
#: rounding of the dense eigensolver)
NULL_SHARE = 1e-14


@dataclass
class FloppyModes:
    """The local eigenpairs of every floppy component and the null basis they give."""

    components: int  # floppy components (including single discs)
    largest: int  # discs in the largest one
    values: list  # per component: eigenvalues over lambda_max(M^-1 C)
    vectors: list  # per component: (dofs, eigenvectors as columns)
    null: sp.csc_matrix  # (3n, k): the local mechanisms and the rigid motions of B's cluster


def floppy_modes(
    system: ViscousSystem, x: np.ndarray, labels: np.ndarray, rings: int = 0
) -> FloppyModes:
    """Solve the local eigenproblem of every floppy component (B = the largest label set).

    Parameters
    ----------
    system : sinternet.soft_modes.viscous_system.ViscousSystem
    x : ndarray, shape (n, 2)
    labels : ndarray of int
        Rigid sets, as :func:`sinternet_studies.rigid_sets.rigid_sets` gives them.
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
    values, vectors, null = [], [], []
    for c in np.unique(comp[free]):
        members = (comp == c) & free
        dofs, lam, vec = _local_eigen(system, members)
        if len(dofs) == 0:
            continue
        zero = np.flatnonzero(lam / lmax < NULL_SHARE)
        if len(zero):
            null.append(_columns(dofs, vec[:, zero], 3 * n))
        for _ in range(rings):
            members = members | (touching @ members.astype(float) > 0)
        if rings:
            dofs, lam, vec = _local_eigen(system, members)
        values.append(lam / lmax)
        vectors.append((dofs, vec))
    # the rigid motions of the cluster of touching discs that holds B
    cluster = clusters(system, n)
    members = np.flatnonzero(cluster == cluster[np.flatnonzero(core)[0]])
    basis = sp.hstack(null + [rigid_motions(members, x, n)]).tocsc()
    largest = int(np.bincount(comp[free]).max()) if free.any() else 0
    return FloppyModes(len(values), largest, values, vectors, basis)


def _local_eigen(system: ViscousSystem, members: np.ndarray):
    """C_F v = lambda M_F v over the live entries of the discs ``members`` (a mask), every
    other disc held fixed."""
    disc = np.flatnonzero(members)
    dofs = np.sort(np.concatenate([3 * disc, 3 * disc + 1, 3 * disc + 2]))
    dofs = dofs[system.live[dofs]]
    if len(dofs) == 0:
        return dofs, np.zeros(0), np.zeros((0, 0))
    lam, vec = sl.eigh(system.C[dofs][:, dofs].toarray(), np.diag(system.mass[dofs]))
    return dofs, lam, vec


def _columns(dofs: np.ndarray, vec: np.ndarray, nd: int) -> sp.csc_matrix:
    """Local vectors (rows ``dofs``) as sparse columns of length ``nd``."""
    rows = np.repeat(dofs, vec.shape[1])
    cols = np.tile(np.arange(vec.shape[1]), len(dofs))
    return sp.csc_matrix((vec.ravel(), (rows, cols)), shape=(nd, vec.shape[1]))


def soft_space(modes: FloppyModes, mass: np.ndarray, below: float):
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
    cols = []
    for lam, (dofs, vec) in zip(modes.values, modes.vectors):
        soft = np.flatnonzero((lam >= NULL_SHARE) & (lam < below))
        if len(soft):
            cols.append(_columns(dofs, vec[:, soft], len(mass)))
    if not cols:
        return sp.csc_matrix((len(mass), 0)), None, None
    z = sp.hstack(cols).tocsc()
    nb = modes.null
    g = _solve_gram(modes, mass, (nb.T @ z.multiply(mass[:, None])).toarray())
    return z, nb, g


def _solve_gram(modes: FloppyModes, mass: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """(N^T M N)^-1 rhs for the null basis N (a small dense matrix: one row per mechanism)."""
    nb = modes.null
    gram = (nb.T @ nb.multiply(mass[:, None])).toarray()
    return np.linalg.solve(gram, rhs)


def null_part(modes: FloppyModes, mass: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The mass-orthogonal projection of ``v`` on the null basis."""
    nb = modes.null
    return nb @ _solve_gram(modes, mass, nb.T @ (mass * v))


def null_content(modes: FloppyModes, mass: np.ndarray, v: np.ndarray) -> float:
    """The share of ``v``'s mass norm along the null basis."""
    part = null_part(modes, mass, v)
    return float(np.sqrt(np.sum(mass * part**2) / np.sum(mass * v**2)))
