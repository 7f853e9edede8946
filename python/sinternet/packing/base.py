"""Packing basics: constants, the :class:`Packing` container, input checks, radii and necks."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from ..errors import UserError
from ..geometry import contact_pairs
from .structure import bond_order, fabric_anisotropy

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
        c = contact_pairs(self.positions, self.radii)
        return c.pairs, c.h, c.r_p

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
        near = contact_pairs(self.positions, self.radii, gap=2.0 * float(self.radii.max()))
        gap = -near.h[near.h <= 0] / near.r_p[near.h <= 0]
        return float(gap.min()) if len(gap) else math.nan

    def order(self) -> dict[str, Any]:
        """Bond-orientational order (see :func:`sinternet.packing.structure.bond_order`)."""
        return bond_order(self.positions, self.radii)

    @property
    def crystalline_fraction(self) -> float:
        """Fraction of discs in a local triangular crystal (>= 5 neighbours, |psi6| > 0.9)."""
        return self.order()["crystalline_fraction"]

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
            "order": self.order(),
            "fabric_anisotropy": num(fabric_anisotropy(self.positions, pairs)),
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
        z = (
            np.asarray(i, np.uint64) * np.uint64(n)
            + np.asarray(j, np.uint64)
            + np.uint64(seed + 1) * np.uint64(0x9E3779B97F4A7C15)
        )
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        z = z ^ (z >> np.uint64(31))
    return (z >> np.uint64(11)).astype(np.float64) * (1.0 / 2.0**53)


def neck_targets(
    pairs: np.ndarray, n: int, h0_over_R: float, h0_spread: float | None, seed: int | None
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
    n: int,
    radii_area: float,
    r_max: float,
    circle_diameter: float | None,
    area_fraction: float | None,
    default_diameter: float,
    max_fraction: float,
    what: str,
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
    n: int, radius: float, polydispersity: float, distribution: str, rng: np.random.Generator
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
