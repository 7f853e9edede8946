"""The m -> 0 solution of C V = b by a sparse direct solve, with the null space made explicit.

CG, deflated or not, stops on the residual, and the residual cannot see an error along a
near-mechanism (its stiffness can be 1e-13 of the largest). A direct solve does not stop early:
its error along such a mode is the rounding times the condition number, 1e-3 at 1e-13.

C is singular: its null space is the three rigid motions of each cluster and the local
mechanisms (discs rolling on single necks, floppy groups). The m -> 0 limit of explicit DEM
picks the solution that is mass-orthogonal to all of them. :func:`direct_solve` gets it in
two moves:

1. a particular solution: one disc of the rigid core B is held at rest (that fixes the rigid
   motions of B's cluster), and every local mechanism n_k (each lives on its floppy component,
   :mod:`sinternet.soft_modes.floppy`) is penalised by sigma (n_k^T M v)^2. The matrix
   C + sigma M N (N^T M N)^-1 N^T M is sparse (the Gram matrix is block-diagonal by
   component), and positive definite on the other entries, so SuperLU factorises it. Its
   solution has N^T M v = 0 and meets C v = b: b has no part along a mechanism;
2. the mass-orthogonal projection off the whole null basis (local mechanisms and B's cluster's
   rigid motions), as the m -> 0 limit makes it.

The answer has one step of iterative refinement with the same factors; the change that a second
step makes is its uncertainty.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spl

from sinternet.errors import UserError
from sinternet.soft_modes.floppy import FloppyModes, null_part
from sinternet.soft_modes.viscous_system import ViscousSystem, largest_eigenvalue

#: the penalty of the local mechanisms, in lambda_max(M^-1 C) (any value of the order of the
#: stiff modes keeps the factorised matrix well conditioned along them)
PENALTY = 1e-3
#: the direct solution must meet C v = b to this share of ||b|| (else a mechanism was missed)
RESIDUAL_LIMIT = 1e-6


@dataclass
class DirectSolution:
    """The m -> 0 solution (refined once) and the change that a second refinement makes."""

    v: np.ndarray
    refinement: float  # ||dv||_M / ||v||_M of the second refinement step
    residual: float  # ||C v - b|| / ||b||


def direct_solve(system: ViscousSystem, modes: FloppyModes, core: np.ndarray) -> DirectSolution:
    """C V = b, mass-orthogonal to the null basis of ``modes``, by SuperLU.

    Parameters
    ----------
    system : ViscousSystem
    modes : FloppyModes
        From :func:`~sinternet.soft_modes.floppy.floppy_modes` with the same rigid sets.
    core : ndarray of bool, shape (n,)
        The rigid core B that ``modes`` held fixed.

    Returns
    -------
    DirectSolution

    Raises
    ------
    UserError
        The factorised matrix is singular or the solution does not meet C v = b: the null
        basis misses a mechanism.
    """
    live = np.flatnonzero(system.live)
    pinned = _pinned_entries(system, core)
    keep = np.setdiff1d(live, pinned)
    a = (system.C + _penalty(system, modes)).tocsc()[keep][:, keep]
    try:
        lu = spl.splu(a.tocsc())
    except RuntimeError as exc:  # "Factor is exactly singular"
        raise UserError(
            f"check-solve: the direct solve failed ({exc}): a mechanism was missed"
        ) from None

    def refined(v: np.ndarray) -> np.ndarray:
        dv = np.zeros_like(v)
        dv[keep] = lu.solve((system.b - system.C @ v)[keep])
        return v + dv

    # the answer has one step of iterative refinement; the second step's change is its error
    v1 = refined(np.zeros(len(system.b)))
    v1 = refined(v1)
    v, v2 = (u - null_part(modes, system.mass, u) for u in (v1, refined(v1)))
    dv = v2 - v
    m = system.mass
    bnorm = float(np.linalg.norm(system.b))
    residual = float(np.linalg.norm(system.C @ v - system.b)) / bnorm if bnorm > 0 else 0.0
    if not np.all(np.isfinite(v)) or residual > RESIDUAL_LIMIT:
        raise UserError(
            f"check-solve: the direct solve leaves a residual {residual:.2g} of the forces: "
            "a mechanism was missed"
        )
    norm = float(np.sqrt(np.sum(m * v**2)))
    refinement = float(np.sqrt(np.sum(m * dv**2))) / norm if norm > 0 else 0.0
    return DirectSolution(v, refinement, residual)


def _pinned_entries(system: ViscousSystem, core: np.ndarray) -> np.ndarray:
    """The live entries of the core disc with the most necks (held at rest)."""
    if not core.any():
        return np.zeros(0, dtype=np.int64)
    necks = np.bincount(np.concatenate([system.i, system.j]), minlength=len(core))
    disc = int(np.argmax(np.where(core, necks, -1)))
    entries = np.arange(3 * disc, 3 * disc + 3)
    return entries[system.live[entries]]


def _penalty(system: ViscousSystem, modes: FloppyModes) -> sp.csr_matrix:
    """sigma M N (N^T M N)^-1 N^T M over the local mechanisms N (block-diagonal Gram)."""
    nb = modes.null[:, : modes.null.shape[1] - 3].tocsc()  # the last three: rigid motions
    nd = len(system.b)
    if nb.shape[1] == 0:
        return sp.csr_matrix((nd, nd))
    mn = sp.csc_matrix(nb.multiply(system.mass[:, None]))
    gram = (nb.T @ mn).tocsc()
    # the Gram matrix is block-diagonal: its inverse stays as sparse as its blocks
    ginv = (
        sp.csc_matrix(spl.inv(gram)) if gram.shape[0] > 1 else sp.csc_matrix(1.0 / gram.toarray())
    )
    sigma = PENALTY * largest_eigenvalue(system)
    return sp.csr_matrix(sigma * (mn @ ginv @ mn.T))
