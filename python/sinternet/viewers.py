"""Opening a run in OVITO: the tested recipe (the ``ovito`` module is optional, not a dependency).

In the OVITO desktop application: *Load File* ``atoms.dump`` (particles: the columns are
recognised as Particle Identifier, Position, Velocity, Radius, Force, Angular Velocity, Torque),
then *Add modification -> Load trajectory* with ``contacts.dump`` (the LAMMPS dump local reader),
mapping its columns to the bond properties ``Particle Identifiers.1``, ``Particle
Identifiers.2``, ``Length``, ``N_s``, ``T_s``, ``Neck Radius``, ``Overlap``, ``Overlap Rate``:
the contacts become bonds that carry the normal force ``N_s`` (> 0 repulsive), e.g. for a
*Color coding* of the bonds by N_s.  In Python (``pip install ovito``; it runs headless)::

    from sinternet.viewers import ovito_pipeline
    pipeline = ovito_pipeline("runs/paper500")
    data = pipeline.compute(frame)            # data.particles["Force"], .bonds["N_s"], ...
"""

from __future__ import annotations

from pathlib import Path

from .errors import UserError

#: OVITO bond properties of the columns of contacts.dump (id1 id2 r N_s T_s a h hdot).
CONTACT_COLUMNS = [
    "Particle Identifiers.1",
    "Particle Identifiers.2",
    "Length",
    "N_s",
    "T_s",
    "Neck Radius",
    "Overlap",
    "Overlap Rate",
]


def ovito_pipeline(run_dir: str | Path):
    """An OVITO pipeline of a run: particles from atoms.dump, contact bonds from contacts.dump.

    Raises
    ------
    UserError
        The ``ovito`` module is not installed, or the dumps are missing.
    """
    try:
        from ovito.io import import_file
        from ovito.modifiers import LoadTrajectoryModifier
    except ImportError:
        raise UserError("the ovito Python module is not installed (pip install ovito)") from None
    run_dir = Path(run_dir)
    atoms, contacts = run_dir / "atoms.dump", run_dir / "contacts.dump"
    for p in (atoms, contacts):
        if not p.is_file():
            raise UserError(f"{p} not found")
    pipeline = import_file(str(atoms))
    bonds = LoadTrajectoryModifier()
    bonds.source.load(str(contacts), columns=CONTACT_COLUMNS)
    pipeline.modifiers.append(bonds)
    return pipeline
