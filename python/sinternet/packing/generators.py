"""The generators: the random layer (quench at the area fraction) and the lattice patch."""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from ..errors import UserError
from .base import (
    BENCHMARK_CIRCLE_DIAMETER,
    BENCHMARK_N,
    BENCHMARK_RADIUS,
    DEFAULT_H0_OVER_R,
    DISTRIBUTIONS,
    MAX_POLYDISPERSITY,
    MAX_RANDOM_AREA_FRACTION,
    OVERLAP_BOUND,
    PAPER_CIRCLE_DIAMETER,
    PAPER_N,
    PAPER_RADIUS,
    Packing,
    _circle,
    _count,
    _h0,
    _positive,
    _seed,
    _spread,
    neck_targets,
    sample_radii,
)
from .relax import JAM_OVERLAP, necks, quench


# ---------------------------------------------------------------------------------------------
# Generators
# ---------------------------------------------------------------------------------------------
def random_packing(
    n: int = PAPER_N,
    radius: float = PAPER_RADIUS,
    circle_diameter: float | None = None,
    area_fraction: float | None = None,
    seed: int = 0,
    h0_over_R: float = DEFAULT_H0_OVER_R,
    polydispersity: float = 0.0,
    distribution: str = "lognormal",
    capture_gap_over_R: float | None = None,
    max_steps: int = 200_000,
    h0_spread: float | None = None,
) -> Packing:
    """A random, amorphous, connected layer of discs, every contact with a neck.

    See :mod:`sinternet.packing` for the method (athermal quench at the area fraction with an
    auxiliary polydispersity, then the true radii; neck relaxation; all by FIRE).  Defaults are the paper's layer: 500 equal discs of radius
    127 um in a circle of diameter 6.35 mm (area fraction 0.80), h0/R = 1e-3.

    Parameters
    ----------
    n : int
        Number of discs.
    radius : float
        Mean radius in m.
    circle_diameter : float, optional
        Diameter of the circle bounding the centres, in m; 6.35 mm when neither it nor
        ``area_fraction`` is given.
    area_fraction : float, optional
        Sum of disc areas over circle area (at most 0.84); sets the circle diameter instead.
    seed : int
        Seed of ``numpy.random.default_rng``: same seed, same packing (on one platform).
    h0_over_R : float
        Overlap of every contact in units of its reduced radius R_p (default 1e-3).
    polydispersity : float
        Relative standard deviation of the radii, 0 <= p <= 0.5 (default 0: equal discs).
    distribution : {"lognormal", "uniform"}
        Shape of the radius distribution when ``polydispersity > 0``.
    capture_gap_over_R : float, optional
        Surfaces closer than this (units of R_p) become contacts; default
        ``CAPTURE_OVER_H0 x h0_over_R`` (3 h0: the quench below jamming leaves many near
        contacts, and capturing them makes the layer one connected network).
    max_steps : int
        Cap on FIRE steps per minimisation.
    h0_spread : float, optional
        Spread ``S >= 1`` of the initial necks: the ratio of the largest to the smallest
        initial overlap.  Each contact's overlap h0_k / R_p is drawn log-uniformly in
        ``[h0 / sqrt(S), h0 sqrt(S)]`` (a fixed function of the pair and the seed; see
        :func:`neck_targets`).  None (default): every contact gets ``h0_over_R``.

    Returns
    -------
    Packing
        ``method="random"``; ``params`` records the generator settings, counters and timings.

    Raises
    ------
    UserError
        Bad sizes, counts, seeds or polydispersity, an area fraction above 0.84, or a layer
        that does not fit the circle.
    """
    t_start = time.perf_counter()
    n = _count(n)
    radius = _positive("the disc radius", radius)
    seed = _seed(seed)
    h0 = _h0(h0_over_R)
    spread = _spread(h0_spread, h0)
    poly = _polydispersity(polydispersity, distribution)
    if capture_gap_over_R is None:
        capture = CAPTURE_OVER_H0 * h0
    else:
        capture = _positive("the capture gap", capture_gap_over_R)

    rng = np.random.default_rng(seed)
    radii_si = sample_radii(n, radius, poly, distribution, rng)
    diameter = _circle(
        n,
        float(np.sum(radii_si**2)),
        float(radii_si.max()),
        circle_diameter,
        area_fraction,
        PAPER_CIRCLE_DIAMETER,
        MAX_RANDOM_AREA_FRACTION,
        "random",
    )

    # reduced units: lengths in the mean radius
    radii = radii_si / radius
    circle = 0.5 * diameter / radius
    info: dict[str, Any] = {}
    if n == 1:
        p = np.zeros((2, 1))
        wall = 0.0
    else:
        p, radii, radii_si, wall = _quench_and_necks(
            rng, radii, radii_si, circle, h0, spread, capture, max_steps, seed, info
        )
    _check_fits(p, radii, circle, diameter)
    packing = Packing(
        positions=p.T * radius,
        radii=radii_si,
        circle_diameter=diameter,
        seed=seed,
        method="random",
        h0_over_R=h0,
        params={
            "algorithm": "athermal quench at the area fraction (auxiliary polydispersity "
            f"{AUX_POLYDISPERSITY:g}, then the true radii), neck relaxation (FIRE)",
            "polydispersity": poly,
            "distribution": distribution if poly > 0 else "monodisperse",
            "capture_gap_over_R": capture,
            "h0_spread": spread,
            "wall_over_circle": wall / circle if n > 1 else 0.0,
            **info,
        },
    )
    _check_necks(packing)
    packing.params["seconds"] = time.perf_counter() - t_start
    return packing


