"""The mechanisms and near-mechanisms of a layer, found locally (study ``coarse_space_study``).

Hold the largest rigid set B of :mod:`sinternet_studies.rigid_sets` fixed. The other discs
fall into small connected components (the *floppy components*). Every mechanism of the layer
is then a rigid motion of B's cluster plus mechanisms of the single components with B (and
every other component) fixed: a mechanism vanishes on B after its rigid part is taken off, and
the components do not touch one another. So the null space of C comes from dense eigenproblems
C_F v = lambda M_F v, one per component, with its zero modes as the local mechanisms. Their
smallest nonzero modes are the near-mechanisms that CG at a practical tolerance misses
(doc/findings.md, "near-mechanisms at the rim").

:func:`soft_space` turns those modes into a coarse space for :class:`coarse_space.TwoLevel`:
made mass-orthogonal to the whole null space, so they keep the m -> 0 limit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sl
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from sinternet_studies import coarse_space as cs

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
    null: np.ndarray  # (3n, k): the local mechanisms and the rigid motions of B's cluster


def floppy_modes(
    system: cs.ViscousSystem, x: np.ndarray, labels: np.ndarray, rings: int = 0
) -> FloppyModes:
    """Solve the local eigenproblem of every floppy component (B = the largest label set).

    Parameters
    ----------
    system : coarse_space.ViscousSystem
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
    lmax = cs.largest_eigenvalue(system)
    touching = sp.csr_matrix((np.ones(len(system.i)), (system.i, system.j)), (n, n))
    touching = touching + touching.T
    values, vectors, null = [], [], []
    for c in np.unique(comp[free]):
        members = (comp == c) & free
        dofs, lam, vec = _local_eigen(system, members)
        if len(dofs) == 0:
            continue
        for k in np.flatnonzero(lam / lmax < NULL_SHARE):
            col = np.zeros(3 * n)
            col[dofs] = vec[:, k]
            null.append(col)
        for _ in range(rings):
            members = members | (touching @ members.astype(float) > 0)
        if rings:
            dofs, lam, vec = _local_eigen(system, members)
        values.append(lam / lmax)
        vectors.append((dofs, vec))
    # the rigid motions of the cluster of touching discs that holds B
    cluster = cs.clusters(system, n)
    members = np.flatnonzero(cluster == cluster[np.flatnonzero(core)[0]])
    rigid = cs.rigid_motions(members, x, n).toarray()
    basis = np.column_stack(null + [rigid[:, k] for k in range(3)])
    sizes = np.bincount(comp[free])
    return FloppyModes(len(values), int(sizes.max()), values, vectors, basis)


def _local_eigen(system: cs.ViscousSystem, members: np.ndarray):
    """C_F v = lambda M_F v over the live entries of the discs ``members`` (a mask), every
    other disc held fixed."""
    disc = np.flatnonzero(members)
    dofs = np.sort(np.concatenate([3 * disc, 3 * disc + 1, 3 * disc + 2]))
    dofs = dofs[system.live[dofs]]
    if len(dofs) == 0:
        return dofs, np.zeros(0), np.zeros((0, 0))
    lam, vec = sl.eigh(system.C[dofs][:, dofs].toarray(), np.diag(system.mass[dofs]))
    return dofs, lam, vec


def soft_space(modes: FloppyModes, mass: np.ndarray, below: float) -> sp.csr_matrix:
    """The local modes with eigenvalues from NULL_SHARE up to ``below`` (over lambda_max),
    made mass-orthogonal to the null basis: a coarse space that keeps the m -> 0 limit."""
    cols = []
    for lam, (dofs, vec) in zip(modes.values, modes.vectors):
        for k in np.flatnonzero((lam >= NULL_SHARE) & (lam < below)):
            col = np.zeros(len(mass))
            col[dofs] = vec[:, k]
            cols.append(col)
    if not cols:
        return sp.csr_matrix((len(mass), 0))
    z = np.column_stack(cols)
    nb = modes.null
    gram = nb.T @ (mass[:, None] * nb)
    z = z - nb @ np.linalg.solve(gram, nb.T @ (mass[:, None] * z))
    return sp.csr_matrix(z)


def null_content(modes: FloppyModes, mass: np.ndarray, v: np.ndarray) -> float:
    """The share of ``v``'s mass norm along the null basis."""
    nb = modes.null
    part = nb @ np.linalg.solve(nb.T @ (mass[:, None] * nb), nb.T @ (mass * v))
    return float(np.sqrt(np.sum(mass * part**2) / np.sum(mass * v**2)))
