"""Names, defaults and small helpers shared by the parts of :mod:`sinternet.refine`."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from sinternet.errors import UserError

#: Event kinds, in the paper's order (Fig. 7, Fig. 8).
KINDS: tuple[str, ...] = ("new_high", "chain_decay")
#: Paper figure of each kind.
FIGURE_OF = {"new_high": "fig7", "chain_decay": "fig8"}
#: Folder of the event windows inside the run directory.
EVENTS_DIR = "events"
#: Index of a refine pass inside ``RUN_DIR/events``.
INDEX_NAME = "index.json"
#: Description of one re-run window inside its folder.
WINDOW_NAME = "refine.json"
#: The spec a re-run worker reads (``python -m sinternet.refine SPEC``).
SPEC_NAME = "refine_spec.json"
#: Default number of dense frame intervals inside a window.
DEFAULT_FRAMES = 30
#: Default number of events of each kind.
DEFAULT_TOP = 3
#: Name of the LAMMPS variable that schedules the dense dumps.
SCHEDULE_VARIABLE = "refine_next"


def find_analysis(run_dir: str | os.PathLike, analysis: str | os.PathLike | None = None) -> Path:
    """The analysis HDF5 of a run: ``analysis``, else ``network.h5`` / ``analysis.h5``.

    Raises
    ------
    UserError
        None found, naming the command that makes one.
    """
    run_dir = Path(run_dir)
    if analysis is not None:
        p = Path(analysis)
        if not p.is_file():
            raise UserError(f"analysis file not found: {p}")
        return p
    for name in ("network.h5", "analysis.h5"):
        if (run_dir / name).is_file():
            return run_dir / name
    raise UserError(
        f"no analysis in {run_dir} (network.h5): run 'sinternet analyze {run_dir} "
        f"--output {run_dir / 'network.h5'}' first (or give --analysis FILE)"
    )


def json_ready(x: Any) -> Any:
    """JSON-ready copy (numpy scalars and arrays, tuples, NaN as null)."""
    if isinstance(x, dict):
        return {str(k): json_ready(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_ready(v) for v in x]
    if isinstance(x, np.ndarray):
        return [json_ready(v) for v in x.tolist()]
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(float(x)) else None
    if isinstance(x, Path):
        return str(x)
    return x
