"""The m -> 0 solution of C V = b by a sparse direct solve, with the null space made explicit.

CG, deflated or not, stops on the residual, and the residual cannot see an error along a
near-mechanism (its stiffness can be 1e-13 of the largest). A direct solve does not stop early:
its error along such a mode is the rounding times the condition number, 1e-3 at 1e-13.

C is singular: its null space is the three rigid motions of each cluster and the local
mechanisms (discs rolling on single necks, floppy groups). The m -> 0 limit of explicit DEM
picks the solution that is mass-orthogonal to all of them. :func:`direct_solve` gets it in
two moves:

1. a particular solution with some entries held at rest: the three of one disc of the rigid
   core B (that fixes the rigid motions of B's cluster), and in every floppy component
   (:mod:`sinternet.soft_modes.floppy`) as many as it has mechanisms, picked so that none of
   its mechanisms vanishes on all of them (pivoted QR). C over the other entries is then
   positive definite and as sparse as C, so SuperLU factorises it; the equations of the held
   entries hold too, since b has no part along a mechanism;
2. the mass-orthogonal projection off the whole null basis (local mechanisms and B's cluster's
   rigid motions), as the m -> 0 limit makes it.

The answer has one step of iterative refinement with the same factors; the change that a second
step makes is its uncertainty.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sl
import scipy.sparse.linalg as spl

from sinternet.errors import UserError
from sinternet.soft_modes.floppy import FloppyModes, null_part
from sinternet.soft_modes.viscous_system import ViscousSystem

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

    Notes
    -----
    The cost is that of one sparse LU of C: about N^1.5 for a planar layer (nested
    dissection), 1 s at 8 000 discs, with the floppy components' eigenproblems.
    """
    live = np.flatnonzero(system.live)
    keep = np.setdiff1d(live, _pinned_entries(system, modes, core))
    a = system.C.tocsc()[keep][:, keep]
    try:
        # positive definite: a symmetric ordering and no pivoting (1e6 / 7e6 entries of L + U
        # at 8 000 / 32 000 discs, against 3e6 / GBs with the default COLAMD)
        lu = spl.splu(
            a.tocsc(),
            permc_spec="MMD_AT_PLUS_A",
            diag_pivot_thresh=0.0,
            options={"SymmetricMode": True},
        )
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
    v, v2 = (u - null_part(modes, u) for u in (v1, refined(v1)))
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


def _pinned_entries(system: ViscousSystem, modes: FloppyModes, core: np.ndarray) -> np.ndarray:
    """The entries held at rest: the three of the core disc with the most necks (B's rigid
    motions), and per floppy component as many as it has mechanisms, picked by pivoted QR of
    its mechanisms so that none of them vanishes on all of them."""
    pinned = []
    if core.any():
        necks = np.bincount(np.concatenate([system.i, system.j]), minlength=len(core))
        disc = int(np.argmax(np.where(core, necks, -1)))
        entries = np.arange(3 * disc, 3 * disc + 3)
        pinned.append(entries[system.live[entries]])
    for dofs, vec in modes.null_parts:
        pivots = sl.qr(vec.T, mode="r", pivoting=True)[1]
        pinned.append(dofs[pivots[: vec.shape[1]]])
    return np.concatenate(pinned) if pinned else np.zeros(0, dtype=np.int64)
