"""The force network: high-force contacts, high-force chains and force rings.

Definitions
-----------
Sign convention
    ``N_s > 0`` is repulsive (the paper's "tensile", black lines), ``N_s < 0`` attractive (the
    paper's "compressive", red lines).  A contact with ``N_s == 0`` has no sign.
Normalised force
    ``N_s / <|N_s|>`` with ``<|N_s|>`` the mean of ``|N_s|`` over all contacts of the frame.
High-force contact
    ``|N_s| > high_factor * <|N_s|>`` (``high_factor = 1`` by default: above the mean; a
    relative margin of 1e-9 keeps forces equal to the mean up to rounding out).
High-force chain
    A connected component of the graph made of the high-force contacts alone (either sign)
    that holds at least ``min_particles = 3`` particles, i.e. it contains a path of at least
    three particles linked by high forces.  Its size is its number of particles.
Force ring
    A set of faces of the planar contact network (see :mod:`sinternet.network.polygons`),
    merged across the contacts of one sign ``-s``, whose union is a closed disc-like region
    (Euler characteristic 1, boundary a simple cycle, no outer face) such that every contact on
    its boundary has sign ``s``, every contact inside it has sign ``-s``, and at least one
    particle lies strictly inside.  The smallest is 7 particles: 6 on the boundary and 1 inside.
    ``F_in / F_on`` is the mean ``|N_s|`` of the contacts inside over the mean ``|N_s|`` of the
    boundary contacts.  Only contacts of the planar embedding take part.
Thresholds compared by the claims table
    :data:`HIGH_FACTORS` (1, 1.5, 2).  The *strong network* of the granular literature
    (Radjai et al., PRL 80, 61 (1998)) is the set of contacts whose force exceeds the mean
    force, i.e. ``high_factor = 1``; :data:`STRONG_NETWORK_FACTOR` names it.
Uniformity
    The coefficient of variation of ``|N_s|`` over the contacts of a frame
    (:func:`coefficient_of_variation`): 0 when every contact carries the same force, larger as
    the forces distribute less uniformly.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from sinternet.network.polygons import Faces

#: Relative margin of the high-force test, above rounding of equal forces.
HIGH_RTOL = 1e-9
#: The high-force thresholds (in units of <|N_s|>) at which the claims are stated.
HIGH_FACTORS: tuple[float, ...] = (1.0, 1.5, 2.0)
#: The strong network of Radjai et al. (1998): forces above the mean.
STRONG_NETWORK_FACTOR = 1.0


def coefficient_of_variation(N_s: np.ndarray) -> float:
    """Standard deviation over mean of ``|N_s|`` (NaN without contacts or forces)."""
    a = np.abs(np.asarray(N_s, dtype=float))
    m = float(a.mean()) if len(a) else 0.0
    return float(a.std() / m) if m > 0 else float("nan")


def mean_abs(N_s: np.ndarray) -> float:
    """Mean of ``|N_s|`` over the contacts (NaN without contacts)."""
    return float(np.mean(np.abs(N_s))) if len(N_s) else float("nan")


def high_force_mask(N_s: np.ndarray, high_factor: float = 1.0) -> np.ndarray:
    """Contacts with ``|N_s| > high_factor * <|N_s|>`` (all False without contacts)."""
    if len(N_s) == 0:
        return np.zeros(0, dtype=bool)
    absN = np.abs(N_s)
    # the relative margin keeps equal forces (all at the mean up to rounding) from being high
    return absN > high_factor * float(np.mean(absN)) * (1 + HIGH_RTOL)


@dataclass
class Chains:
    """High-force chains of one frame.

    Attributes
    ----------
    members : list of numpy.ndarray
        Particle row indices of each chain (sorted).
    contacts : list of numpy.ndarray
        Contact indices (into the frame's contact arrays) of each chain.
    label : numpy.ndarray
        (N,) chain of each particle, -1 outside any chain.
    """

    members: list[np.ndarray] = field(default_factory=list)
    contacts: list[np.ndarray] = field(default_factory=list)
    label: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    @property
    def n(self) -> int:
        """Number of chains."""
        return len(self.members)

    @property
    def sizes(self) -> np.ndarray:
        """Particles per chain."""
        return np.array([len(m) for m in self.members], dtype=np.int64)


def force_chains(
    n_particles: int, i: np.ndarray, j: np.ndarray, high: np.ndarray, min_particles: int = 3
) -> Chains:
    """High-force chains: components of the high-force subgraph with >= ``min_particles``.

    Parameters
    ----------
    n_particles : int
        Number of particles (rows).
    i, j : numpy.ndarray
        (M,) contact ends.
    high : numpy.ndarray
        (M,) bool, the high-force contacts.
    min_particles : int
        Smallest chain (3).

    Returns
    -------
    Chains
    """
    e = np.flatnonzero(high)
    label = np.full(n_particles, -1, dtype=np.int64)
    if len(e) == 0:
        return Chains(label=label)
    g = coo_matrix((np.ones(len(e), dtype=np.int8), (i[e], j[e])), shape=(n_particles,) * 2)
    _, comp = connected_components(g, directed=False)
    touched = np.zeros(n_particles, dtype=bool)
    touched[i[e]] = True
    touched[j[e]] = True
    size = np.bincount(comp[touched], minlength=comp.max() + 1)
    big = np.flatnonzero(size >= min_particles)
    remap = np.full(len(size), -1, dtype=np.int64)
    remap[big] = np.arange(len(big))
    label[touched] = remap[comp[touched]]
    parts = np.flatnonzero(label >= 0)
    order = np.argsort(label[parts], kind="stable")
    parts = parts[order]
    cuts = np.searchsorted(label[parts], np.arange(1, len(big)))
    members = np.split(parts, cuts) if len(big) else []
    ec = label[i[e]]
    keep = ec >= 0
    eo = np.argsort(ec[keep], kind="stable")
    es = e[keep][eo]
    ecuts = np.searchsorted(ec[keep][eo], np.arange(1, len(big)))
    contacts = np.split(es, ecuts) if len(big) else []
    return Chains(members=members, contacts=contacts, label=label)


@dataclass
class Ring:
    """One force ring.

    Attributes
    ----------
    sign : int
        Sign of the boundary contacts (+1 repulsive, -1 attractive).
    boundary : numpy.ndarray
        Boundary particle rows, in order round the ring (counter-clockwise).
    inside : numpy.ndarray
        Particle rows strictly inside.
    boundary_edges, inside_edges : numpy.ndarray
        Indices of the embedded edges on the boundary and inside.
    F_on, F_in : float
        Mean ``|N_s|`` on the boundary and inside.
    """

    sign: int
    boundary: np.ndarray
    inside: np.ndarray
    boundary_edges: np.ndarray
    inside_edges: np.ndarray
    F_on: float
    F_in: float

    @property
    def ratio(self) -> float:
        """``F_in / F_on``."""
        return self.F_in / self.F_on if self.F_on > 0 else float("nan")

    @property
    def members(self) -> np.ndarray:
        """All particles of the ring (boundary then inside)."""
        return np.concatenate([self.boundary, self.inside])


def force_rings(
    faces: Faces, n_particles: int, edge_sign: np.ndarray, edge_absN: np.ndarray
) -> list[Ring]:
    """Force rings of one frame (definition in the module docstring).

    Parameters
    ----------
    faces : Faces
        Faces of the planar embedding.
    n_particles : int
        Number of particles.
    edge_sign : numpy.ndarray
        (E,) sign (-1, 0, +1) of ``N_s`` of each embedded edge (the edges ``faces`` was built
        from).
    edge_absN : numpy.ndarray
        (E,) ``|N_s|`` of each embedded edge.

    Returns
    -------
    list of Ring
    """
    rings: list[Ring] = []
    n_faces = faces.n
    if n_faces == 0:
        return rings
    ef = faces.edge_faces
    # each half-edge (in walk order) knows its edge; the twin's face is the other side
    he_other = np.where(
        ef[faces.he_edge, 0] == faces.he_face, ef[faces.he_edge, 1], ef[faces.he_edge, 0]
    )
    # a half-edge whose edge has the same face both sides: other == own face (fine)
    for s in (1, -1):
        merge = edge_sign == -s
        g = coo_matrix(
            (np.ones(int(merge.sum()), dtype=np.int8), (ef[merge, 0], ef[merge, 1])),
            shape=(n_faces, n_faces),
        )
        n_reg, region = connected_components(g, directed=False)
        bad = np.zeros(n_reg, dtype=bool)
        bad[region[~faces.closed]] = True
        r0, r1 = region[ef[:, 0]], region[ef[:, 1]]
        same = r0 == r1
        # inside edges must be -s; boundary edges must be s
        bad[r0[same & (edge_sign != -s)]] = True
        wrong_bnd = ~same & (edge_sign != s)
        bad[r0[wrong_bnd]] = True
        bad[r1[wrong_bnd]] = True
        n_face_reg = np.bincount(region, minlength=n_reg)
        cand = ~bad & (n_face_reg >= 2)
        if not np.any(cand):
            continue
        # particles strictly inside: every face around them in one region
        he_reg = region[faces.he_face]
        vmin = np.full(n_particles, n_reg, dtype=np.int64)
        vmax = np.full(n_particles, -1, dtype=np.int64)
        np.minimum.at(vmin, faces.he_origin, he_reg)
        np.maximum.at(vmax, faces.he_origin, he_reg)
        interior = (vmin == vmax) & (vmax >= 0)
        n_in = np.bincount(vmin[interior], minlength=n_reg)
        e_in = np.bincount(r0[same], minlength=n_reg)
        euler = n_in - e_in + n_face_reg
        # boundary half-edges: own region differs from the other side's
        bnd = he_reg != region[he_other]
        b_reg = he_reg[bnd]
        b_org = faces.he_origin[bnd]
        n_bnd = np.bincount(b_reg, minlength=n_reg)
        pair = np.unique(b_reg.astype(np.int64) * n_particles + b_org)
        n_bnd_vert = np.bincount(pair // n_particles, minlength=n_reg)
        ok = cand & (n_in >= 1) & (euler == 1) & (n_bnd == n_bnd_vert) & (n_bnd >= 3)
        if not np.any(ok):
            continue
        b_dst = faces.he_dest[bnd]
        b_edge = faces.he_edge[bnd]
        for r in np.flatnonzero(ok):
            sel = b_reg == r
            org, dst, edg = b_org[sel], b_dst[sel], b_edge[sel]
            succ = dict(zip(org.tolist(), dst.tolist()))
            cycle = [int(org[0])]
            while len(cycle) <= len(org):
                nxt = succ[cycle[-1]]
                if nxt == cycle[0]:
                    break
                cycle.append(nxt)
            if len(cycle) != len(org):  # two boundary loops: not a simple ring
                continue
            inner_edges = np.flatnonzero(same & (r0 == r))
            rings.append(
                Ring(
                    sign=s,
                    boundary=np.array(cycle, dtype=np.int64),
                    inside=np.flatnonzero(interior & (vmin == r)),
                    boundary_edges=np.unique(edg),
                    inside_edges=inner_edges,
                    F_on=float(np.mean(edge_absN[np.unique(edg)])),
                    F_in=float(np.mean(edge_absN[inner_edges]))
                    if len(inner_edges)
                    else float("nan"),
                )
            )
    return rings
