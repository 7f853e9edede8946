"""Initial packings of discs in a plane: the paper's random layer and its regular benchmark.

Two generators, both returning a :class:`Packing` in SI units with the circle centred at the
origin:

``random_packing``
    A dense, mechanically connected random layer (the paper's 500 copper discs, R = 127 um, in a
    circle of diameter 6.35 mm, area fraction 0.80).  Method, in reduced units (lengths in the
    mean radius, harmonic stiffness 1, unit masses), every minimisation by FIRE
    (Bitzek et al., PRL 97, 170201, 2006) on a Verlet list built with ``scipy.spatial.cKDTree``:

    1. *Quench.*  Centres drawn uniformly (seeded ``numpy`` generator) inside a soft circular
       wall on the centres, far above jamming (disc area / (wall + R)^2 = 1), and the harmonic
       overlap energy ``sum 1/2 (R_i + R_j - r)^2`` minimised: the infinite-temperature quench of
       soft discs of O'Hern et al. (PRE 68, 011306, 2003).
    2. *Decompression to jamming.*  The wall and the centres are expanded affinely in steps,
       each minimised loosely (a finite-rate decompression, which limits the local ordering of
       equal discs), until the mean overlap is below 0.2 h0: the layer is then just at its
       jamming point -- one rigid, connected, near-isostatic contact network (mean coordination
       about 4) plus a few rattlers.  Its local area fraction is that of random jamming (about
       0.84), so below it the layer fills slightly less than the circle (for the paper's case
       the outermost disc edge is at 0.98 D/2); the summary reports this layer radius.
    3. *Necks.*  The wall is removed.  Every pair whose surfaces are closer than
       ``capture_gap_over_R`` x R_p (default h0/R; overlapping pairs included) becomes a
       contact: a harmonic spring of rest distance ``R_i + R_j - h0 R_p``; other pairs only
       repel.  The springs are relaxed (force tolerance 1e-3 h0) in rounds: pairs that come
       within the capture gap are added; the few springs that over-constrained loops stretch
       below 0.6 h0 (or that sit next to one squeezed above 1.4 h0) are released and their
       discs kept a capture gap apart.  Hence every contact ends with overlap ``h = h0 R_p``
       within the documented bound ``[0.5, 1.5] h0 R_p`` (typically +-15 %; neck radius
       ``a0 = sqrt(2 h0 R_p)``, none vanishing), and every other pair has a surface gap of at
       least the capture gap.  A packing violating the bound is refused, never returned.

    The circle bounds the disc *centres* (the paper places the particle positions at random in
    the circle); the paper's 500-disc layer also lies entirely inside it.  The area fraction is
    ``sum pi R_i^2 / (pi D^2 / 4)``, exactly as requested; requests above
    :data:`MAX_RANDOM_AREA_FRACTION` (0.84, random jamming of discs) are refused.  Equal discs
    crystallise locally; :attr:`Packing.six_coordinated_fraction` reports how much.

``regular_packing``
    The paper's regular benchmark (Fig. 1e): the ``n`` sites of a triangular lattice of spacing
    ``2R - h0`` closest to a lattice site (ties in the last shell spread evenly in angle),
    shifted so that the centroid is at the circle centre.  Every nearest-neighbour pair overlaps by exactly ``h0``.

:func:`write_data` / :func:`read_data` write and read a LAMMPS data file (``atom_style sphere``,
SI units, 2D) whose first line carries the packing's metadata as JSON, so a file round-trips
exactly; :func:`write_metadata` writes the figures of the packing as JSON.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .errors import UserError
from .physics import COPPER_DENSITY

#: Default initial overlap of a contact, h0 / R_p (neck a0 = sqrt(2 h0 R_p) = 0.045 R_p).
DEFAULT_H0_OVER_R = 1e-3
#: Densest area fraction the random method reaches (random close packing of discs, ~0.84).
MAX_RANDOM_AREA_FRACTION = 0.84
#: Largest relative standard deviation of the radii accepted.
MAX_POLYDISPERSITY = 0.5
#: Every contact's overlap lies within (1 +- OVERLAP_BOUND) h0 R_p, else the packing fails.
OVERLAP_BOUND = 0.5
#: Largest initial neck accepted, h0 / R (beyond it the Coble neck is no longer "small").
MAX_H0_OVER_R = 0.1
DISTRIBUTIONS = ("lognormal", "uniform")

# Paper values (Wang & Chen, sections 2 and 3).
PAPER_N = 500
PAPER_RADIUS = 127e-6
PAPER_CIRCLE_DIAMETER = 6.35e-3
BENCHMARK_N = 50
BENCHMARK_RADIUS = 40e-6
BENCHMARK_CIRCLE_DIAMETER = 640e-6


@dataclass
class Packing:
    """Discs in a plane, inside a circle centred at the origin (SI units).

    Attributes
    ----------
    positions : numpy.ndarray
        Centres, shape (N, 2), float64, in m.
    radii : numpy.ndarray
        Radii, shape (N,), float64, in m.
    circle_diameter : float
        Diameter of the circle that bounds the disc centres, in m.
    seed : int or None
        Seed of the random generator (None for deterministic packings).
    method : str
        ``"random"`` or ``"regular"`` (or what a data file says).
    h0_over_R : float
        Initial overlap of a contact in units of its reduced radius R_p.
    params : dict
        Generator details (polydispersity, capture gap, iterations, wall time, ...).
    """

    positions: np.ndarray
    radii: np.ndarray
    circle_diameter: float
    seed: int | None
    method: str
    h0_over_R: float
    params: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.positions = np.ascontiguousarray(self.positions, dtype=np.float64).reshape(-1, 2)
        self.radii = np.ascontiguousarray(self.radii, dtype=np.float64).reshape(-1)
        if len(self.radii) != len(self.positions):
            raise ValueError("positions and radii have different lengths")

    # --- basic figures -----------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of discs N."""
        return len(self.radii)

    @property
    def circle_radius(self) -> float:
        """Radius of the bounding circle in m."""
        return 0.5 * self.circle_diameter

    @property
    def area_fraction(self) -> float:
        """Sum of disc areas over the circle area."""
        return float(np.sum(self.radii**2) / self.circle_radius**2)

    @property
    def layer_radius(self) -> float:
        """Largest distance of a disc edge from the centre, in m."""
        if self.n == 0:
            return 0.0
        return float(np.max(np.hypot(self.positions[:, 0], self.positions[:, 1]) + self.radii))

    @property
    def inside_fraction(self) -> float:
        """Fraction of discs lying entirely inside the circle."""
        reach = np.hypot(self.positions[:, 0], self.positions[:, 1]) + self.radii
        return float(np.mean(reach <= self.circle_radius * (1 + 1e-12)))

    # --- contacts ----------------------------------------------------------------------------
    def contact_data(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Contacts with their overlap and reduced radius.

        Returns
        -------
        pairs : numpy.ndarray
            (M, 2) int64 index pairs i < j with ``h = R_i + R_j - r > 0``, sorted.
        h : numpy.ndarray
            (M,) overlaps in m.
        r_p : numpy.ndarray
            (M,) reduced radii ``2 R_i R_j / (R_i + R_j)`` in m.
        """
        if self.n < 2:
            return np.empty((0, 2), np.int64), np.empty(0), np.empty(0)
        tree = cKDTree(self.positions)
        pairs = tree.query_pairs(2.0 * float(self.radii.max()), output_type="ndarray")
        pairs = pairs.astype(np.int64).reshape(-1, 2)
        ri, rj = self.radii[pairs[:, 0]], self.radii[pairs[:, 1]]
        dist = np.linalg.norm(self.positions[pairs[:, 1]] - self.positions[pairs[:, 0]], axis=1)
        h = ri + rj - dist
        keep = h > 0
        pairs, h, ri, rj = pairs[keep], h[keep], ri[keep], rj[keep]
        order = np.lexsort((pairs[:, 1], pairs[:, 0]))
        return pairs[order], h[order], (2 * ri * rj / (ri + rj))[order]

    def contacts(self) -> np.ndarray:
        """Index pairs (M, 2), i < j, of the discs that overlap (``h > 0``)."""
        return self.contact_data()[0]

    def contact_counts(self) -> np.ndarray:
        """Number of contacts of each disc, shape (N,)."""
        pairs = self.contacts()
        return np.bincount(pairs.ravel(), minlength=self.n)

    @property
    def coordination(self) -> float:
        """Mean number of contacts per disc, 2M / N."""
        return 2.0 * len(self.contacts()) / self.n if self.n else 0.0

    @property
    def six_coordinated_fraction(self) -> float:
        """Fraction of discs with six contacts or more (local triangular crystal)."""
        return float(np.mean(self.contact_counts() >= 6)) if self.n else 0.0

    @property
    def rattler_fraction(self) -> float:
        """Fraction of discs without any contact."""
        return float(np.mean(self.contact_counts() == 0)) if self.n else 0.0

    def cluster_sizes(self) -> np.ndarray:
        """Sizes of the connected components of the contact network, largest first."""
        pairs = self.contacts()
        graph = coo_matrix(
            (np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(self.n, self.n)
        )
        _, labels = connected_components(graph, directed=False)
        return np.sort(np.bincount(labels))[::-1]

    @property
    def largest_cluster_fraction(self) -> float:
        """Fraction of the discs in the largest connected cluster of contacts."""
        return float(self.cluster_sizes()[0] / self.n) if self.n else 0.0

    def triangle_count(self) -> int:
        """Number of contact triangles (3-cycles) of the contact network."""
        pairs = self.contacts()
        adj = coo_matrix(
            (np.ones(2 * len(pairs)), (pairs.ravel("F"), pairs[:, ::-1].ravel("F"))),
            shape=(self.n, self.n),
        ).tocsr()
        return int(round((adj @ adj).multiply(adj).sum() / 6))

    def _overlaps_over_rp(self) -> np.ndarray:
        _, h, r_p = self.contact_data()
        return h / r_p

    @property
    def max_overlap_over_Rp(self) -> float:
        """Largest contact overlap h / R_p (nan without contacts)."""
        x = self._overlaps_over_rp()
        return float(x.max()) if len(x) else math.nan

    @property
    def min_overlap_over_Rp(self) -> float:
        """Smallest contact overlap h / R_p (nan without contacts)."""
        x = self._overlaps_over_rp()
        return float(x.min()) if len(x) else math.nan

    def min_gap_over_Rp(self) -> float:
        """Smallest surface gap ``(r - R_i - R_j) / R_p`` among pairs that do not touch."""
        if self.n < 2:
            return math.nan
        tree = cKDTree(self.positions)
        pairs = tree.query_pairs(4.0 * float(self.radii.max()), output_type="ndarray")
        ri, rj = self.radii[pairs[:, 0]], self.radii[pairs[:, 1]]
        dist = np.linalg.norm(self.positions[pairs[:, 1]] - self.positions[pairs[:, 0]], axis=1)
        gap = (dist - ri - rj) / (2 * ri * rj / (ri + rj))
        gap = gap[gap >= 0]
        return float(gap.min()) if len(gap) else math.nan

    def stats(self) -> dict[str, Any]:
        """The figures of the packing, JSON-ready (nan becomes None)."""
        pairs, h, r_p = self.contact_data()
        counts = np.bincount(pairs.ravel(), minlength=self.n)
        sizes = self.cluster_sizes()
        x = h / r_p if len(h) else np.empty(0)

        def num(v: float) -> float | None:
            return None if not math.isfinite(v) else float(v)

        return {
            "N": self.n,
            "seed": self.seed,
            "method": self.method,
            "circle_diameter": self.circle_diameter,
            "area_fraction": self.area_fraction,
            "radii": {
                "mean": float(self.radii.mean()),
                "std": float(self.radii.std()),
                "relative_std": float(self.radii.std() / self.radii.mean()),
                "min": float(self.radii.min()),
                "max": float(self.radii.max()),
            },
            "h0_over_R": self.h0_over_R,
            "h0_spread": self.params.get("h0_spread"),
            "contacts": int(len(pairs)),
            "mean_coordination": 2.0 * len(pairs) / self.n,
            "coordination_histogram": np.bincount(counts).tolist(),
            "six_coordinated_fraction": float(np.mean(counts >= 6)),
            "rattler_fraction": float(np.mean(counts == 0)),
            "largest_cluster_fraction": float(sizes[0] / self.n),
            "clusters": int(np.sum(sizes > 1)),
            "isolated_pairs": int(np.sum(sizes == 2)),
            "triangles": self.triangle_count(),
            "overlap_over_Rp": {
                "min": num(x.min()) if len(x) else None,
                "max": num(x.max()) if len(x) else None,
                "mean": num(x.mean()) if len(x) else None,
            },
            "min_gap_over_Rp": num(self.min_gap_over_Rp()),
            "layer_radius": self.layer_radius,
            "inside_fraction": self.inside_fraction,
            "params": self.params,
        }


# ---------------------------------------------------------------------------------------------
# Validation
# ---------------------------------------------------------------------------------------------
def _positive(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise UserError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise UserError(f"{name} must be positive and finite, got {value!r}")
    return v


def _count(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        if isinstance(value, float) and value.is_integer() and value >= 1:
            return int(value)
        raise UserError(f"the number of discs must be a positive integer, got {value!r}")
    return int(value)


def _seed(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise UserError(f"the seed must be a non-negative integer, got {value!r}")
    return int(value)


def _h0(value: Any) -> float:
    v = _positive("h0/R (the initial overlap)", value)
    if v > MAX_H0_OVER_R:
        raise UserError(f"h0/R = {v:g} is not a small initial neck; use at most {MAX_H0_OVER_R:g}")
    return v


def _spread(value: Any, h0: float) -> float | None:
    """Validate the neck spread S (largest / smallest initial overlap); None means no spread."""
    if value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise UserError(f"h0 spread must be a number >= 1, got {value!r}") from None
    if not math.isfinite(v) or v < 1.0:
        raise UserError(
            f"h0 spread (largest / smallest initial overlap) must be a number >= 1, got {value!r}"
        )
    if h0 * math.sqrt(v) > MAX_H0_OVER_R:
        raise UserError(
            f"h0 spread {v:g} around h0/R = {h0:g} reaches h0/R = {h0 * math.sqrt(v):.3g}, not "
            f"a small initial neck; keep h0 sqrt(spread) at most {MAX_H0_OVER_R:g}"
        )
    return v


def _pair_uniform(i: np.ndarray, j: np.ndarray, n: int, seed: int) -> np.ndarray:
    """A uniform number in [0, 1) for each pair (i, j), a fixed function of (i, j, n, seed).

    The splitmix64 finaliser of the pair key: the draw of a pair does not depend on when the
    pair became a contact, so the necks are reproducible from the seed.
    """
    with np.errstate(over="ignore"):
        z = (np.asarray(i, np.uint64) * np.uint64(n) + np.asarray(j, np.uint64)
             + np.uint64(seed + 1) * np.uint64(0x9E3779B97F4A7C15))
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        z = z ^ (z >> np.uint64(31))
    return (z >> np.uint64(11)).astype(np.float64) * (1.0 / 2.0**53)


def neck_targets(
    pairs: np.ndarray, n: int, h0_over_R: float, h0_spread: float | None, seed: int | None,
) -> np.ndarray:
    """Initial overlap h0_k / R_p of each contact ``pairs`` (M, 2) of a random packing.

    Without a spread every contact gets ``h0_over_R``; with a spread ``S`` the overlaps are
    log-uniform in ``[h0 / sqrt(S), h0 sqrt(S)]``, drawn per pair from ``(i, j, seed)``.
    """
    pairs = np.asarray(pairs, np.int64).reshape(-1, 2)
    if h0_spread is None or h0_spread == 1.0:
        return np.full(len(pairs), float(h0_over_R))
    u = _pair_uniform(pairs[:, 0], pairs[:, 1], n, int(seed or 0))
    return h0_over_R * np.exp((u - 0.5) * math.log(h0_spread))


def _circle(
    n: int, radii_area: float, r_max: float, circle_diameter: float | None,
    area_fraction: float | None, default_diameter: float, max_fraction: float, what: str,
) -> float:
    """Circle diameter from the request, with the checks shared by both generators."""
    if circle_diameter is not None and area_fraction is not None:
        raise UserError("give either the circle diameter or the area fraction, not both")
    if area_fraction is not None:
        phi = _positive("the area fraction", area_fraction)
        if phi > max_fraction:
            raise UserError(
                f"area fraction {phi:g} is above {max_fraction:g}, the densest {what} packing "
                "this generator reaches"
            )
        diameter = 2.0 * math.sqrt(radii_area / phi)
    else:
        diameter = _positive(
            "the circle diameter", default_diameter if circle_diameter is None else circle_diameter
        )
    if diameter < 2.0 * r_max:
        raise UserError(
            f"circle of diameter {diameter:g} m is too small for one disc of radius {r_max:g} m"
        )
    phi = radii_area / (0.5 * diameter) ** 2
    if phi > max_fraction:
        raise UserError(
            f"{n} discs in a circle of diameter {diameter:g} m give an area fraction {phi:.4f}, "
            f"above {max_fraction:g}, the densest {what} packing this generator reaches"
        )
    return diameter


def sample_radii(
    n: int, radius: float, polydispersity: float, distribution: str,
    rng: np.random.Generator,
) -> np.ndarray:
    """Radii with mean ``radius`` and relative standard deviation ``polydispersity``.

    ``lognormal``: ``ln R`` normal with ``sigma^2 = ln(1 + p^2)``; ``uniform``: uniform on
    ``radius (1 +- sqrt(3) p)``.  The sample is rescaled so that its mean is exactly
    ``radius`` (the relative spread is untouched).  ``p = 0`` gives equal discs.
    """
    if polydispersity == 0 or n == 1:
        return np.full(n, radius)
    if distribution == "lognormal":
        sigma = math.sqrt(math.log1p(polydispersity**2))
        r = rng.lognormal(-0.5 * sigma**2, sigma, n)
    else:
        half = math.sqrt(3.0) * polydispersity
        r = rng.uniform(1.0 - half, 1.0 + half, n)
    return radius * r / r.mean()


# ---------------------------------------------------------------------------------------------
# Minimisation (reduced units: lengths in the mean radius, stiffness 1, unit masses).
# Positions are (2, N) arrays: gathering from contiguous 1D rows is ~10x faster than from (N, 2).
# ---------------------------------------------------------------------------------------------
class _Pairs:
    """A Verlet list of pairs within ``2 max(R) + skin``, rebuilt when a disc moves skin/2."""

    def __init__(self, radii: np.ndarray, skin: float) -> None:
        self.skin = skin
        self.cutoff = 2.0 * float(radii.max()) + skin
        self.ref: np.ndarray | None = None
        self.i = self.j = np.empty(0, np.int64)
        self.builds = 0

    def update(self, p: np.ndarray) -> bool:
        """Rebuild the list if needed; True when it changed."""
        if self.ref is not None:
            moved = np.max((p[0] - self.ref[0]) ** 2 + (p[1] - self.ref[1]) ** 2)
            if moved < (0.5 * self.skin) ** 2:
                return False
        pairs = _tree_pairs(p, self.cutoff, ordered=False)
        self.i, self.j = pairs[:, 0], pairs[:, 1]
        self.ref = p.copy()
        self.builds += 1
        return True


def _tree_pairs(p: np.ndarray, cutoff: float, ordered: bool = True) -> np.ndarray:
    """Index pairs (i < j) closer than ``cutoff``, lexicographically sorted if ``ordered``.

    Unordered lists are still deterministic (same input, same tree, same order).
    """
    tree = cKDTree(np.ascontiguousarray(p.T))
    pairs = tree.query_pairs(cutoff, output_type="ndarray").astype(np.int64).reshape(-1, 2)
    if ordered:
        pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
    return pairs


def _separation(p: np.ndarray, i: np.ndarray, j: np.ndarray):
    """Components and length of ``x_j - x_i``."""
    dx = p[0][j] - p[0][i]
    dy = p[1][j] - p[1][i]
    return dx, dy, np.sqrt(dx * dx + dy * dy)


def _accumulate(n: int, i: np.ndarray, j: np.ndarray, fx: np.ndarray, fy: np.ndarray) -> np.ndarray:
    """Forces (2, N) on discs from pair forces (fx, fy) acting on j and opposite on i."""
    return np.stack((np.bincount(j, fx, n) - np.bincount(i, fx, n),
                     np.bincount(j, fy, n) - np.bincount(i, fy, n)))


def _fmax(f: np.ndarray) -> float:
    return float(np.sqrt(np.max(f[0] * f[0] + f[1] * f[1]))) if f.shape[1] else 0.0


def _fire(
    force: Callable[[np.ndarray], np.ndarray], p: np.ndarray, ftol: float, max_steps: int,
    dt0: float = 0.1, dt_max: float = 0.5, max_move: float = 0.1,
) -> tuple[np.ndarray, int]:
    """Minimise with FIRE (Bitzek et al. 2006) until max |F| < ftol; returns (p, steps).

    A step moves no disc by more than ``max_move`` (so that the Verlet list is not rebuilt
    every step while large overlaps are pushed apart).
    """
    n_min, f_inc, f_dec, alpha0, f_alpha = 5, 1.1, 0.5, 0.1, 0.99
    v = np.zeros_like(p)
    dt, alpha, n_pos = dt0, alpha0, 0
    f = force(p)
    step = 0
    while _fmax(f) >= ftol and step < max_steps:
        step += 1
        power = float(np.vdot(f, v))
        if power > 0:
            vnorm = math.sqrt(float(np.vdot(v, v)))
            fnorm = math.sqrt(float(np.vdot(f, f)))
            v *= 1.0 - alpha
            v += (alpha * vnorm / max(fnorm, 1e-300)) * f
            n_pos += 1
            if n_pos > n_min:
                dt = min(dt * f_inc, dt_max)
                alpha *= f_alpha
        elif step > 1:
            # uphill: freeze, take smaller steps and restart the mixing
            n_pos, dt, alpha = 0, dt * f_dec, alpha0
            p = p - 0.5 * dt * v
            v[:] = 0.0
        v += dt * f
        move = dt * v
        longest = _fmax(move)
        if longest > max_move:
            move *= max_move / longest
        p = p + move
        f = force(p)
    return p, step


def _wall_force(p: np.ndarray, wall: float) -> np.ndarray:
    """Harmonic wall keeping the centres within radius ``wall``."""
    r = np.hypot(p[0], p[1])
    scale = np.where(r > wall, (wall - r) / np.maximum(r, 1e-300), 0.0)
    return p * scale


def _repulsion(p: np.ndarray, radii: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Harmonic repulsion of overlapping pairs among (i, j)."""
    dx, dy, r = _separation(p, i, j)
    overlap = radii[i] + radii[j] - r
    hit = np.flatnonzero(overlap > 0)
    c = overlap[hit] / np.maximum(r[hit], 1e-12)
    return _accumulate(p.shape[1], i[hit], j[hit], c * dx[hit], c * dy[hit])


def _mean_overlap(p: np.ndarray, radii: np.ndarray) -> float:
    """Mean overlap of the overlapping pairs (0 when none overlap)."""
    pairs = _tree_pairs(p, 2.0 * float(radii.max()))
    _, _, r = _separation(p, pairs[:, 0], pairs[:, 1])
    overlap = radii[pairs[:, 0]] + radii[pairs[:, 1]] - r
    overlap = overlap[overlap > 0]
    return float(overlap.mean()) if len(overlap) else 0.0


def _minimise_soft(
    p: np.ndarray, radii: np.ndarray, wall: float, ftol: float, max_steps: int,
    skin: float = 0.4,
) -> tuple[np.ndarray, int]:
    """Minimise the harmonic overlap energy of the discs inside the wall."""
    plist = _Pairs(radii, skin=skin)

    def force(q: np.ndarray) -> np.ndarray:
        plist.update(q)
        return _repulsion(q, radii, plist.i, plist.j) + _wall_force(q, wall)

    return _fire(force, p, ftol, max_steps)


def _jam(
    p: np.ndarray, radii: np.ndarray, wall: float, target: float, max_steps: int,
) -> tuple[np.ndarray, float, dict[str, Any]]:
    """Quench, then expand the wall affinely until the mean overlap is below ``target``.

    The quench starts far above jamming.  Each expansion aims to divide the mean overlap by
    four (the step from the measured response, a secant) and is minimised only loosely (a
    force tolerance of 5 % of the aim, at most ``_JAM_STEPS`` steps: a finite-rate
    decompression, which keeps the layer from ordering and bounds the cost); an expansion that
    overshoots into the unjammed state (mean overlap below 5 % of its aim) is undone and
    retried at half the size.  Returns the positions, the wall radius and counters.
    """
    p, steps = _minimise_soft(p, radii, wall, 1e-3, max_steps)
    mean = _mean_overlap(p, radii)
    info = {"quench_steps": steps, "decompressions": 0, "undone": 0, "decompression_steps": 0}
    response = 0.5  # drop of the mean overlap per unit of (2 x relative expansion)
    shrink = 1.0
    while mean > target:
        goal = max(0.6 * target, 0.25 * mean)
        expand = shrink * (mean - goal) / (2.0 * response)
        q, s = _minimise_soft(p * (1.0 + expand), radii, wall * (1.0 + expand),
                              _JAM_FTOL * goal, min(max_steps, _JAM_STEPS), skin=0.15)
        info["decompression_steps"] += s
        new = _mean_overlap(q, radii)
        if new < 0.05 * goal and shrink > 1e-3:
            shrink *= 0.5
            info["undone"] += 1
            continue
        response = float(np.clip((mean - new) / (2.0 * expand), 0.05, 1.0))
        p, wall, mean, shrink = q, wall * (1.0 + expand), new, 1.0
        info["decompressions"] += 1
    info["jammed_mean_overlap"] = mean
    return p, wall, info


def _near_pairs(p: np.ndarray, radii: np.ndarray, gap: float) -> np.ndarray:
    """Pairs (i < j, sorted) whose surface gap is below ``gap`` x R_p (overlaps included)."""
    pairs = _tree_pairs(p, 2.0 * float(radii.max()) * (1.0 + gap))
    i, j = pairs[:, 0], pairs[:, 1]
    _, _, r = _separation(p, i, j)
    rp = 2 * radii[i] * radii[j] / (radii[i] + radii[j])
    return pairs[r - radii[i] - radii[j] < gap * rp]


def _reduced(radii: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    return 2.0 * radii[i] * radii[j] / (radii[i] + radii[j])


def _relax_bonds(
    p: np.ndarray, radii: np.ndarray, bonds: np.ndarray, apart: np.ndarray,
    h0: float | np.ndarray, capture: float, ftol: float, max_steps: int,
) -> tuple[np.ndarray, int]:
    """Relax the neck springs; pairs ``apart`` are kept a capture gap apart, others only repel.

    ``bonds`` (sorted pairs) are harmonic springs of rest distance ``R_i + R_j - h0 R_p``
    (``h0`` a number or one per bond);
    ``apart`` (sorted pairs) repel below ``R_i + R_j + capture R_p``.
    """
    n = p.shape[1]
    bi, bj = bonds[:, 0], bonds[:, 1]
    rest = radii[bi] + radii[bj] - h0 * _reduced(radii, bi, bj)
    ai, aj = apart[:, 0], apart[:, 1]
    reach = radii[ai] + radii[aj] + capture * _reduced(radii, ai, aj)
    keys = np.sort(np.concatenate((bi * n + bj, ai * n + aj)))
    plist = _Pairs(radii, skin=0.1)
    free: dict[str, np.ndarray] = {}

    def force(q: np.ndarray) -> np.ndarray:
        if plist.update(q):
            k = plist.i * n + plist.j
            pos = np.minimum(np.searchsorted(keys, k), max(len(keys) - 1, 0))
            listed = keys[pos] == k if len(keys) else np.zeros(len(k), bool)
            free["i"], free["j"] = plist.i[~listed], plist.j[~listed]
        dx, dy, r = _separation(q, bi, bj)
        c = (rest - r) / r
        f = _accumulate(n, bi, bj, c * dx, c * dy)
        if len(ai):
            dx, dy, r = _separation(q, ai, aj)
            c = np.maximum(reach - r, 0.0) / r
            f += _accumulate(n, ai, aj, c * dx, c * dy)
        return f + _repulsion(q, radii, free["i"], free["j"])

    return _fire(force, p, ftol, max_steps)


def _merge(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Sorted union of two sorted pair arrays."""
    return np.unique(np.vstack((a, b)), axis=0) if len(b) else a


def _remove(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    """The pairs of ``a`` that are not in ``b``."""
    return a[~np.isin(a[:, 0] * n + a[:, 1], b[:, 0] * n + b[:, 1])] if len(b) else a


def _necks(
    p: np.ndarray, radii: np.ndarray, h0: float, capture: float, max_steps: int,
    target: Callable[[np.ndarray], np.ndarray] | None = None,
) -> tuple[np.ndarray, dict[str, Any]]:
    """Give every contact the overlap h0 R_p (see the module docstring, step 3).

    ``target(bonds)`` gives each bond its own h0 (a neck spread); None: ``h0`` for all.

    Rounds of relaxation: pairs that come within the capture gap are bonded; the few bonds
    that the over-constrained parts of the network stretch below ``(1 - 0.8 bound) h0`` are
    released and their discs kept a capture gap apart instead, and so is the most stretched
    bond next to any bond squeezed beyond ``(1 + 0.8 bound) h0``.
    """
    n = p.shape[1]
    bonds = _near_pairs(p, radii, capture)
    apart = np.empty((0, 2), np.int64)
    info = {"neck_rounds": 0, "neck_steps": 0, "released": 0}
    for _ in range(40):
        h0_k = h0 if target is None or not len(bonds) else target(bonds)
        p, s = _relax_bonds(p, radii, bonds, apart, h0_k, capture, 1e-3 * np.min(h0_k),
                            max_steps)
        info["neck_rounds"] += 1
        info["neck_steps"] += s
        _, _, r = _separation(p, bonds[:, 0], bonds[:, 1])
        rp = _reduced(radii, bonds[:, 0], bonds[:, 1])
        h = (radii[bonds[:, 0]] + radii[bonds[:, 1]] - r) / (h0_k * rp)
        loose = h < 1.0 - 0.8 * OVERLAP_BOUND
        # a bond squeezed beyond the bound is held by a loop in tension: release the most
        # stretched bond at either of its discs
        for k in np.flatnonzero(h > 1.0 + 0.8 * OVERLAP_BOUND):
            at = np.flatnonzero(np.isin(bonds[:, 0], bonds[k]) | np.isin(bonds[:, 1], bonds[k]))
            at = at[at != k]
            if len(at) and h[at].min() < 1.0:
                loose[at[np.argmin(h[at])]] = True
        loose = bonds[loose]
        near = _remove(_remove(_near_pairs(p, radii, capture), bonds, n), apart, n)
        if not len(loose) and not len(near):
            break
        info["released"] += len(loose)
        apart = _merge(apart, loose)
        bonds = _merge(_remove(bonds, loose, n), near)
    info["bonds"] = len(bonds)
    return p, info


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
    """A dense random layer of discs jammed near its jamming point, every contact with a neck.

    See the module docstring for the method (soft-disc quench, decompression to jamming,
    neck relaxation; all by FIRE).  Defaults are the paper's layer: 500 equal discs of radius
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
        Surfaces closer than this (units of R_p) become contacts; default ``h0_over_R``.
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
        raise UserError(f"radius distribution must be one of {', '.join(DISTRIBUTIONS)}, "
                        f"got {distribution!r}")
    capture = h0 if capture_gap_over_R is None else _positive("the capture gap",
                                                               capture_gap_over_R)

    rng = np.random.default_rng(seed)
    radii_si = sample_radii(n, radius, poly, distribution, rng)
    diameter = _circle(
        n, float(np.sum(radii_si**2)), float(radii_si.max()), circle_diameter, area_fraction,
        PAPER_CIRCLE_DIAMETER, MAX_RANDOM_AREA_FRACTION, "random",
    )

    # reduced units: lengths in the mean radius
    radii = radii_si / radius
    circle = 0.5 * diameter / radius
    info: dict[str, Any] = {}
    if n == 1:
        p = np.zeros((2, 1))
        wall = 0.0
    else:
        # start far above jamming: disc area / (wall + mean radius)^2 = START_FRACTION
        wall = max(math.sqrt(float(np.sum(radii**2)) / _START_FRACTION) - 1.0, 1.0)
        rho = wall * np.sqrt(rng.random(n))
        theta = 2.0 * np.pi * rng.random(n)
        p = np.stack((rho * np.cos(theta), rho * np.sin(theta)))
        # number the discs in strips of 4 radii: neighbours are close in memory (faster gathers)
        order = np.lexsort((p[0], np.floor(p[1] / 4.0)))
        p, radii = p[:, order], radii[order]
        radii_si = radii_si[order]
        t0 = time.perf_counter()
        h0_min = h0 if spread is None else h0 / math.sqrt(spread)
        p, wall, jam = _jam(p, radii, wall, _JAM_OVERLAP * h0_min, max_steps)
        info.update(jam)
        info["jam_seconds"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        target = None if spread is None else (
            lambda pairs: neck_targets(pairs, n, h0, spread, seed))
        p, necks = _necks(p, radii, h0, capture, max_steps, target)
        info.update(necks)
        info["neck_seconds"] = time.perf_counter() - t0
    reach = float(np.max(np.hypot(p[0], p[1])))
    if reach > circle:
        raise UserError(
            f"{n} discs do not fit a circle of diameter {diameter:g} m as a random layer "
            f"(area fraction {float(np.sum(radii**2)) / circle**2:.3f} is above the jamming "
            f"density reached, {float(np.sum(radii**2)) / reach**2:.3f})"
        )
    packing = Packing(
        positions=p.T * radius,
        radii=radii_si,
        circle_diameter=diameter,
        seed=seed,
        method="random",
        h0_over_R=h0,
        params={
            "algorithm": "soft-disc quench, decompression to jamming, neck relaxation (FIRE)",
            "polydispersity": poly,
            "distribution": distribution if poly > 0 else "monodisperse",
            "capture_gap_over_R": capture,
            "h0_spread": spread,
            "jamming_wall_over_circle": wall / circle if n > 1 else 0.0,
            **info,
        },
    )
    _check_necks(packing)
    packing.params["seconds"] = time.perf_counter() - t_start
    return packing


#: Initial (over-)compression of the quench, disc area / (wall + R)^2.
_START_FRACTION = 1.0
#: Decompression stops when the mean overlap is below this many h0 (mismatch << h0 after).
_JAM_OVERLAP = 0.2
#: Force tolerance of each decompression step, relative to its target mean overlap.
_JAM_FTOL = 0.05
#: Largest number of FIRE steps of one decompression step.
_JAM_STEPS = 2000


def _check_necks(packing: Packing) -> None:
    """Refuse to return a packing whose contacts do not all carry their chosen neck."""
    pairs, h, r_p = packing.contact_data()
    target = neck_targets(pairs, packing.n, packing.h0_over_R,
                          packing.params.get("h0_spread"), packing.seed)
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
    +x), every ``m/k``-th of them taken, so the patch stays nearly round.  Every nearest-neighbour pair overlaps by exactly
    ``h0 R``; next-nearest neighbours are far apart.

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
        n, n * radius**2, radius, circle_diameter, area_fraction, BENCHMARK_CIRCLE_DIAMETER,
        math.pi / math.sqrt(12.0), "triangular-lattice",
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
        params={"algorithm": "triangular lattice, n sites closest to a site, centroid centred",
                "spacing": spacing},
    )
    reach = float(np.max(np.hypot(positions[:, 0], positions[:, 1])))
    if reach > packing.circle_radius:
        raise UserError(
            f"a circle of diameter {diameter:g} m is too small for {n} discs on a triangular "
            f"lattice (needs at least {2 * reach:.4g} m)"
        )
    return packing


# ---------------------------------------------------------------------------------------------
# Presets and the command-line entry point
# ---------------------------------------------------------------------------------------------
PRESETS: dict[str, dict[str, Any]] = {
    # the paper's layer (section 2, Fig. 3a): area fraction 0.80
    "paper500": {"method": "random", "n": PAPER_N, "radius": PAPER_RADIUS,
                 "circle_diameter": PAPER_CIRCLE_DIAMETER},
    # the random benchmark of Fig. 1a: area fraction 0.78
    "random50": {"method": "random", "n": BENCHMARK_N, "radius": BENCHMARK_RADIUS,
                 "circle_diameter": BENCHMARK_CIRCLE_DIAMETER},
    # the regular benchmark of Fig. 1e
    "regular50": {"method": "regular", "n": BENCHMARK_N, "radius": BENCHMARK_RADIUS,
                  "circle_diameter": BENCHMARK_CIRCLE_DIAMETER},
}
DEFAULT_PRESET = "paper500"


def make_preset(
    name: str = DEFAULT_PRESET, seed: int = 0, h0_spread: float | None = None, **overrides: Any,
) -> Packing:
    """Build a preset packing, optionally overriding its parameters.

    Parameters
    ----------
    name : str
        A key of :data:`PRESETS`.
    seed : int
        Seed (ignored by the regular lattice).
    h0_spread : float, optional
        Spread of the initial necks (see :func:`random_packing`); random presets only.
    **overrides
        Keyword arguments of :func:`random_packing` / :func:`regular_packing`; giving
        ``area_fraction`` replaces the preset's circle diameter.

    Raises
    ------
    UserError
        Unknown preset or parameter, or an impossible packing.
    """
    if name not in PRESETS:
        raise UserError(f"unknown packing preset {name!r}; choose one of {', '.join(PRESETS)}")
    kwargs = {k: v for k, v in PRESETS[name].items() if k != "method"}
    if overrides.get("area_fraction") is not None and overrides.get("circle_diameter") is None:
        kwargs.pop("circle_diameter")
    kwargs.update(overrides)
    if PRESETS[name]["method"] == "regular":
        p = kwargs.pop("polydispersity", 0.0) or 0.0
        if p != 0:
            raise UserError("the regular (triangular-lattice) packing has equal discs only")
        if h0_spread is not None:
            raise UserError("the regular (triangular-lattice) packing has equal necks only; "
                            "h0 spread applies to the random presets")
        allowed = {"n", "radius", "circle_diameter", "h0_over_R", "area_fraction"}
        func: Callable[..., Packing] = regular_packing
    else:
        kwargs["seed"] = seed
        kwargs["h0_spread"] = h0_spread
        allowed = {"n", "radius", "circle_diameter", "area_fraction", "seed", "h0_over_R",
                   "polydispersity", "distribution", "capture_gap_over_R", "max_steps",
                   "h0_spread"}
        func = random_packing
    unknown = sorted(set(kwargs) - allowed)
    if unknown:
        raise UserError(f"unknown option for the {name} packing: {', '.join(unknown)}")
    return func(**kwargs)


#: Command-line option name -> generator keyword.
_OPTION_NAMES = {"n": "n", "radius": "radius", "diameter": "circle_diameter",
                 "circle_diameter": "circle_diameter", "area_fraction": "area_fraction",
                 "h0": "h0_over_R", "h0_over_R": "h0_over_R", "polydispersity": "polydispersity",
                 "distribution": "distribution", "h0_spread": "h0_spread"}


def pack_from_options(preset: str | None = None, **options: Any) -> Packing:
    """The packing of ``sinternet pack``: a preset with command-line overrides.

    Parameters
    ----------
    preset : str or None
        Preset name; None means ``paper500``.
    **options
        ``n``, ``radius``, ``diameter``, ``area_fraction``, ``seed``, ``h0`` (h0/R),
        ``polydispersity``, ``distribution``, ``h0_spread``; None means "not given" (the
        preset's value).

    Raises
    ------
    UserError
        Unknown option, both ``diameter`` and ``area_fraction``, or an impossible packing.
    """
    seed = options.pop("seed", None)
    spread = options.pop("h0_spread", None)
    overrides: dict[str, Any] = {}
    for key, value in options.items():
        if value is None:
            continue
        if key not in _OPTION_NAMES:
            raise UserError(f"unknown packing option {key!r}")
        overrides[_OPTION_NAMES[key]] = value
    return make_preset(preset or DEFAULT_PRESET, seed=0 if seed is None else seed,
                       h0_spread=spread, **overrides)


def summary_lines(packing: Packing) -> list[str]:
    """The figures ``sinternet pack`` prints, one per line."""
    s = packing.stats()
    r = s["radii"]
    ov = s["overlap_over_Rp"]
    seed = "" if packing.seed is None else f", seed {packing.seed}"
    poly = packing.params.get("polydispersity", 0.0)
    lines = [
        f"method {packing.method}{seed}: {s['N']} discs, mean radius {r['mean'] * 1e6:.4g} um"
        + (f" (relative std {r['relative_std']:.3f}, "
           f"{packing.params.get('distribution')})" if poly else ""),
        f"circle diameter {packing.circle_diameter * 1e3:.5g} mm, area fraction "
        f"{s['area_fraction']:.4f}, layer radius {s['layer_radius'] / packing.circle_radius:.3f}"
        f" of the circle",
        f"contacts {s['contacts']}, mean coordination {s['mean_coordination']:.3f}, largest "
        f"cluster {100 * s['largest_cluster_fraction']:.1f} % of the discs",
    ]
    if ov["min"] is not None:
        spread = packing.params.get("h0_spread")
        lines.append(
            f"overlap h/R_p: min {ov['min']:.4g}, max {ov['max']:.4g} (h0/R = "
            f"{packing.h0_over_R:g}, neck a0/R_p = {math.sqrt(2 * packing.h0_over_R):.4f}"
            + (f", h0 spread {spread:g}: necks drawn log-uniform in "
               f"{packing.h0_over_R / math.sqrt(spread):.3g}..{packing.h0_over_R * math.sqrt(spread):.3g}"
               if spread else "") + ")"
        )
    else:
        lines.append("no contacts")
    lines.append(
        f"6-coordinated {100 * s['six_coordinated_fraction']:.1f} %, rattlers "
        f"{100 * s['rattler_fraction']:.1f} %, isolated pairs {s['isolated_pairs']}, "
        f"contact triangles {s['triangles']}"
    )
    if "seconds" in packing.params:
        lines.append(f"packed in {packing.params['seconds']:.2f} s")
    return lines


# ---------------------------------------------------------------------------------------------
# Files
# ---------------------------------------------------------------------------------------------
_HEADER_TAG = "LAMMPS data file (atom_style sphere, SI units, 2D) written by sinternet:"


def write_data(
    packing: Packing, path: str | Path, density: float = COPPER_DENSITY, box_margin: float = 3.0,
) -> Path:
    """Write a LAMMPS data file for ``atom_style sphere`` (SI units, ``dimension 2``).

    The box is ``+- box_margin`` circle radii in x and y (free sintering never reaches it) and
    ``+-`` twice the largest diameter in z; all z are 0.  Columns of ``Atoms # sphere``:
    ``atom-ID atom-type diameter density x y z`` with 1-based ids.  Floats are written with
    ``repr`` so that the file round-trips exactly (the overlap h0 ~ 1e-7 m survives).  The first
    line (which LAMMPS skips) carries the packing's metadata as JSON for :func:`read_data`.
    """
    density = _positive("the density", density)
    box_margin = _positive("the box margin", box_margin)
    half = box_margin * packing.circle_radius
    if packing.n and packing.layer_radius >= half:
        raise UserError(f"box margin {box_margin:g} circle radii does not hold the packing")
    half = float(half)
    zhalf = 4.0 * float(packing.radii.max()) if packing.n else 1.0
    meta = {"method": packing.method, "seed": packing.seed, "N": packing.n,
            "circle_diameter": packing.circle_diameter, "h0_over_R": packing.h0_over_R,
            "density": density, "params": packing.params}
    lines = [
        f"{_HEADER_TAG} {json.dumps(meta, sort_keys=True)}",
        "",
        f"{packing.n} atoms",
        "1 atom types",
        "",
        f"{-half!r} {half!r} xlo xhi",
        f"{-half!r} {half!r} ylo yhi",
        f"{-zhalf!r} {zhalf!r} zlo zhi",
        "",
        "Atoms # sphere",
        "",
    ]
    # float(): repr of a numpy scalar is "np.float64(...)"; repr of a float is exact
    diameters = (2.0 * packing.radii).tolist()
    xs, ys = packing.positions[:, 0].tolist(), packing.positions[:, 1].tolist()
    for k in range(packing.n):
        lines.append(f"{k + 1} 1 {diameters[k]!r} {density!r} {xs[k]!r} {ys[k]!r} 0.0")
    path = Path(path)
    path.write_text("\n".join(lines) + "\n")
    return path


def read_data(path: str | Path) -> Packing:
    """Read a data file written by :func:`write_data` back into a :class:`Packing`.

    Files without the sinternet header line are read too (method ``"unknown"``, the circle
    taken as the smallest centred circle holding the centres); ``params["density"]`` holds the
    mean density of the file.

    Raises
    ------
    UserError
        Missing file or a file that is not an ``atom_style sphere`` data file.
    """
    path = Path(path)
    try:
        text = path.read_text().splitlines()
    except OSError as exc:
        raise UserError(f"cannot read data file {path}: {exc.strerror}") from None
    meta: dict[str, Any] = {}
    if text and text[0].startswith(_HEADER_TAG):
        meta = json.loads(text[0][len(_HEADER_TAG):])
    n_atoms = None
    start = None
    for k, line in enumerate(text[1:], start=1):
        body = line.split("#", 1)[0].strip()
        if body.endswith(" atoms"):
            n_atoms = int(body.split()[0])
        if body == "Atoms":
            start = k + 1
            break
    if n_atoms is None or start is None:
        raise UserError(f"{path} is not a LAMMPS data file with an Atoms section")
    rows = []
    for line in text[start:]:
        body = line.split("#", 1)[0].strip()
        if not body:
            if rows:
                break
            continue
        rows.append(body.split())
    if len(rows) != n_atoms or any(len(r) < 7 for r in rows):
        raise UserError(f"{path}: expected {n_atoms} atom lines 'id type diameter density x y z'")
    ids = np.array([int(r[0]) for r in rows])
    data = np.array([[float(v) for v in r[2:7]] for r in rows])
    order = np.argsort(ids, kind="stable")
    data = data[order]
    positions = data[:, 2:4]
    radii = 0.5 * data[:, 0]
    params = dict(meta.get("params", {}))
    params["density"] = float(meta.get("density", data[:, 1].mean()))
    if "circle_diameter" in meta:
        diameter = float(meta["circle_diameter"])
    else:
        diameter = 2.0 * float(np.max(np.hypot(positions[:, 0], positions[:, 1]))) or 1.0
    return Packing(
        positions=positions,
        radii=radii,
        circle_diameter=diameter,
        seed=meta.get("seed"),
        method=meta.get("method", "unknown"),
        h0_over_R=float(meta.get("h0_over_R", math.nan)),
        params=params,
    )


def write_metadata(packing: Packing, path: str | Path) -> Path:
    """Write the packing's figures (:meth:`Packing.stats`) as JSON."""
    path = Path(path)
    path.write_text(json.dumps(packing.stats(), indent=2, sort_keys=True) + "\n")
    return path
