"""The inertial scales of a new contact in the three-disc case of study ``transient``.

With c_n = kappa h^2 (kappa = pi R_p^2 / (2 Delta_b), the Coble neck a^2 = 2 h R_p) and mu the
effective mass of the closing mode, the new contact obeys mu h'' + kappa h^2 h' = F_s from
h = h' = 0.  It has one time and one length scale,

    T = (mu^3 / (kappa F_s^2))^(1/5),    H = F_s T^2 / mu,

and in y = h/H, tau = t/T it is y'' + y^2 y' = 1, i.e. y' + y^3/3 = tau: N_s / F_s = -y''.
The inertia-free solution is y = (3 tau)^(1/3) (the closed form h^3 = 27 gamma Delta_b t /
(4 R_p)).  So the force swings from -F_s through zero to a repulsive peak and decays on T ∝
m^(3/5), and the overlap lags the inertia-free one by ~H ∝ m^(1/5), whatever dt (as long as
dt is stable and << T).  :func:`universal_transient` solves the dimensionless problem;
:func:`inertial_scales` computes T and H for a mass (mu: discs 1 and 3 roll on disc 2,
``mu = (1 + I/(m R^2)) m / (2 cos^2 theta)``, theta the angle between the rolling direction
and the line 1-3), together with the floor time m / (2 c_n(amin)) that the naive estimate
would give.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sinternet import physics
from sinternet.physics import COPPER, Material
from sinternet_studies.common import AMIN

#: The three-disc case: radius (m), initial overlap of the two necks and gap of discs 1-3 (/R).
TRANSIENT_RADIUS = 40e-6
TRANSIENT_H0_OVER_R = 1e-3
TRANSIENT_GAP_OVER_R = 5e-3
#: Moment of inertia factor of ``fix nve/sphere`` (I = 0.4 m R^2).
INERTIA = 0.4


def three_discs(
    radius: float = TRANSIENT_RADIUS,
    h0_over_R: float = TRANSIENT_H0_OVER_R,
    gap_over_R: float = TRANSIENT_GAP_OVER_R,
) -> tuple[np.ndarray, np.ndarray]:
    """Discs 1-2-3 with two necks of overlap ``h0`` and a gap between discs 1 and 3.

    Parameters
    ----------
    radius : float
        Disc radius R (m).
    h0_over_R, gap_over_R : float
        Overlap of the necks 1-2 and 2-3, and the gap of 1-3, in units of R.

    Returns
    -------
    x : numpy.ndarray
        (3, 2) centres (disc 2 at the origin, 1 and 3 below it, symmetric).
    radii : numpy.ndarray
        (3,) radii.
    """
    d = 2 * radius - h0_over_R * radius
    half = math.asin((2 * radius + gap_over_R * radius) / (2 * d))
    x = np.array(
        [
            [-d * math.sin(half), -d * math.cos(half)],
            [0.0, 0.0],
            [d * math.sin(half), -d * math.cos(half)],
        ]
    )
    return x, np.full(3, radius)


def closing_mode_mass(x: np.ndarray, mass: float, inertia: float = INERTIA) -> float:
    """Effective mass of the closing mode of h13 when discs 1 and 3 roll on an anchored disc 2.

    Disc 1 moves perpendicular to the line 1-2 (the old neck does not let it approach 2) with
    speed v and rolls (spin v/R); by symmetry dh13/dt = 2 v cos(theta), theta the angle between
    that direction and the line 1-3.  Kinetic energy 2 (1 + I/(m R^2)) m v^2 / 2 = mu h13'^2 / 2
    gives ``mu = (1 + inertia) m / (2 cos^2 theta)``.

    Parameters
    ----------
    x : numpy.ndarray
        (3, 2) centres.
    mass : float
        Disc mass (kg).
    inertia : float
        I / (m R^2).

    Returns
    -------
    float
        mu in kg.
    """
    n12 = (x[0] - x[1]) / np.linalg.norm(x[0] - x[1])
    e = np.array([-n12[1], n12[0]])
    n13 = (x[0] - x[2]) / np.linalg.norm(x[0] - x[2])
    cos = abs(float(e @ n13))
    return (1.0 + inertia) * mass / (2.0 * cos**2)


def inertial_scales(
    mu: float, radius: float = TRANSIENT_RADIUS, amin: float = AMIN, m: Material = COPPER
) -> dict[str, float]:
    """Time and length scales of a new contact of effective mass ``mu``.

    Parameters
    ----------
    mu : float
        Effective mass of the closing mode (kg).
    radius : float
        R_p of the new contact (m).
    amin : float
        Minimum neck radius / R_p of the viscous terms.
    m : Material

    Returns
    -------
    dict
        ``T`` = (mu^3 / (kappa F_s^2))^(1/5) (s) and ``H`` = F_s T^2 / mu (m) of the
        self-similar problem mu h'' + kappa h^2 h' = F_s; ``kappa`` = pi R_p^2 / (2 Delta_b);
        ``F_s``; ``tau_floor`` = mu / c_n(amin), the relaxation time of the neck at the amin
        floor (the naive estimate m / c(amin)).
    """
    fs = physics.sintering_force(radius, m)
    kappa = math.pi * radius**2 / (2.0 * physics.delta_b(m))
    T = (mu**3 / (kappa * fs**2)) ** 0.2
    c_floor = physics.normal_viscosity(0.5 * amin**2 * radius, radius, m)
    return {
        "mu": mu,
        "kappa": kappa,
        "F_s": fs,
        "T": T,
        "H": fs * T**2 / mu,
        "tau_floor": mu / c_floor,
        "c_floor": c_floor,
    }


def universal_transient(tau_max: float = 40.0) -> dict[str, Any]:
    """The dimensionless new-contact problem y'' + y^2 y' = 1, y(0) = y'(0) = 0.

    Parameters
    ----------
    tau_max : float
        End of the solution (units of T).

    Returns
    -------
    dict
        ``tau``, ``y``, ``N`` (= N_s / F_s = -y'') and ``y_qs`` (= (3 tau)^(1/3), the
        inertia-free solution) on a grid; ``tau_release`` (N crosses zero: the neck stops
        accelerating), ``N_peak`` and ``tau_peak`` (the repulsive overshoot), ``tau_decay``
        (peak to peak/e), ``lag_max`` (max of y_qs - y) and ``sign_changes`` of N.
    """
    from scipy.integrate import solve_ivp

    sol = solve_ivp(
        lambda t, u: [u[1], 1.0 - u[0] ** 2 * u[1]],
        (0.0, tau_max),
        [0.0, 0.0],
        rtol=1e-10,
        atol=1e-12,
        dense_output=True,
    )
    tau = np.unique(
        np.concatenate([np.linspace(0.0, 10.0, 20001), np.geomspace(10.0, tau_max, 2000)])
    )
    y, yp = sol.sol(tau)
    N = y**2 * yp - 1.0
    y_qs = np.cbrt(3.0 * tau)
    k = int(np.argmax(N))
    release = tau[np.argmax(N >= 0.0)]
    after = np.flatnonzero((tau > tau[k]) & (N <= N[k] / math.e))
    return {
        "tau": tau,
        "y": y,
        "N": N,
        "y_qs": y_qs,
        "tau_release": float(release),
        "N_peak": float(N[k]),
        "tau_peak": float(tau[k]),
        "tau_decay": float(tau[after[0]] - tau[k]) if len(after) else float("nan"),
        "lag_max": float(np.max(y_qs - y)),
        "sign_changes": sign_changes(N),
    }


def sign_changes(N: np.ndarray, floor: float = 1e-6) -> int:
    """Sign changes of a sequence, ignoring values within ``floor`` of zero."""
    s = np.sign(np.where(np.abs(N) > floor, N, 0.0))
    s = s[s != 0]
    return int(np.sum(s[1:] != s[:-1]))
