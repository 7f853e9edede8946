"""The viscous system C V = b of fix sinter/overdamped, built in Python from a state.

Independently of the C++, :func:`viscous_system` assembles the viscous matrix C of Eq. (1a,b)
and the sintering forces b of a layer of discs, with the masses that the m -> 0 limit of
explicit DEM weighs the mechanisms with. The fix solves C V = b by CG preconditioned with the
inverse mass matrix M^-1, so that its solution is mass-orthogonal to the mechanisms (the null
space of C); :mod:`sinternet.soft_modes.solvers` has that CG and a deflated one.

Examples
--------
Two equal copper discs with a neck: the sintering force pulls them together, and C has the
rigid motions of the pair (three) and its rolling mode (one) as its null space.

>>> import numpy as np
>>> x = np.array([[0.0, 0.0], [1.9e-6, 0.0]])
>>> s = viscous_system(x, np.full(2, 1e-6))
>>> len(s.i), int(np.sum(np.linalg.eigvalsh(s.C.toarray()) > 1e-12 * s.C.diagonal().max()))
(1, 2)
>>> bool(s.b[0] > 0 > s.b[3])
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from sinternet.geometry import contact_pairs
from sinternet.physics import COPPER, COPPER_DENSITY, Material, delta_b, sintering_force

INERTIA = 0.4  # the fix's default: I = 0.4 m R^2


@dataclass
class ViscousSystem:
    """C V = b for discs in the plane (entries vx, vy, omega_z per disc), with the masses.

    ``live``: the entries with a positive diagonal (the fix's unknowns); ``weights``: the
    fix's residual norm (1 for forces, 1 / R^2 for torques); ``force_scale``: the norm of the
    contacts' sintering forces (the fix's ``tol`` is relative to it); ``i, j, pins``: the
    discs and the pin (neck-plane centre) of every neck.
    """

    C: sp.csr_matrix
    b: np.ndarray
    mass: np.ndarray
    weights: np.ndarray
    live: np.ndarray
    force_scale: float
    i: np.ndarray
    j: np.ndarray
    pins: np.ndarray
    blocks: np.ndarray
    neck_dofs: np.ndarray
    lambda_max: float | None = None  # of M^-1 C, once largest_eigenvalue has run


def viscous_system(
    x: np.ndarray,
    radii: np.ndarray,
    material: Material = COPPER,
    amin: float = 0.01,
    density: float = COPPER_DENSITY,
    masses: np.ndarray | None = None,
) -> ViscousSystem:
    """C and b of Eq. (1a,b) at positions ``x``, with the fix's neck floor ``amin``.

    Per neck C gets c_n g_n g_n^T + c_t g_t g_t^T with g_n = (n, 0, -n, 0), g_t = (t, -l_i, -t,
    -l_j), t = z x n, and b gets -F_s g_n. Masses are LAMMPS's for atom_style sphere,
    rho 4/3 pi R^3.

    Parameters
    ----------
    x : ndarray, shape (n, 2)
        Disc centres, m.
    radii : ndarray, shape (n,)
        Disc radii, m.
    material : Material
        The law's data (default: Table 1 copper).
    amin : float
        The floor of the neck radius of the viscous terms, in R_p (the fix's default 0.01).
    density : float
        kg/m^3, for the masses.
    masses : ndarray, shape (n,), optional
        The discs' masses instead (a run's: ``sinternet run`` scales them, the same for
        every disc); the moments of inertia are 0.4 m R^2 either way, as the fix's.

    Returns
    -------
    ViscousSystem
    """
    contacts = contact_pairs(x, radii)  # the pairs with h > 0
    i, j, rp = contacts.i, contacts.j, contacts.r_p
    d = x[i] - x[j]
    r = np.hypot(d[:, 0], d[:, 1])
    n = d / r[:, None]
    zero = np.zeros(len(i))
    a2 = np.maximum(2.0 * contacts.h * rp, (amin * rp) ** 2)
    db = delta_b(material)
    cn = np.pi * a2**2 / (8.0 * db)
    ct = material.eta * np.pi * a2 * rp**2 / (8.0 * db)
    li = (r**2 + radii[i] ** 2 - radii[j] ** 2) / (2.0 * r)
    gn = np.stack([n[:, 0], n[:, 1], zero, -n[:, 0], -n[:, 1], zero], axis=1)
    gt = np.stack([-n[:, 1], n[:, 0], -li, n[:, 1], -n[:, 0], -(r - li)], axis=1)
    blocks = np.einsum("k,ka,kb->kab", cn, gn, gn) + np.einsum("k,ka,kb->kab", ct, gt, gt)
    dofs = np.stack([3 * i, 3 * i + 1, 3 * i + 2, 3 * j, 3 * j + 1, 3 * j + 2], axis=1)
    nd = 3 * len(x)
    C = neck_matrix(blocks, dofs, nd)
    fs = sintering_force(rp, material)
    b = np.bincount(dofs.ravel(), (-fs[:, None] * gn).ravel(), minlength=nd)
    m = density * 4.0 / 3.0 * np.pi * radii**3 if masses is None else np.asarray(masses, float)
    mass = np.stack([m, m, INERTIA * m * radii**2], axis=1).ravel()
    weights = np.stack([np.ones(len(x)), np.ones(len(x)), radii**-2.0], axis=1).ravel()
    live = C.diagonal() > 0.0
    pins = x[i] - li[:, None] * n
    scale = float(np.linalg.norm(fs))
    return ViscousSystem(C, b, mass, weights, live, scale, i, j, pins, blocks, dofs)


def neck_matrix(blocks: np.ndarray, dofs: np.ndarray, nd: int) -> sp.csr_matrix:
    """The sum of the necks' 6 x 6 blocks at their entries ``dofs`` (k, 6), as (nd, nd)."""
    rows = np.repeat(dofs[:, :, None], 6, axis=2)
    return sp.csr_matrix((blocks.ravel(), (rows.ravel(), rows.swapaxes(1, 2).ravel())), (nd, nd))


def rigid_motions(members: np.ndarray, x: np.ndarray, n: int, centre=None) -> sp.csr_matrix:
    """The three rigid motions of the discs ``members`` (translations x, y and the rotation
    about ``centre``, default their centroid, spins included) as columns of a (3n, 3)
    matrix."""
    dx = x[members] - (x[members].mean(axis=0) if centre is None else centre)
    k = len(members)
    rows = np.concatenate([3 * members, 3 * members + 1, 3 * members, 3 * members + 1])
    rows = np.concatenate([rows, 3 * members + 2])
    cols = np.repeat([0, 1, 2, 2, 2], k)
    vals = np.concatenate([np.ones(2 * k), -dx[:, 1], dx[:, 0], np.ones(k)])
    return sp.csr_matrix((vals, (rows, cols)), shape=(3 * n, 3))


def largest_eigenvalue(system: ViscousSystem, iterations: int = 40) -> float:
    """lambda_max of M^-1 C by power iteration (kept in ``system.lambda_max``)."""
    if system.lambda_max is not None:
        return system.lambda_max
    minv = np.where(system.live, 1.0 / system.mass, 0.0)
    v = np.random.default_rng(0).standard_normal(len(minv)) * system.live
    lam = 1.0
    for _ in range(iterations):
        v = minv * (system.C @ v)
        lam = float(np.linalg.norm(v))
        v /= lam
    system.lambda_max = lam
    return lam


def clusters(system: ViscousSystem, n: int) -> np.ndarray:
    """The label of every disc's cluster of touching discs."""
    touching = sp.csr_matrix((np.ones(len(system.i)), (system.i, system.j)), (n, n))
    return connected_components(touching, directed=False)[1]