def _check_fits(p: np.ndarray, radii: np.ndarray, circle: float, diameter: float) -> None:
    """UserError unless the quenched centres ``p`` (2, n; reduced units) fit the circle."""
    n = len(radii)
    reach = float(np.max(np.hypot(p[0], p[1])))
    if reach > circle:
        raise UserError(
            f"{n} discs do not fit a circle of diameter {diameter:g} m as a random layer "
            f"(area fraction {float(np.sum(radii**2)) / circle**2:.3f} is above the jamming "
            f"density reached, {float(np.sum(radii**2)) / reach**2:.3f})"
        )


def _polydispersity(polydispersity: Any, distribution: str) -> float:
    """The checked relative standard deviation of the radii (one-line errors)."""
    try:
        poly = float(polydispersity)
    except (TypeError, ValueError):
        raise UserError(f"polydispersity must be a number, got {polydispersity!r}") from None
    if not (0.0 <= poly <= MAX_POLYDISPERSITY):
        raise UserError(
            f"polydispersity (relative std of the radii) must be in [0, {MAX_POLYDISPERSITY:g}], "
            f"got {polydispersity!r}"
        )
    if distribution not in DISTRIBUTIONS:
        raise UserError(
            f"radius distribution must be one of {', '.join(DISTRIBUTIONS)}, got {distribution!r}"
        )
    return poly


