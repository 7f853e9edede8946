"""Initial packings of discs in a plane: the paper's random layer and its regular benchmark.

Two generators, both returning a :class:`Packing` in SI units with the circle centred at the
origin:

``random_packing``
    A random, amorphous, connected layer (the paper's 500 copper discs, R = 127 um, that
    "distribute randomly" in a circle of diameter 6.35 mm, area fraction 0.80).  Method, in
    reduced units (lengths in the mean radius, harmonic stiffness 1, unit masses), every
    minimisation by FIRE on a Verlet list (:mod:`sinternet.packing.relax`):

    1. *Athermal quench at the area fraction.*  Centres drawn uniformly (seeded ``numpy``
       generator) inside a soft circular wall one mean radius inside the circle, so that the
       discs fill it at the requested area fraction, and the harmonic overlap energy
       ``sum 1/2 (R_i + R_j - r)^2`` minimised: each disc moves only until it is clear of its
       neighbours, which keeps the random structure.  The overlaps are first removed for
       *auxiliary* radii (the true ones times a uniform factor of relative std 0.15, the same
       total area), a disc set that does not order, and then for the true radii from there.
       Equal discs quenched directly order locally (12-26 % of them in a triangular crystal
       at 0.80 for seeds 0-5; a quench from far above jamming followed by decompression, the
       old protocol, 48 %); with the auxiliary step 9-14 % for paper500 seeds 0-2
       (:func:`structure.bond_order`).  Above 0.80 equal discs order more (about 25 % at
       0.82): the random presets are at 0.80 and 0.78.
       If the layer is jammed (only near 0.84), the wall is expanded until the mean
       overlap is below 0.2 h0 (a finite-rate decompression).
    2. *Necks.*  The wall is removed.  Every pair whose surfaces are closer than
       ``capture_gap_over_R`` x R_p (default 3 h0) becomes a contact: a harmonic spring of
       rest distance ``R_i + R_j - h0_k R_p`` (``h0_k = h0``, or drawn log-uniformly over
       ``[h0 / sqrt(S), h0 sqrt(S)]`` with a neck spread ``S``); other pairs only repel.  The
       springs are relaxed (force tolerance 1e-3 h0) in rounds: pairs that come within the
       capture gap are added; the few springs that over-constrained loops stretch below
       0.6 h0_k (or that sit next to one squeezed above 1.4 h0_k) are released and their
       discs kept a capture gap apart.  Hence every contact ends with overlap ``h0_k R_p``
       within the documented bound ``[0.5, 1.5] h0_k R_p`` (neck radius
       ``a0 = sqrt(2 h0_k R_p)``, none vanishing), and every other pair has a surface gap of at
       least the capture gap.  A packing violating the bound is refused, never returned.

    The circle bounds the disc *centres*; for equal discs the layer lies inside it.  The area
    fraction is ``sum pi R_i^2 / (pi D^2 / 4)``, exactly as requested; requests above
    :data:`MAX_RANDOM_AREA_FRACTION` are refused.  :meth:`Packing.order` reports the
    bond-orientational order, ``stats()["fabric_anisotropy"]`` the isotropy of the contacts.
    The cost grows as N log N (``workflows/bench_packing.py``).

``regular_packing``
    The paper's regular benchmark (Fig. 1e): the ``n`` sites of a triangular lattice of spacing
    ``2R - h0`` closest to a lattice site (ties in the last shell spread evenly in angle),
    shifted so that the centroid is at the circle centre.  Every nearest-neighbour pair
    overlaps by exactly ``h0``.

:func:`write_data` / :func:`read_data` write and read a LAMMPS data file (``atom_style sphere``,
SI units, 2D) whose first line carries the packing's metadata as JSON, so a file round-trips
exactly; :func:`write_metadata` writes the figures of the packing as JSON.
"""

from __future__ import annotations

from ..physics import COPPER_DENSITY
from .base import (
    BENCHMARK_CIRCLE_DIAMETER,
    BENCHMARK_N,
    BENCHMARK_RADIUS,
    DEFAULT_H0_OVER_R,
    DISTRIBUTIONS,
    MAX_H0_OVER_R,
    MAX_POLYDISPERSITY,
    MAX_RANDOM_AREA_FRACTION,
    OVERLAP_BOUND,
    PAPER_CIRCLE_DIAMETER,
    PAPER_N,
    PAPER_RADIUS,
    Packing,
    neck_targets,
    sample_radii,
)
from .files import read_data, write_data, write_metadata
from .generators import AUX_POLYDISPERSITY, random_packing, regular_packing
from .presets import DEFAULT_PRESET, PRESETS, make_preset, pack_from_options, summary_lines
from .structure import bond_order, fabric_anisotropy, radial_distribution

__all__ = [
    "AUX_POLYDISPERSITY",
    "BENCHMARK_CIRCLE_DIAMETER",
    "BENCHMARK_N",
    "BENCHMARK_RADIUS",
    "COPPER_DENSITY",
    "DEFAULT_H0_OVER_R",
    "DEFAULT_PRESET",
    "DISTRIBUTIONS",
    "MAX_H0_OVER_R",
    "MAX_POLYDISPERSITY",
    "MAX_RANDOM_AREA_FRACTION",
    "OVERLAP_BOUND",
    "PAPER_CIRCLE_DIAMETER",
    "PAPER_N",
    "PAPER_RADIUS",
    "PRESETS",
    "Packing",
    "bond_order",
    "fabric_anisotropy",
    "make_preset",
    "neck_targets",
    "pack_from_options",
    "radial_distribution",
    "random_packing",
    "read_data",
    "regular_packing",
    "sample_radii",
    "summary_lines",
    "write_data",
    "write_metadata",
]
