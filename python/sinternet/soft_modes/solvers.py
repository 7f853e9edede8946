"""CG on the viscous system as the fix runs it, and two-level CG over a coarse space.

:func:`pcg` stops as fix sinter/overdamped stops (the weighted residual norm below ``tol``
times the contacts' sintering forces); :func:`mass_preconditioner` is the fix's M^-1;
:class:`TwoLevel` is a balancing preconditioner over a coarse space, which keeps the m -> 0
limit when the space is mass-orthogonal to the mechanisms (:mod:`sinternet.soft_modes.floppy`
builds such spaces from the soft modes of the floppy components); :class:`ShiftedFactor` is
the exact inverse of C + beta M, which keeps it for any beta. Like any CG it stops on the
residual, which does not see an error along a mode of stiffness 1e-13 of the largest
(:mod:`sinternet.soft_modes.direct`).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sl
import scipy.sparse as sp
import scipy.sparse.linalg as spl

from sinternet.soft_modes.viscous_system import ViscousSystem, largest_eigenvalue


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


class ShiftedFactor:
    """P = (C + beta M)^-1 by a sparse LU (SuperLU, symmetric ordering, no pivoting), beta =
    ``shift`` lambda_max(M^-1 C).

    It keeps the m -> 0 limit in exact arithmetic: (C + beta M) n = beta M n for every
    mechanism n, so P M n = n / beta, and CG from 0 stays mass-orthogonal to the mechanisms.
    In floating point the rounding of the residual along a mechanism is amplified by 1 /
    beta, so the solution's null part grows as 1 / ``shift`` (measured: 1e-8 of the mass norm
    at 1e-9, 3e-4 at 1e-14 on 8 000 discs). PC has eigenvalues lambda / (lambda + beta): the
    modes stiffer than beta are solved in a few iterations whatever N; a mode softer than
    beta is scaled down by lambda / beta and, like M^-1-CG, missed by a residual test.
    """

    def __init__(self, system: ViscousSystem, shift: float, diagonal: np.ndarray | None = None):
        """``diagonal``: what beta multiplies, per entry (default: the masses, M; anything
        else breaks the m -> 0 limit, which the tests show)."""
        self.idx = np.flatnonzero(system.live)
        lam = largest_eigenvalue(system)
        c = system.C.tocsc()[self.idx][:, self.idx]
        d = system.mass if diagonal is None else diagonal
        a = (c + sp.diags(shift * lam * d[self.idx])).tocsc()
        self.lu = spl.splu(
            a, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True}
        )
        self.nnz = int(self.lu.L.nnz + self.lu.U.nnz)

    def __call__(self, res: np.ndarray) -> np.ndarray:
        out = np.zeros_like(res)
        out[self.idx] = self.lu.solve(res[self.idx])
        return out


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
