"""Which discs of a state the fix's CG leaves unresolved: ``sinternet check-solve``.

At a tolerance ``tol``, CG preconditioned with M^-1 (what fix sinter/overdamped runs) resolves
the bulk of a layer but can miss its near-mechanisms: floppy groups of rim discs whose
stiffness is 1e-13 of the largest, which the converged solution moves hundreds of times faster
than the median disc (doc/findings.md, "near-mechanisms at the rim"). The residual cannot show
them: their part of the residual is below any practical tolerance.

:func:`check_state` solves the static problem of a state twice, independently of the C++:

1. as the fix solves it (:func:`~sinternet.soft_modes.solvers.pcg` with M^-1, to ``tol``);
2. resolved: by a sparse direct solve with the null space made explicit
   (:mod:`sinternet.soft_modes.direct`; a second step of iterative refinement gives its own
   uncertainty). CG deflated by the local soft modes is no substitute: it stops on the
   residual, and the residual does not see an error along a mode of stiffness 1e-13.

and compares the translational velocities disc by disc. The comparison holds for the state
only: over a run the error of every step adds up in the positions.

Examples
--------
A compact 19-disc hexagon with sintered necks has no floppy rim: M^-1-CG at the fix's
default tolerance finds the resolved velocities.

>>> import numpy as np
>>> from sinternet.packing import regular_packing
>>> p = regular_packing(19, h0_over_R=0.01)
>>> c = check_state(p.positions, p.radii, tol=1e-6)
>>> c.resolved, c.flagged
(True, 0)
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from sinternet.config import OD_PRECONDS
from sinternet.errors import UserError
from sinternet.physics import COPPER, Material
from sinternet.soft_modes.direct import direct_solve
from sinternet.soft_modes.floppy import NULL_SHARE, FloppyModes, floppy_modes, null_part
from sinternet.soft_modes.rigid_sets import rigid_sets
from sinternet.soft_modes.solvers import ShiftedFactor, mass_error, mass_preconditioner, pcg
from sinternet.soft_modes.viscous_system import ViscousSystem, viscous_system

#: rule 4 of the rigid sets only for body triangles at least this far from collinear: nearly
#: collinear pins make a near-mechanism inside a set that is rigid in theory (its stiffness
#: falls as the square of their distance from a line), which the floppy components must hold
STIFF_TRIANGLES = 1e-2
#: local modes below this share of lambda_max and above the null level are near-mechanisms
NEAR = 1e-9
#: a local mode below this share of lambda_max is within 10x of the level (NULL_SHARE) where
#: double precision cannot tell a near-mechanism from a mechanism: the share of the answer it
#: carries is uncertain (the local value is, moreover, an upper bound of the global one)
PRECISION_FLOOR = 1e-13
#: the state is resolved when the mass-norm error is at most this share ...
MISS_LIMIT = 0.01
#: ... and no disc's velocity error exceeds this multiple of the RMS disc speed (near-mechanisms
#: the CG misses make it 25-40 at 8 000 discs; the rest stay below 0.1)
DISC_LIMIT = 1.0
#: the discs listed in the report
WORST = 10
#: how the report names the fix's preconditioners (run.od_precond's values)
PRECOND_NAMES = {"globalmass": "M^-1 CG", "factor": "CG with the factor of C + beta M"}
#: precond factor's shift (the fix's default)
FACTOR_SHIFT = 1.0e-9


@dataclass
class SolveCheck:
    """What :func:`check_state` found (speeds in m/s, times in s).

    ``missed``: ||v_tol - v_ref||_M / ||v_ref||_M; ``uncertainty``: the change of the
    resolved solution by a second step of iterative refinement (mass norm, relative);
    ``flagged``: the discs whose velocity error exceeds DISC_LIMIT times ``speed_rms``;
    ``drift_time``: 0.01 R / (velocity error) of the worst disc, the simulated time in which it
    would be 0.01 R off if the state held; ``worst``: up to WORST discs as (index, error
    speed, error / speed_rms), worst first.
    """

    discs: int
    tol: float
    core_share: float
    components: int
    largest_component: int
    mechanisms: int
    near_mechanisms: int
    softest: float
    iterations: int
    missed: float
    uncertainty: float
    speed_rms: float
    flagged: int
    drift_time: float
    worst: list = field(default_factory=list)
    precond: str = "globalmass"

    @property
    def at_precision_floor(self) -> bool:
        """Whether the softest local mode is within 10x of what double precision resolves."""
        return self.softest < PRECISION_FLOOR

    @property
    def resolved(self) -> bool:
        """Whether the fix's solve at ``tol`` is within MISS_LIMIT and DISC_LIMIT."""
        return self.missed <= MISS_LIMIT and self.flagged == 0

    def as_dict(self) -> dict:
        """Plain values, for JSON."""
        out = asdict(self)
        out["resolved"] = self.resolved
        out["at_precision_floor"] = self.at_precision_floor
        return out


