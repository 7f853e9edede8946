"""CG on the viscous system as the fix runs it, and two-level CG over a coarse space.

:func:`pcg` stops as fix sinter/overdamped stops (the weighted residual norm below ``tol``
times the contacts' sintering forces); :func:`mass_preconditioner` is the fix's M^-1;
:class:`TwoLevel` is a balancing preconditioner over a coarse space, which keeps the m -> 0
limit when the space is mass-orthogonal to the mechanisms (:mod:`sinternet.soft_modes.floppy`
builds such spaces from the soft modes of the floppy components). Like any CG it stops on the
residual, which does not see an error along a mode of stiffness 1e-13 of the largest
(:mod:`sinternet.soft_modes.direct`).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sl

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
