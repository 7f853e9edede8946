"""Per-frame contact graphs: particle rows from atom ids, and networkx graphs of a frame.

The analysis itself works on numpy arrays (fast); :func:`frame_graph` builds the networkx view
for users (``sinternet.store.load_frame_graph`` returns it for any stored frame).

Graph layout
------------
Nodes are atom ids, with attributes ``pos`` (x, y in m) and ``radius`` (m).  Edges are contacts,
with attributes ``N_s`` (N, > 0 repulsive), ``T_s`` (N), ``a`` (m), ``h`` (m), ``r`` (m),
``hdot`` (m/s), ``sign`` (+1, 0, -1), ``N_norm = N_s / <|N_s|>`` and ``high`` (bool,
``|N_s| > high_factor <|N_s|>``).  Graph attributes: ``step``, ``time``, ``mean_abs_N``,
``high_factor``.
"""

from __future__ import annotations

from collections.abc import Mapping

import networkx as nx
import numpy as np

from sinternet.errors import UserError
from sinternet.network.forces import high_force_mask


def contact_rows(
    atom_ids: np.ndarray, id1: np.ndarray, id2: np.ndarray, step: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Rows (indices into the increasing ``atom_ids``) of the two ends of each contact.

    Raises
    ------
    UserError
        If a contact names an atom id absent from the per-atom frame.
    """
    n = len(atom_ids)
    rows = []
    for ids in (id1, id2):
        r = np.searchsorted(atom_ids, ids)
        bad = (r >= n) | (atom_ids[np.minimum(r, n - 1)] != ids) if n else np.ones(len(ids), bool)
        if np.any(bad):
            at = f" at step {step}" if step is not None else ""
            raise UserError(
                f"contact dump names atom id {int(ids[bad][0])}{at} "
                "that the atom dump does not have"
            )
        rows.append(r.astype(np.int64))
    return rows[0], rows[1]


def frame_graph(
    ids: np.ndarray,
    pos: np.ndarray,
    radius: np.ndarray,
    contacts: Mapping[str, np.ndarray],
    *,
    high_factor: float = 1.0,
    step: int | None = None,
    time: float | None = None,
) -> nx.Graph:
    """A networkx graph of one frame (layout in the module docstring).

    Parameters
    ----------
    ids, pos, radius : numpy.ndarray
        Atom ids (N,), centres (N, 2) and radii (N,).
    contacts : mapping
        ``id1``, ``id2``, ``N_s`` and optionally ``T_s``, ``a``, ``h``, ``r``, ``hdot`` arrays.
    high_factor : float
        Threshold factor of the ``high`` attribute.
    step, time : optional
        Stored as graph attributes.

    Returns
    -------
    networkx.Graph
    """
    N_s = np.asarray(contacts["N_s"], dtype=float)
    mean = float(np.mean(np.abs(N_s))) if len(N_s) else float("nan")
    g = nx.Graph(step=step, time=time, mean_abs_N=mean, high_factor=high_factor)
    g.add_nodes_from(
        (int(k), {"pos": (float(p[0]), float(p[1])), "radius": float(r)})
        for k, p, r in zip(ids, pos, radius)
    )
    extra = [k for k in ("T_s", "a", "h", "r", "hdot") if k in contacts]
    with np.errstate(invalid="ignore", divide="ignore"):
        norm = N_s / mean
    high = high_force_mask(N_s, high_factor)
    for k in range(len(N_s)):
        attrs = {
            "N_s": float(N_s[k]),
            "sign": int(np.sign(N_s[k])),
            "N_norm": float(norm[k]),
            "high": bool(high[k]),
        }
        for name in extra:
            attrs[name] = float(contacts[name][k])
        g.add_edge(int(contacts["id1"][k]), int(contacts["id2"][k]), **attrs)
    return g