def check_state(
    x: np.ndarray,
    radii: np.ndarray,
    tol: float = 1e-6,
    material: Material = COPPER,
    amin: float = 0.01,
    maxiter: int = 200000,
    masses: np.ndarray | None = None,
    precond: str = "globalmass",
) -> SolveCheck:
    """Compare the fix's static solve at ``tol`` with the resolved one, at positions ``x``
    (:func:`check_tols` with one tol)."""
    return check_tols(x, radii, [tol], material, amin, maxiter, masses, precond)[0]


def check_tols(
    x: np.ndarray,
    radii: np.ndarray,
    tols: list[float],
    material: Material = COPPER,
    amin: float = 0.01,
    maxiter: int = 200000,
    masses: np.ndarray | None = None,
    precond: str = "globalmass",
) -> list[SolveCheck]:
    """Compare the fix's static solve at each of ``tols`` with the resolved one (solved once),
    at positions ``x``.

    Parameters
    ----------
    x : ndarray, shape (n, 2)
        Disc centres, m.
    radii : ndarray, shape (n,)
        Disc radii, m.
    tols : list of float
        The fix's ``tol`` values (relative to the contacts' sintering forces).
    material : Material
        The law's data.
    amin : float
        The fix's neck floor (``pair_style sinter/coble amin``).
    maxiter : int
        Iteration limit of each solve.
    masses : ndarray, shape (n,), optional
        The run's masses (they weigh the preconditioner and the mechanisms); default copper's
        4/3 pi R^3 rho.
    precond : {"globalmass", "factor"}
        The fix's preconditioner: M^-1, or the factor of C + beta M (``precond factor``,
        beta = FACTOR_SHIFT lambda_max).

    Returns
    -------
    list of SolveCheck

    Raises
    ------
    UserError
        No necks, or a solve that does not converge within ``maxiter``.
    """
    x, radii = np.asarray(x, dtype=float)[:, :2], np.asarray(radii, dtype=float)
    for tol in tols:
        if not tol > 0:
            raise UserError(f"check-solve: tol must be positive, not {tol!r}")
    system = viscous_system(x, radii, material, amin, masses=masses)
    if len(system.i) == 0:
        raise UserError("check-solve: the state has no necks: nothing to solve")
    if precond not in OD_PRECONDS:
        raise UserError(
            f"check-solve: precond must be one of {', '.join(OD_PRECONDS)}, not {precond!r}"
        )
    resolved = resolve(system, x)
    return [compare(system, resolved, radii, tol, maxiter, precond) for tol in tols]


def compare(
    system: ViscousSystem,
    resolved: Resolved,
    radii: np.ndarray,
    tol: float,
    maxiter: int,
    precond: str = "globalmass",
) -> SolveCheck:
    """The fix's solve of ``system`` at ``tol`` (with its ``precond``) against the resolved
    one.

    Raises
    ------
    UserError
        The fix's solve does not converge within ``maxiter``.
    """
    pc = ShiftedFactor(system, FACTOR_SHIFT) if precond == "factor" else mass_preconditioner(system)
    fast, its = _solve(system, pc, tol, maxiter, "the fix's")
    fast = fast - null_part(resolved.modes, fast)
    return _compare(system, resolved, radii, tol, fast, its, precond)


@dataclass
class Resolved:
    """The resolved solve of :func:`resolve` (velocities mass-orthogonal to the null basis)."""

    v: np.ndarray
    refinement: float  # the change of a second step of iterative refinement (mass norm)
    modes: FloppyModes
    labels: np.ndarray  # the rigid sets (STIFF_TRIANGLES)