def _quench_and_necks(rng, radii, radii_si, circle, h0, spread, capture, max_steps, seed, info):
    """Random centres inside the wall, the quench with auxiliary radii, then the necks.

    Reduced units (lengths in the mean radius). Returns the positions (2, n), the radii in
    both units in the new disc order, and the wall radius; ``info`` gets the counters.
    """
    n = len(radii)
    # the wall holds the centres one mean radius (and a margin for the necks' moves)
    # inside the circle: the discs fill it at the requested area fraction
    wall = max(circle - 1.0 - _WALL_MARGIN, 0.5 * circle)
    rho = wall * np.sqrt(rng.random(n))
    theta = 2.0 * np.pi * rng.random(n)
    p = np.stack((rho * np.cos(theta), rho * np.sin(theta)))
    # auxiliary radii of the first quench: polydisperse, same total area
    aux = radii * (1.0 + AUX_POLYDISPERSITY * math.sqrt(3.0) * (2.0 * rng.random(n) - 1.0))
    aux *= math.sqrt(float(np.sum(radii**2) / np.sum(aux**2)))
    # number the discs in strips of 4 radii: neighbours are close in memory (faster gathers)
    order = np.lexsort((p[0], np.floor(p[1] / 4.0)))
    p, radii, aux, radii_si = p[:, order], radii[order], aux[order], radii_si[order]
    t0 = time.perf_counter()
    h0_min = h0 if spread is None else h0 / math.sqrt(spread)
    p, wall, jam = quench(p, aux, radii, wall, JAM_OVERLAP * h0_min, max_steps)
    info.update(jam)
    info["jam_seconds"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    target = None if spread is None else (lambda pairs: neck_targets(pairs, n, h0, spread, seed))
    p, neck_info = necks(p, radii, h0, capture, max_steps, target)
    info.update(neck_info)
    info["neck_seconds"] = time.perf_counter() - t0
    return p, radii, radii_si, wall


#: Relative std of the auxiliary radii of the first quench (uniform law).
AUX_POLYDISPERSITY = 0.15
#: Default capture gap of the necks, in units of h0.
CAPTURE_OVER_H0 = 3.0
#: Gap (in mean radii) between the wall of the quench and the circle less one radius.
_WALL_MARGIN = 0.02


def _check_necks(packing: Packing) -> None:
    """Refuse to return a packing whose contacts do not all carry their chosen neck."""
    pairs, h, r_p = packing.contact_data()
    target = neck_targets(
        pairs, packing.n, packing.h0_over_R, packing.params.get("h0_spread"), packing.seed
    )
    x = h / r_p / target
    if len(x) and (x.min() < 1 - OVERLAP_BOUND or x.max() > 1 + OVERLAP_BOUND):
        raise UserError(
            f"could not relax the packing: contact overlaps span {x.min():.3g}..{x.max():.3g} "
            "times their initial neck h0"
        )


def regular_packing(
    n: int = BENCHMARK_N,
    radius: float = BENCHMARK_RADIUS,
    circle_diameter: float | None = None,
    h0_over_R: float = DEFAULT_H0_OVER_R,
    area_fraction: float | None = None,
) -> Packing:
    """The paper's regular benchmark (Fig. 1e): a patch of a triangular lattice.

    The ``n`` lattice sites closest to a lattice site, with neighbour spacing ``2R - h0 R``,
    shifted so that their centroid is at the circle centre.  Ties in the last, partly filled
    shell are broken deterministically: its sites sorted by polar angle (counter-clockwise from
    +x), every ``m/k``-th of them taken, so the patch stays nearly round.  Every
    nearest-neighbour pair overlaps by exactly ``h0 R``; next-nearest neighbours are far apart.

    Parameters
    ----------
    n : int
        Number of discs (default 50).
    radius : float
        Disc radius in m (default 40 um).
    circle_diameter : float, optional
        Circle bounding the centres, in m (default 640 um unless ``area_fraction`` is given).
    h0_over_R : float
        Overlap of each contact over R (default 1e-3).
    area_fraction : float, optional
        Sets the circle diameter instead of ``circle_diameter``.

    Returns
    -------
    Packing
        ``method="regular"``, ``seed=None``.

    Raises
    ------
    UserError
        Bad sizes or a circle too small for the lattice patch.
    """
    n = _count(n)
    radius = _positive("the disc radius", radius)
    h0 = _h0(h0_over_R)
    diameter = _circle(
        n,
        n * radius**2,
        radius,
        circle_diameter,
        area_fraction,
        BENCHMARK_CIRCLE_DIAMETER,
        math.pi / math.sqrt(12.0),
        "triangular-lattice",
    )
    spacing = 2.0 * radius - h0 * radius
    # enough lattice shells to hold n sites
    k = int(math.ceil(math.sqrt(n))) + 2
    a, b = np.meshgrid(np.arange(-k, k + 1), np.arange(-k, k + 1), indexing="ij")
    a, b = a.ravel(), b.ravel()
    # integer squared distance in units of spacing^2: |a e1 + b e2|^2 = a^2 + ab + b^2
    d2 = a * a + a * b + b * b
    ux = a + 0.5 * b
    uy = (math.sqrt(3.0) / 2.0) * b
    angle = np.mod(np.arctan2(uy, ux), 2.0 * np.pi)
    order = np.lexsort((np.round(angle, 12), d2))
    # whole shells first; the last, partly filled shell takes sites spread evenly in angle so
    # that the patch stays nearly centred (a contiguous arc would shift it)
    shell = d2[order[n - 1]]
    inner = order[d2[order] < shell]
    ring = order[d2[order] == shell]
    need = n - len(inner)
    picked = ring[(np.arange(need) * len(ring)) // need]
    order = np.concatenate((inner, picked))
    lattice = np.column_stack((ux[order], uy[order])) * spacing
    positions = lattice - lattice.mean(axis=0)
    packing = Packing(
        positions=positions,
        radii=np.full(n, radius),
        circle_diameter=diameter,
        seed=None,
        method="regular",
        h0_over_R=h0,
        params={
            "algorithm": "triangular lattice, n sites closest to a site, centroid centred",
            "spacing": spacing,
        },
    )
    reach = float(np.max(np.hypot(positions[:, 0], positions[:, 1])))
    if reach > packing.circle_radius:
        raise UserError(
            f"a circle of diameter {diameter:g} m is too small for {n} discs on a triangular "
            f"lattice (needs at least {2 * reach:.4g} m)"
        )
    return packing
