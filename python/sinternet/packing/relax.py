"""Energy minimisation of soft discs and neck springs (reduced units), by FIRE.

Lengths are in the mean radius, the harmonic stiffness is 1 and the masses are 1.  Every
minimisation is FIRE (Bitzek et al., PRL 97, 170201, 2006) on a Verlet list of
``scipy.spatial.cKDTree`` pairs with a skin, rebuilt only when a disc has moved half the skin;
forces are gathered and scattered with numpy (no Python loop over discs or pairs).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from .base import OVERLAP_BOUND

#: Decompression stops when the mean overlap is below this many h0 (mismatch << h0 after).
JAM_OVERLAP = 0.2
#: Force tolerance of each decompression step, relative to its target mean overlap.
_JAM_FTOL = 0.05
#: Largest number of FIRE steps of one decompression step.
_JAM_STEPS = 2000
#: Force tolerance of the quenches (the largest overlap left is about this, in R).
_QUENCH_FTOL = 1e-5
#: Force tolerance of the neck springs, relative to the smallest neck h0.
NECK_FTOL = 1e-3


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
    # an unbalanced tree builds ~30 % faster and queries as fast on these uniform layers
    tree = cKDTree(np.ascontiguousarray(p.T), balanced_tree=False, compact_nodes=False)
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
    return np.stack(
        (
            np.bincount(j, fx, n) - np.bincount(i, fx, n),
            np.bincount(j, fy, n) - np.bincount(i, fy, n),
        )
    )


def _fmax(f: np.ndarray) -> float:
    return float(np.sqrt(np.max(f[0] * f[0] + f[1] * f[1]))) if f.shape[1] else 0.0


def _dot(a: np.ndarray, b: np.ndarray) -> float:
    """Sum of a * b without BLAS (whose threads spin on a loaded machine, 10x slower)."""
    return float(np.einsum("ij,ij->", a, b))


def _fire(
    force: Callable[[np.ndarray], np.ndarray],
    p: np.ndarray,
    ftol: float,
    max_steps: int,
    dt0: float = 0.1,
    dt_max: float = 0.5,
    max_move: float = 0.1,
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
        power = _dot(f, v)
        if power > 0:
            vnorm = math.sqrt(_dot(v, v))
            fnorm = math.sqrt(_dot(f, f))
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
    f = np.zeros_like(p)
    out = np.flatnonzero(p[0] * p[0] + p[1] * p[1] > wall * wall)
    if len(out):
        q = p[:, out]
        r = np.sqrt(q[0] * q[0] + q[1] * q[1])
        f[:, out] = q * ((wall - r) / r)
    return f


def _repulsion(p: np.ndarray, radii: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Harmonic repulsion of overlapping pairs among (i, j)."""
    dx, dy, r = _separation(p, i, j)
    overlap = radii[i] + radii[j] - r
    hit = np.flatnonzero(overlap > 0)
    c = overlap[hit] / np.maximum(r[hit], 1e-12)
    return _accumulate(p.shape[1], i[hit], j[hit], c * dx[hit], c * dy[hit])


def mean_overlap(p: np.ndarray, radii: np.ndarray) -> float:
    """Mean overlap of the overlapping pairs (0 when none overlap)."""
    pairs = _tree_pairs(p, 2.0 * float(radii.max()))
    _, _, r = _separation(p, pairs[:, 0], pairs[:, 1])
    overlap = radii[pairs[:, 0]] + radii[pairs[:, 1]] - r
    overlap = overlap[overlap > 0]
    return float(overlap.mean()) if len(overlap) else 0.0


def minimise_soft(
    p: np.ndarray, radii: np.ndarray, wall: float, ftol: float, max_steps: int, skin: float = 0.4
) -> tuple[np.ndarray, int]:
    """Minimise the harmonic overlap energy of the discs inside the wall."""
    plist = _Pairs(radii, skin=skin)

    def force(q: np.ndarray) -> np.ndarray:
        plist.update(q)
        return _repulsion(q, radii, plist.i, plist.j) + _wall_force(q, wall)

    return _fire(force, p, ftol, max_steps)


def quench(
    p: np.ndarray,
    aux: np.ndarray | None,
    radii: np.ndarray,
    wall: float,
    target: float,
    max_steps: int,
) -> tuple[np.ndarray, float, dict[str, Any]]:
    """Athermal quench of random centres inside the wall, then decompression if jammed.

    With ``aux`` radii, the overlaps are first removed for those (a polydisperse disc set of
    the same area, which does not order), then for the true ``radii``, starting from there.
    Below jamming both quenches end with no overlap (each disc moved only until it is clear of
    its neighbours: the random structure is kept).  If the layer is jammed (mean overlap above
    ``target``), the wall is expanded step by step (see :func:`decompress`).  Returns the
    positions, the wall radius and counters.
    """
    info: dict[str, Any] = {
        "quench_steps": 0,
        "decompressions": 0,
        "undone": 0,
        "decompression_steps": 0,
    }
    if aux is not None:
        p, steps = minimise_soft(p, aux, wall, 1e-3, max_steps)
        info["quench_steps"] += steps
    p, steps = minimise_soft(p, radii, wall, _QUENCH_FTOL, max_steps)
    info["quench_steps"] += steps
    p, wall = decompress(p, radii, wall, target, max_steps, info)
    return p, wall, info


