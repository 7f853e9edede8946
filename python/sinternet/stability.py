"""The explicit stability bound of a state, from its geometry (the driver's guard).

Explicit DEM (velocity Verlet) of the viscous law Eq. (1) is stable for ``dt < 2 m / S_i`` with
``S_i = sum_j c_ij`` over the contacts of particle ``i`` (``c = max(c_n, 3.5 c_t)``: ``c_n = pi
a^4/(8 Delta_b)``; the tangential coefficient counts 3.5 times because rotation adds
``R^2/I = 2.5/m`` to each particle's inverse mass), i.e. :func:`physics.explicit_stable_dt` with
``c_max = S_i/z_i``.  The bound can be predicted at a later time by growing every neck with the
closed form :func:`physics.two_particle_overlap`; ``mass = "auto"`` picks the mass from that
prediction (:func:`auto_mass`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from sinternet import physics
from sinternet.errors import UserError
from sinternet.geometry import contact_pairs

#: Tangential viscous coefficient weight in the stability bound (see the module docstring).
TANGENTIAL_WEIGHT = 3.5


@dataclass
class Stiffness:
    """Viscous stiffness of a state and the explicit stability bound it implies.

    Attributes
    ----------
    dt_bound : float
        Largest stable time step (s) with the masses of the state (inf without contacts).
    particle : int
        Id of the particle that sets the bound (0 without contacts).
    coordination : int
        Its number of contacts.
    c_max : float
        Largest single-contact coefficient ``max(c_n, 3.5 c_t)`` (N s/m).
    stiffness : float
        ``S = sum_j c_ij`` of the limiting particle (N s/m).
    contacts : int
        Number of contacts (h > 0).
    mass_needed : float
        Mass (kg) for which ``dt`` equals ``safety`` times the bound (filled by the caller).
    """

    dt_bound: float
    particle: int
    coordination: int
    c_max: float
    stiffness: float
    contacts: int
    per_particle: np.ndarray  # S_i, for the mass that a given dt needs

    def mass_for(self, dt: float, safety: float = 1.0) -> float:
        """The uniform particle mass with which ``dt`` is ``safety`` times the bound."""
        if self.stiffness <= 0:
            return 0.0
        z = max(self.coordination, 1)
        return (
            physics.mass_for_dt(dt, self.stiffness / z, z, safety)
            if z >= 2
            else self.stiffness * dt / safety
        )

    def as_dict(self) -> dict[str, Any]:
        return {
            "dt_bound": _finite(self.dt_bound),
            "particle": self.particle,
            "coordination": self.coordination,
            "c_max": self.c_max,
            "stiffness": self.stiffness,
            "contacts": self.contacts,
        }


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def stiffness(
    positions: np.ndarray,
    radii: np.ndarray,
    masses: np.ndarray,
    ids: np.ndarray,
    material: physics.Material,
    amin: float = 0.0,
    grow_for: float = 0.0,
) -> Stiffness:
    """The explicit stability bound of a state (optionally after ``grow_for`` more seconds).

    Parameters
    ----------
    positions, radii, masses, ids
        Per-particle arrays (positions (N, 2 or 3)).
    material
        The contact law's material.
    amin
        Minimum neck radius / R_p of the viscous terms (pair_style ... amin).
    grow_for
        Predict the bound ``grow_for`` seconds later: every neck grows by the closed form of
        two-particle sintering, :func:`physics.two_particle_overlap`, from its present overlap.
    """
    contacts = contact_pairs(positions, radii)
    i, j, h, rp = contacts.i, contacts.j, contacts.h, contacts.r_p
    n = len(radii)
    if grow_for > 0 and len(h):
        h = physics.two_particle_overlap(grow_for, h, rp, material)
    a2 = np.maximum(2.0 * h * rp, (amin * rp) ** 2)
    db = physics.delta_b(material)
    cn = math.pi * a2 * a2 / (8.0 * db)
    ct = material.eta * math.pi * a2 * rp * rp / (8.0 * db)
    c = np.maximum(cn, TANGENTIAL_WEIGHT * ct)
    s = np.zeros(n)
    z = np.zeros(n, dtype=int)
    np.add.at(s, i, c)
    np.add.at(s, j, c)
    np.add.at(z, i, 1)
    np.add.at(z, j, 1)
    if not len(c):
        return Stiffness(math.inf, 0, 0, 0.0, 0.0, 0, s)
    # bound of particle k: explicit_stable_dt(m, S/z, z) = 2 m / S (z >= 2), m / S (z = 1)
    with np.errstate(divide="ignore"):
        bound = np.where(s > 0, np.where(z >= 2, 2.0, 1.0) * masses / s, np.inf)
    k = int(np.argmin(bound))
    return Stiffness(
        float(bound[k]), int(ids[k]), int(z[k]), float(c.max()), float(s[k]), int(len(c)), s
    )


def state_stiffness(
    state: dict, material: physics.Material, amin: float, grow_for: float = 0.0, masses=None
) -> Stiffness:
    """:func:`stiffness` of a state as ``Simulation.state()`` gives it (``x``, ``radius``,
    ``mass``, ``ids``); ``masses`` replaces its masses (e.g. unit masses)."""
    m = state["mass"] if masses is None else masses
    return stiffness(state["x"], state["radius"], m, state["ids"], material, amin, grow_for)


def auto_mass(stiff: Stiffness, dt: float, safety: float) -> float:
    """The mass scaling of ``mass = "auto"``: ``dt`` at ``safety`` x the bound, 2 digits up."""
    zs = np.where(stiff.per_particle > 0, 1.0, 0.0)
    if not zs.any():
        raise UserError('mass = "auto" needs contacts to size the mass; give run.mass in kg')
    m = stiff.mass_for(dt, safety)
    exponent = math.floor(math.log10(m)) - 1
    return math.ceil(m / 10**exponent) * 10**exponent


def end_of_stability(st0_positions, radii, masses, ids, material, amin, dt, t_now, t_end):
    """Largest end time (s) up to which the predicted bound stays above ``dt`` (bisection)."""

    def ok(t):
        return (
            stiffness(
                st0_positions, radii, masses, ids, material, amin, grow_for=t - t_now
            ).dt_bound
            >= dt
        )

    if not ok(t_now):
        return t_now
    lo, hi = t_now, t_end
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo
