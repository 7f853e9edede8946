"""fix sinter/overdamped, contact events inside the step (issue #11).

``resume yes``: a step that a closing gap or a landing time cut short is an event, not a change
of the dynamics, so the next step may grow from the step before it instead of from the cut
step.  With every growing contact implicit (young 0.5) and gaps passing into contact, a gap
closed fast must still form its contact as a fine run does.

Checked against independent answers: the dt sequence (every step after a cut obeys the growth
limit from the step before the cut, and none other exceeds growth x the previous step), fine
runs of the 50-disc layer, of a three-disc hinge whose gap closes and of a gap closed fast.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from odlaw import R50, packing50, setup_script
from test_overdamped_young import three_disc_final

from sinternet.lammps_env import new_lammps

GROWTH = 1.2
LAND = 500.0
TEND = 3000.0


def layer_steps(extra: str):
    """The 50-disc layer to TEND with young contacts and landings every LAND: (time, dt) of
    every step, and the final positions."""
    x, radii = packing50()
    fix = (
        f"fix od all sinter/overdamped tol 1e-6 adaptive 0.1 growth {GROWTH} {extra} "
        f"landevery {LAND} stoptime {TEND}"
    )
    lmp = new_lammps()
    lmp.commands_string(setup_script(x, radii, fix, newton="off") + "timestep 1e-2\n")
    lmp.command("run 0 post no")
    rows = []
    while lmp.get_thermo("time") < TEND * (1 - 1e-12):
        lmp.command("run 1 pre no post no")
        rows.append((lmp.get_thermo("time"), lmp.get_thermo("dt")))
    nlocal = lmp.extract_global("nlocal")
    ids = np.array(lmp.numpy.extract_atom("id")[:nlocal])
    xf = np.array(lmp.numpy.extract_atom("x")[:nlocal])[np.argsort(ids), :2]
    lmp.close()
    t = np.array(rows)[:, 0]
    return t, np.diff(np.concatenate([[0.0], t])), xf


def _landed(t: np.ndarray) -> np.ndarray:
    k = t / LAND
    return np.abs(k - np.round(k)) < 1e-9 * np.maximum(k, 1.0)


def test_resume_returns_to_the_step_before_a_landing():
    """Young contacts on every contact (young 0.5, gaps pass): the steps grow by the growth
    limit and land on the multiples of LAND.  Without resume every step is at most growth x the
    one before; with resume the step after a landing that cut the step short grows from the step
    before the landing.  The positions move by less than the integration error of the setting
    against a fine run (measured: 1.6e-4 and 2.3e-4 R; 17 and 15 steps, 11 cuts, 2 resumed)."""
    young = "young 0.5 gaps pass"
    _, _, x_ref = layer_steps("tol 1e-10 adaptive 0.01")
    t0, dt0, x0 = layer_steps(young)
    t1, dt1, x1 = layer_steps(young + " resume yes")
    assert np.all(dt0[1:] <= GROWTH * dt0[:-1] * (1 + 1e-9))
    # the base of each step: the previous step, or after a step shorter than growth x its base
    # (cut by a landing: the step before a landing is halved, the landing one ends on it) the
    # larger of the two
    base, cuts, resumed = dt1[0], 0, 0
    for k in range(1, len(t1)):
        assert dt1[k] <= GROWTH * base * (1 + 1e-9), k
        resumed += bool(dt1[k] > GROWTH * dt1[k - 1] * (1 + 1e-9))
        cut = dt1[k] < GROWTH * base * (1 - 1e-9)
        cuts += bool(cut)
        base = max(dt1[k], base) if cut else dt1[k]
    assert np.sum(_landed(t1)) == TEND / LAND and cuts >= 5 and resumed >= 2
    assert len(t1) < len(t0)
    e0, e1 = (np.abs(x - x_ref).max() / R50 for x in (x0, x1))
    assert e0 < 1e-3 and e1 <= 1.5 * e0, (e0, e1)


def test_resume_keeps_a_closing_hinge_accurate():
    """Three discs, 1 and 3 closing a gap as 1-2 and 2-3 sinter, to 2000 s: with young
    contacts and gaps passing, resume takes no more steps and ends as close to a fine run as
    without it (measured: 19 and 19 steps, 6.3e-4 and 6.3e-4 R)."""
    x_ref, _, _ = three_disc_final(
        "fix od all sinter/overdamped tol 1e-12 adaptive 0.02 hfloor 1e-6"
    )
    base = "fix od all sinter/overdamped adaptive 0.3 growth 1.5 tol 1e-9 young 9e-4 gaps pass"
    x0, h0, n0 = three_disc_final(base)
    x1, h1, n1 = three_disc_final(base + " resume yes")
    e0, e1 = (np.abs(x - x_ref).max() / R50 for x in (x0, x1))
    assert n1 <= n0 and e1 <= 1e-3 and h1 > 0.005 * R50


def test_resume_keyword_error():
    x, radii = packing50()
    lmp = new_lammps()
    with pytest.raises(Exception, match=re.escape("resume must be yes or no")):
        lmp.commands_string(
            setup_script(x, radii, "fix od all sinter/overdamped resume maybe", newton="off")
        )
    lmp.close()


def fast_closing_discs(hab: float = 1e-6, had: float = 1e-3, gap: float = 2e-4) -> np.ndarray:
    """Discs A, B with a new neck (overlap hab R: a fast start) and D sintered to A (had R),
    a gap of gap R from B: as A runs at B, D closes on B fast."""
    R = R50
    a_, b_ = np.array([-(2 * R - hab * R), 0.0]), np.array([0.0, 0.0])
    d_ad, d_db, d_ab = 2 * R - had * R, 2 * R + gap * R, 2 * R - hab * R
    along = (d_ad**2 - d_db**2 + d_ab**2) / (2 * d_ab)
    return np.array([a_, b_, a_ + np.array([along, np.sqrt(d_ad**2 - along**2)])])


def fast_closing_overlap(fix: str, tend: float) -> tuple[float, int]:
    """h_DB / R at tend, and the steps taken."""
    R = R50
    lmp = new_lammps()
    lmp.commands_string(
        setup_script(
            fast_closing_discs(), np.full(3, R), fix + f" stoptime {tend}", half=1e-3, newton="off"
        )
        + f"timestep 1e-3\nvariable h equal {2 * R!r}-sqrt((x[2]-x[3])^2+(y[2]-y[3])^2)\n"
    )
    lmp.command("run 0 post no")
    steps = 0
    while lmp.get_thermo("time") < tend and steps < 100000:
        lmp.command("run 1 pre no post no")
        steps += 1
    h = lmp.extract_variable("h") / R
    lmp.close()
    return h, steps


@pytest.mark.parametrize("tend", [1.0, 10.0])
def test_fast_closing_gap_forms_its_contact(tend):
    """A gap closed fast by a new neck's start elsewhere (disc D carried on B by A's fast new
    neck with B): with every growing contact implicit, gaps passing and resume, the contact D-B
    forms and grows as in a fine run (measured: h 8.7e-4 against 8.9e-4 R at 1 s, 2.08e-3
    against 2.08e-3 R at 10 s, in 6 and 16 steps against 840 and 883).  (A variant that solved
    such gaps inside the implicit step without their pull, tried this round, left the gap open:
    -2.5e-5 R at 1 s, -1.6e-3 R at 10 s.)"""
    h_ref, _ = fast_closing_overlap(
        "fix od all sinter/overdamped tol 1e-12 adaptive 0.02 hfloor 1e-7", tend
    )
    h, steps = fast_closing_overlap(
        "fix od all sinter/overdamped adaptive 0.1 tol 1e-9 young 0.5 gaps pass resume yes", tend
    )
    assert h_ref > 5e-4 and abs(h / h_ref - 1.0) < 0.05 and steps <= 20, (h, h_ref, steps)
    # gaps implicit: the gap closes inside a step, its pull from the closing time on (measured:
    # h 8.74e-4 and 2.078e-3 R, 1.6 % and 0.07 % off, in 4 and 12 steps: the first step lands
    # on the gap, the next returns to the scale of the established neck A-D, and the new neck
    # D-B's fast start falls inside it)
    h, steps = fast_closing_overlap(
        "fix od all sinter/overdamped adaptive 0.1 tol 1e-9 young 0.5 gaps implicit resume yes",
        tend,
    )
    assert abs(h / h_ref - 1.0) < 0.03 and steps <= 15, (h, h_ref, steps)