def decompress(
    p: np.ndarray,
    radii: np.ndarray,
    wall: float,
    target: float,
    max_steps: int,
    info: dict[str, Any],
) -> tuple[np.ndarray, float]:
    """Expand the wall affinely until the mean overlap is below ``target``.

    Each expansion aims to divide the mean overlap by four (the step from the measured
    response, a secant) and is minimised only loosely (a force tolerance of 5 % of the aim, at
    most ``_JAM_STEPS`` steps); an expansion that overshoots into the unjammed state (mean
    overlap below 5 % of its aim) is undone and retried at half the size.  Counters go to
    ``info``; returns the positions and the wall radius.
    """
    mean = mean_overlap(p, radii)
    response = 0.5  # drop of the mean overlap per unit of (2 x relative expansion)
    shrink = 1.0
    while mean > target:
        goal = max(0.6 * target, 0.25 * mean)
        expand = shrink * (mean - goal) / (2.0 * response)
        q, s = minimise_soft(
            p * (1.0 + expand),
            radii,
            wall * (1.0 + expand),
            _JAM_FTOL * goal,
            min(max_steps, _JAM_STEPS),
            skin=0.15,
        )
        info["decompression_steps"] += s
        new = mean_overlap(q, radii)
        if new < 0.05 * goal and shrink > 1e-3:
            shrink *= 0.5
            info["undone"] += 1
            continue
        response = float(np.clip((mean - new) / (2.0 * expand), 0.05, 1.0))
        p, wall, mean, shrink = q, wall * (1.0 + expand), new, 1.0
        info["decompressions"] += 1
    info["jammed_mean_overlap"] = mean
    return p, wall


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
    p: np.ndarray,
    radii: np.ndarray,
    bonds: np.ndarray,
    apart: np.ndarray,
    h0: float | np.ndarray,
    capture: float,
    ftol: float,
    max_steps: int,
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


def _most_stretched_next_to(
    bonds: np.ndarray, h: np.ndarray, squeezed: np.ndarray, n: int
) -> np.ndarray:
    """For each squeezed bond, the most stretched (h < 1) bond at either of its discs.

    A bond squeezed beyond the bound is held by a loop in tension; releasing that loop's most
    stretched bond next to it lets it relax.  Vectorised: the most stretched bond of every disc
    by one sort, then the lower of the two at the squeezed bond's ends.
    """
    ends = np.concatenate((bonds[:, 0], bonds[:, 1]))
    which = np.concatenate((np.arange(len(bonds)), np.arange(len(bonds))))
    order = np.lexsort((h[which], ends))
    first = np.ones(len(order), bool)
    first[1:] = ends[order[1:]] != ends[order[:-1]]
    best = np.full(n, -1, np.int64)
    best[ends[order[first]]] = which[order[first]]
    cand = np.stack((best[bonds[squeezed, 0]], best[bonds[squeezed, 1]]))
    hc = np.where(cand >= 0, h[np.maximum(cand, 0)], np.inf)
    pick = cand[np.argmin(hc, axis=0), np.arange(len(squeezed))]
    ok = (pick >= 0) & (pick != squeezed) & (h[np.maximum(pick, 0)] < 1.0)
    return np.unique(pick[ok])


def _merge(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Sorted union of two sorted pair arrays."""
    if not len(b):
        return a
    both = np.vstack((a, b))
    return both[np.unique(both[:, 0] * (int(both.max()) + 1) + both[:, 1], return_index=True)[1]]


def _remove(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    """The pairs of ``a`` that are not in ``b``."""
    return a[~np.isin(a[:, 0] * n + a[:, 1], b[:, 0] * n + b[:, 1])] if len(b) else a


def necks(
    p: np.ndarray,
    radii: np.ndarray,
    h0: float,
    capture: float,
    max_steps: int,
    target: Callable[[np.ndarray], np.ndarray] | None = None,
) -> tuple[np.ndarray, dict[str, Any]]:
    """Give every contact the overlap h0 R_p (see :mod:`sinternet.packing`, step 3).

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
        p, s = _relax_bonds(
            p, radii, bonds, apart, h0_k, capture, NECK_FTOL * np.min(h0_k), max_steps
        )
        info["neck_rounds"] += 1
        info["neck_steps"] += s
        _, _, r = _separation(p, bonds[:, 0], bonds[:, 1])
        rp = _reduced(radii, bonds[:, 0], bonds[:, 1])
        h = (radii[bonds[:, 0]] + radii[bonds[:, 1]] - r) / (h0_k * rp)
        loose = h < 1.0 - 0.8 * OVERLAP_BOUND
        squeezed = np.flatnonzero(h > 1.0 + 0.8 * OVERLAP_BOUND)
        if len(squeezed):
            loose[_most_stretched_next_to(bonds, h, squeezed, n)] = True
        loose = bonds[loose]
        near = _remove(_remove(_near_pairs(p, radii, capture), bonds, n), apart, n)
        if not len(loose) and not len(near):
            break
        info["released"] += len(loose)
        apart = _merge(apart, loose)
        bonds = _merge(_remove(bonds, loose, n), near)
    info["bonds"] = len(bonds)
    return p, info
