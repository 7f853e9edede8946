"""Readers for the two dump files that ``inputs/in.sinter`` writes, streamed frame by frame.

``atoms.dump`` (``dump custom``, ``dump_modify sort id``, no ``ITEM: TIME``) is read through
MDAnalysis (:class:`MDAnalysis.coordinates.LAMMPS.DumpReader`): positions, velocities and forces
from its own columns, ``radius``, ``omegaz`` and ``tqz`` as *additional columns*.  MDAnalysis
keeps positions, velocities and forces in float32 (relative precision ~6e-8, i.e. ~1e-10 m on a
1 cm layer: fine for the geometry, well below any overlap ``h`` of interest).

``contacts.dump`` (``dump local``) is read by :class:`LocalDumpReader`, a streaming parser of our
own: rows in no fixed order, each contact once, ids in either order; the pair is keyed as
``(min id, max id)`` and the rows of each frame are sorted by that key.  Columns ``id1 id2 r N_s
T_s a h hdot`` (or the raw LAMMPS names ``c_ids[1] c_ids[2] c_pc[1] ... c_pc[6]``, mapped in that
order).  ``ITEM: TIME`` is optional.

Both readers (and ``.gz`` files):

* yield one frame at a time (memory O(one frame));
* keep the *later* of two consecutive frames with the same timestep (a restarted run appends and
  rewrites its first step); a timestep that goes backwards is an error;
* warn about a truncated last frame and skip it (the complete frames are still read);
* raise :class:`sinternet.errors.UserError` (one line) for a missing or empty file, a missing
  column (named) or malformed data.

:func:`paired_frames` walks both files together and checks that they hold the same timesteps,
naming the first mismatch.  Where float32 is too coarse (comparing a dense re-run with its run
to 1e-7 R, :mod:`sinternet.refine`), :func:`read_text_frames` parses any dump as text in float64.
"""

from sinternet.dumps.atoms import (
    OPTIONAL_ATOM_COLUMNS,
    REQUIRED_ATOM_COLUMNS,
    AtomDumpReader,
    AtomFrame,
)
from sinternet.dumps.base import TruncatedFrameWarning
from sinternet.dumps.local import (
    CONTACT_COLUMNS,
    RAW_CONTACT_COLUMNS,
    ContactFrame,
    LocalDumpReader,
)
from sinternet.dumps.pairing import find_dumps, paired_frames, run_timestep
from sinternet.dumps.text import TextFrame, open_text, read_text_frames, truncate_dump

__all__ = [
    "AtomDumpReader",
    "AtomFrame",
    "CONTACT_COLUMNS",
    "ContactFrame",
    "LocalDumpReader",
    "OPTIONAL_ATOM_COLUMNS",
    "RAW_CONTACT_COLUMNS",
    "REQUIRED_ATOM_COLUMNS",
    "TextFrame",
    "TruncatedFrameWarning",
    "find_dumps",
    "open_text",
    "paired_frames",
    "read_text_frames",
    "run_timestep",
    "truncate_dump",
]
