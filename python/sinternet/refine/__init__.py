"""Dense output around force-network events (Wang & Chen, Fig. 7 and Fig. 8): ``sinternet refine``.

A new high force appears suddenly (Fig. 7) and a high-force chain decays gradually (Fig. 8);
the coarse frames of a run (``frames = 200`` over the run) see such an event only as a jump from
one frame to the next.  This module resolves them the LAMMPS way, in two passes:

1. **Find the events** in a finished, analysed run (:func:`find_events`, from the run's analysis
   HDF5, see :mod:`sinternet.store`), rank them and keep the ``top`` of each kind.
2. **Re-run a window around each event** (:func:`rerun_window`) from the last restart file at or
   before the window start, with the very same ``in.sinter`` run path as ``sinternet run``
   (the driver's LAMMPS instance with the driver's ``in.sinter`` variables: same script, same
   settings, same mass), but with dense
   dumps *inside the window only*, into ``RUN_DIR/events/<kind>_<k>/``.  The window is then
   analysed with :func:`sinternet.analyze.analyze_run` into its own ``network.h5``, checked
   against the coarse frames it contains (:func:`compare_with_coarse`) and drawn
   (:func:`event_figures`).

Definitions
-----------
Coarse frames
    The analysed frames of the run (rows of ``/series`` in its HDF5); ``F`` of them.
High force
    As in the analysis (:mod:`sinternet.network.forces`): ``|N_s| > high_factor <|N_s|>``, with
    the ``high_factor`` the run was analysed with.
``new_high`` (Fig. 7)
    A contact that is a high-force contact in coarse frame ``k >= 1`` and was not one in frame
    ``k - 1``: either it did not exist (a *new contact* carrying a high force) or its force was
    below the threshold (a *crossing*).  Only frames ``k`` whose predecessor has high forces at
    all count (the packings start with equal necks, hence equal forces: no high force in frame
    0, and the force network's first appearance in frame 1 is not a local event).  Score:
    ``|N_s| / <|N_s|>`` in frame ``k``.
``chain_decay`` (Fig. 8)
    A high-force chain track (:mod:`sinternet.network.events`) seen in at least
    ``min_lifetime`` coarse frames whose last frame ``L`` is before the last frame of the run,
    and that *decays*: in frame ``L + 1`` at most ``decay_fraction`` of the contacts it had in
    frame ``L`` are still high-force contacts (a track that ends because its chain merged into
    another one keeps its high forces and is not a decay), and the mean ``|N_s|`` of those
    contacts falls from ``L`` to ``L + 1`` by the fraction ``drop > 0`` (a lost contact counts
    with no force): the chain's own forces decrease, it is not only overtaken by a rising
    ``<|N_s|>``.  Score: ``size * drop`` (particles in frame ``L`` times the relative drop of
    their forces), then the lifetime, then the mean ``|N_s| / <|N_s|>`` in frame ``L``.
Ranking
    Candidates are sorted by score; the ``top`` highest are kept, at most one per contact
    (``new_high``) and, with ``distinct_frames`` (default), at most one per event frame of each
    kind (so that the windows differ).
Event frame and window
    The event frame ``e`` is ``k`` (``new_high``: first frame with the high force) or ``L``
    (``chain_decay``: last frame with the chain).  The window runs from the coarse frame before
    to the coarse frame after it, ``[e - 1, e + 1]`` (clipped to the run), in steps
    ``[s0, s1]`` and times ``[t0, t1]``.
Dense schedule (:func:`dense_schedule`)
    Explicit integrator (fixed dt): the steps ``round(linspace(s0, s1, frames + 1))`` together
    with the coarse frame steps inside the window, written through ``dump_modify every v_...``
    with an equal-style variable that returns the next step of that list.  Overdamped adaptive
    integrator (steps unknown in advance): the times ``linspace(t0, t1, frames + 1)`` with the
    coarse frame times inside the window, through ``dump_modify every/time v_...`` (LAMMPS
    writes the first step at or after each time; ``tend = t1``, so the fix's ``stoptime`` lands
    the last step exactly on ``t1``).  No frame is written before ``s0`` / ``t0`` or after
    ``s1`` / ``t1``, and no restart file.
Start of a re-run
    The last restart file ``restart.<step>`` of the run with ``step <= s0``.  When the window
    starts before the first restart file, the re-run starts from the run's ``packing.data`` (with
    the run's mass), exactly as the run itself did.  The *lead-in* from there to ``s0`` is
    integrated without output; it is at most ``restart_every`` steps.

Restart files and lead-in cost
    ``sinternet run`` keeps a *sequence* of restart files, ``restart.<step>``, one every
    ``run.restart_every`` steps (default about 10 per run; none is ever deleted or overwritten),
    so no option had to be added: a re-run costs at most ``restart_every`` steps of lead-in plus
    the window.  For a long run with many events, a smaller ``run.restart_every`` (down to
    ``dump_every``) shortens every lead-in at the price of one restart file (~65 kB for 500
    discs) each.  A run without any restart file (``lmp`` without ``-var restart_every``, or one
    killed before its first) is refused unless ``from_start`` is given (every window is then
    re-run from ``packing.data``).

Reproduction (measured; doc/analysis.md, "Dense output around events")
    Explicit integrator: from ``packing.data`` the re-run repeats the run bit for bit.  From a
    restart file, LAMMPS evaluates the velocity-dependent forces of the restart step with
    full-step velocities (the unbroken run used half-step velocities; doc/analysis.md, "split by
    write_restart/read_restart"): on the 50-disc benchmark the coarse frames inside the window
    are reproduced to the dump precision in positions (%.10g) and to <= 2e-6 of ``<|N_s|>`` in
    ``N_s`` (``tests/test_refine.py`` bounds it by 1e-5).  The overdamped integrator restarts
    with an Euler step and its own step sequence, so its frames lie at other times (compared by
    interpolation) and agree to the integration accuracy in positions (~1e-6..1e-4 R; up to
    ~1e-2 R across a new contact) and to the CG tolerance in ``N_s``; its dense frames are at
    most one per step.  Several ranks: the ``N_s`` that ``contacts.dump`` holds for a contact
    between particles of different ranks are evaluated with the ghost's half-step velocity
    (``compute pair/local`` runs after the end of the step), 1-10 % of ``<|N_s|>``; positions
    and velocities do not depend on the ranks, so a 1-rank re-run (``np = 1``, the default)
    gives consistent ``N_s``.

The results of :func:`refine_events` are also written to ``RUN_DIR/events/index.json``;
:func:`event_figures` reads them back (for the report).

The package is split by job: :mod:`~sinternet.refine.events` (pass 1),
:mod:`~sinternet.refine.reruns` (pass 2), :mod:`~sinternet.refine.compare` (the agreement with
the coarse frames), :mod:`~sinternet.refine.figures` (Fig. 7/8, drawn by
:func:`sinternet.plots.event_figure`) and :mod:`~sinternet.refine.run` (the whole pass).
"""

from sinternet.errors import UserError
from sinternet.refine.common import (
    DEFAULT_FRAMES,
    DEFAULT_TOP,
    EVENTS_DIR,
    FIGURE_OF,
    INDEX_NAME,
    KINDS,
    SCHEDULE_VARIABLE,
    SPEC_NAME,
    WINDOW_NAME,
    find_analysis,
    json_ready,
)
from sinternet.refine.compare import compare_with_coarse
from sinternet.refine.events import Event, find_events
from sinternet.refine.figures import EventView, event_figures, event_view
from sinternet.refine.reruns import Schedule, choose_start, dense_schedule, rerun_window
from sinternet.refine.run import refine_events

__all__ = [
    "DEFAULT_FRAMES",
    "DEFAULT_TOP",
    "EVENTS_DIR",
    "FIGURE_OF",
    "INDEX_NAME",
    "KINDS",
    "SCHEDULE_VARIABLE",
    "SPEC_NAME",
    "WINDOW_NAME",
    "Event",
    "EventView",
    "Schedule",
    "UserError",
    "choose_start",
    "compare_with_coarse",
    "dense_schedule",
    "event_figures",
    "event_view",
    "find_analysis",
    "find_events",
    "json_ready",
    "refine_events",
    "rerun_window",
]