def resolve(system: ViscousSystem, x: np.ndarray) -> Resolved:
    """C V = b solved directly (:func:`~sinternet.soft_modes.direct.direct_solve`), with the
    null space from the floppy components of the rigid sets (STIFF_TRIANGLES).

    Raises
    ------
    UserError
        The direct solve misses a mechanism.
    """
    labels = rigid_sets(len(x), system.i, system.j, system.pins, STIFF_TRIANGLES)
    modes = floppy_modes(system, x, labels)
    core = labels == np.argmax(np.bincount(labels))
    direct = direct_solve(system, modes, core)
    return Resolved(direct.v, direct.refinement, modes, labels)


def _solve(system: ViscousSystem, precondition, tol: float, maxiter: int, which: str):
    v, its = pcg(system, precondition, tol, maxiter)
    if its > maxiter:
        raise UserError(
            f"check-solve: {which} solve did not converge to tol {tol:g} in {maxiter} "
            "iterations; raise --maxiter"
        )
    return v, its


def _compare(
    system, resolved: Resolved, radii, tol: float, v, its: int, precond: str = "globalmass"
) -> SolveCheck:
    vr, modes = resolved.v, resolved.modes
    n = len(radii)
    err = np.hypot(*(v - vr).reshape(n, 3)[:, :2].T)
    speed = np.hypot(*vr.reshape(n, 3)[:, :2].T)
    speed_rms = float(np.sqrt(np.mean(speed**2)))
    share = err / speed_rms if speed_rms > 0 else np.zeros(n)
    order = np.argsort(-err)[:WORST]
    values = np.concatenate(modes.values) if modes.values else np.zeros(0)
    soft = values[values >= NULL_SHARE]
    worst_err = float(err[order[0]])
    return SolveCheck(
        discs=n,
        tol=tol,
        core_share=float(np.max(np.bincount(resolved.labels)) / n),
        components=modes.components,
        largest_component=modes.largest,
        mechanisms=int(modes.null.shape[1]) - 3,
        near_mechanisms=int(np.sum(soft < NEAR)),
        softest=float(soft.min()) if len(soft) else 1.0,
        iterations=its,
        missed=mass_error(v, vr, system.mass),
        uncertainty=resolved.refinement,
        speed_rms=speed_rms,
        flagged=int(np.sum(share > DISC_LIMIT)),
        drift_time=float(0.01 * radii[order[0]] / worst_err) if worst_err > 0 else float("inf"),
        worst=[(int(k), float(err[k]), float(share[k])) for k in order],
        precond=precond,
    )


def report_lines(check: SolveCheck, ids: np.ndarray | None = None) -> list[str]:
    """The check as text; ``ids`` maps disc indices to atom ids."""
    c = check
    tag = (lambda k: int(ids[k])) if ids is not None else (lambda k: k)
    verdict = "resolved" if c.resolved else "NOT resolved"
    lines = [
        f"discs {c.discs}: {c.core_share:.1%} in the largest rigid set, {c.components} floppy "
        f"components (largest {c.largest_component} discs), {c.mechanisms} local mechanisms, "
        f"{c.near_mechanisms} near-mechanisms below {NEAR:g} lambda_max (softest {c.softest:.2g})",
        f"fix's solve ({PRECOND_NAMES[c.precond]}, tol {c.tol:g}): {c.iterations} iterations; "
        "resolved solve "
        f"(sparse direct): refinement changes it by {c.uncertainty:.2g}",
        f"{verdict} at tol {c.tol:g}: misses {100 * c.missed:.3g} % of the mass norm; {c.flagged} discs "
        f"off by more than {DISC_LIMIT:g} x the RMS speed {c.speed_rms:.3g} m/s",
    ]
    if c.worst and c.worst[0][1] > 0:
        lines.append(
            f"worst disc {tag(c.worst[0][0])}: 0.01 R off after {c.drift_time:.3g} s if the "
            "state held"
        )
    if c.at_precision_floor:
        lines.append(
            f"the softest local mode, {c.softest:.2g} lambda_max, is within 10x of what double "
            "precision tells from a mechanism: how much of the motion it carries, and so the "
            "figures above, are uncertain"
        )
    if not c.resolved:
        lines.append("  disc      error (m/s)   error / RMS speed")
        lines += [f"  {tag(k):<8d}  {e:.3e}     {s:.3g}" for k, e, s in c.worst if e > 0]
        lines.append(
            "these discs move along near-mechanisms that CG at this tol does not resolve: "
            "run fix sinter/overdamped with tol 1e-8 (run.od_tol) where they matter"
        )
    return lines
