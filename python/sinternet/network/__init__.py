"""Contact and force networks of a frame: graphs, polygons and pores, chains, rings, events.

Each submodule documents its definitions in its docstring:

* :mod:`~sinternet.network.graphs` - frame -> networkx graph;
* :mod:`~sinternet.network.polygons` - planar embedding, faces, pore areas, polygon lineage;
* :mod:`~sinternet.network.forces` - high-force contacts, chains and force rings;
* :mod:`~sinternet.network.events` - new contacts, and tracking of chains and rings.
"""

from sinternet.network.events import OverlapTracker, contact_keys, new_contacts
from sinternet.network.forces import (
    Chains,
    Ring,
    force_chains,
    force_rings,
    high_force_mask,
    mean_abs,
)
from sinternet.network.graphs import contact_rows, frame_graph
from sinternet.network.polygons import (
    Faces,
    OpenPolygons,
    lens_area,
    open_polygons,
    planar_faces,
    planarize,
    pore_areas,
)
from sinternet.network.tracking import PolygonTracker

__all__ = [
    "Chains",
    "Faces",
    "OpenPolygons",
    "OverlapTracker",
    "Ring",
    "PolygonTracker",
    "contact_keys",
    "contact_rows",
    "force_chains",
    "force_rings",
    "frame_graph",
    "high_force_mask",
    "lens_area",
    "mean_abs",
    "new_contacts",
    "open_polygons",
    "planar_faces",
    "planarize",
    "pore_areas",
]
