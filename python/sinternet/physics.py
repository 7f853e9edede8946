"""Material data and closed-form results of the Coble sintering law (one source of truth).

The contact law is Eq. (1a-c) of Wang & Chen (planar layer of copper particles):

.. math::

    N_s = \\frac{\\pi a^4}{8\\Delta_b}\\dot h - \\frac{9}{8}\\pi R_p\\gamma_s, \\qquad
    T_s = -\\eta\\frac{\\pi a^2 R_p^2}{8\\Delta_b}\\dot u, \\qquad
    \\Delta_b = \\frac{\\Omega\\,\\delta_b D_{0b}}{k T}\\exp\\left(-\\frac{Q_b}{R T}\\right)

with overlap ``h = R_i + R_j - r``, neck radius ``a = sqrt(2 h R_p)`` and
``R_p = 2 R_i R_j / (R_i + R_j)``.  ``N_s > 0`` is repulsive.  All quantities are SI.
"""

from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass
from importlib import resources

BOLTZMANN = 1.380649e-23  # J/K (exact, SI 2019)
GAS_CONSTANT = 8.314462618  # J/(mol K) (N_A k, exact)
COPPER_DENSITY = 8960.0  # kg/m^3

#: the keys of Eq. (1)'s material data, as named in ``pair_coeff`` and in in.sinter
MATERIAL_KEYS = ("temperature", "dDb0", "Qb", "gamma", "omega", "eta")


def in_sinter_material(text: str | None = None) -> dict[str, float]:
    """Table 1 copper as ``in.sinter`` states it: the one place its values are written.

    ``lmp -in in.sinter`` must read them without Python, so the input script is their source
    and :data:`COPPER` (and through it the config's defaults) is read from its
    ``variable NAME index VALUE`` lines.

    Parameters
    ----------
    text : str, optional
        The text of an input script (default: the ``in.sinter`` of the package).

    Returns
    -------
    dict
        One float per name of :data:`MATERIAL_KEYS`.

    Examples
    --------
    >>> in_sinter_material("variable gamma index 2.0\\nvariable eta index 0")["gamma"]
    Traceback (most recent call last):
    ...
    ValueError: in.sinter sets no index variable temperature
    >>> in_sinter_material()["temperature"]
    1300.0
    """
    if text is None:
        text = (resources.files("sinternet") / "in.sinter").read_text()
    found = dict(re.findall(r"^variable\s+(\w+)\s+index\s+(\S+)", text, flags=re.MULTILINE))
    out = {}
    for key in MATERIAL_KEYS:
        if key not in found:
            raise ValueError(f"in.sinter sets no index variable {key}")
        out[key] = float(found[key])
    return out


_TABLE1 = in_sinter_material()


@dataclass(frozen=True)
class Material:
    """Sintering parameters of the contact law (defaults: Table 1, copper, T = 1300 K, as
    ``in.sinter`` states them: :func:`in_sinter_material`).

    Attributes
    ----------
    temperature : float
        Sintering temperature T in K.
    dDb0 : float
        Grain-boundary thickness times diffusion prefactor, delta_b D_0b, in m^3/s.
    Qb : float
        Activation energy of grain-boundary diffusion in J/mol.
    gamma : float
        Surface energy gamma_s in J/m^2.
    omega : float
        Atomic volume Omega in m^3.
    eta : float
        Dimensionless tangential viscosity of Eq. (1b).
    """

    temperature: float = _TABLE1["temperature"]
    dDb0: float = _TABLE1["dDb0"]
    Qb: float = _TABLE1["Qb"]
    gamma: float = _TABLE1["gamma"]
    omega: float = _TABLE1["omega"]
    eta: float = _TABLE1["eta"]

    def pair_coeff_args(self) -> str:
        """The keyword/value list of ``pair_coeff * * ...`` for ``pair_style sinter/coble``."""
        return (
            f"temperature {self.temperature!r} dDb0 {self.dDb0!r} Qb {self.Qb!r} "
            f"gamma {self.gamma!r} omega {self.omega!r} eta {self.eta!r}"
        )

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


COPPER = Material()


def delta_b(m: Material = COPPER) -> float:
    """Delta_b = Omega delta_b D_b / (k T) in m^6/(J s), Eq. (1c)."""
    T = m.temperature
    return m.omega * m.dDb0 * math.exp(-m.Qb / (GAS_CONSTANT * T)) / (BOLTZMANN * T)


def reduced_radius(r_i: float, r_j: float) -> float:
    """R_p = 2 R_i R_j / (R_i + R_j) (equals R for equal particles)."""
    return 2.0 * r_i * r_j / (r_i + r_j)


def neck_radius(h: float, r_p: float) -> float:
    """Coble neck radius a = sqrt(2 h R_p)."""
    return math.sqrt(2.0 * h * r_p) if h > 0 else 0.0


def normal_viscosity(h: float, r_p: float, m: Material = COPPER) -> float:
    """Normal viscous coefficient c_n = pi a^4 / (8 Delta_b) in N s/m."""
    a = neck_radius(h, r_p)
    return math.pi * a**4 / (8.0 * delta_b(m))


def tangential_viscosity(h: float, r_p: float, m: Material = COPPER) -> float:
    """Tangential viscous coefficient c_t = eta pi a^2 R_p^2 / (8 Delta_b) in N s/m."""
    a = neck_radius(h, r_p)
    return m.eta * math.pi * a**2 * r_p**2 / (8.0 * delta_b(m))


def sintering_force(r_p: float, m: Material = COPPER) -> float:
    """Magnitude of the attractive sintering term, 9/8 pi R_p gamma_s, in N."""
    return 9.0 / 8.0 * math.pi * r_p * m.gamma


def two_particle_overlap(t, h0: float, r_p: float, m: Material = COPPER):
    """Inertia-free free sintering of two particles: h(t) = (h0^3 + 27 gamma Delta_b t/(4 R_p))^(1/3).

    ``t`` may be a float or a numpy array.
    """
    rate = 27.0 * m.gamma * delta_b(m) / (4.0 * r_p)
    return (h0**3 + rate * t) ** (1.0 / 3.0)


def explicit_stable_dt(mass: float, c_max: float, coordination: float) -> float:
    """Stability bound of explicit (velocity-Verlet) integration of the viscous law.

    A particle of mass ``m`` tied by ``z`` contacts of viscous coefficient up to ``c_max`` relaxes
    its velocity at rate ``z c_max / m``; the explicit update is stable (and non-oscillating up to
    the factor 2) for ``dt < 2 m / (z c_max)``.  For a pair in relative motion the effective mass
    is m/2 and the rate 2 c / m, which the same bound covers with z >= 2.

    Returns ``inf`` where there is no contact (``c_max == 0``).
    """
    z = max(coordination, 2.0)
    if c_max <= 0.0:
        return math.inf
    return 2.0 * mass / (z * c_max)


def mass_for_dt(dt: float, c_max: float, coordination: float, safety: float = 0.5) -> float:
    """The particle mass (mass scaling) that makes ``dt`` stable with a safety factor < 1."""
    z = max(coordination, 2.0)
    return z * c_max * dt / (2.0 * safety)
