"""The soft modes of a sintered layer, and whether the fix's CG resolves them.

The viscous matrix C of a near-isostatic layer has mechanisms (its null space: rigid motions,
discs rolling on single necks) and near-mechanisms (floppy groups of rim discs with a stiffness
down to 1e-13 of the largest). This package finds them locally and checks, at a state, what
CG at the fix's tolerance misses:

- :mod:`~sinternet.soft_modes.viscous_system`: C, b and M in Python, independently of the C++;
- :mod:`~sinternet.soft_modes.rigid_sets`: sets of discs that the necks make rigid;
- :mod:`~sinternet.soft_modes.floppy`: the mechanisms and soft modes of the floppy components;
- :mod:`~sinternet.soft_modes.solvers`: CG as the fix runs it, and deflated CG;
- :mod:`~sinternet.soft_modes.check`: the check (:func:`~sinternet.soft_modes.check.check_state`);
- :mod:`~sinternet.soft_modes.command`: ``sinternet check-solve``.

The submodules are imported on use (``sinternet`` starts without scipy).
"""
