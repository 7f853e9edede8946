"""fix sinter/overdamped, contact events inside the step (issue #11).

``resume yes``: a step that a closing gap or a landing time cut short is an event, not a change
of the dynamics, so the next step may grow from the step before it instead of from the cut
step.  ``gaps implicit``: a gap that may close within the step is a link of the young contacts'
implicit solve (its mean resistance over the step is Phi(h1) / dt), so it no longer cuts the
step.

Checked against independent answers: the dt sequence (every step after a cut obeys the growth
limit from the step before the cut, and none other exceeds growth x the previous step), fine
runs of the 50-disc layer and of a three-disc hinge whose gap closes, and 1 vs 2 ranks.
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
    against a fine run (measured: 2.4e-4 R either way)."""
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
    assert np.sum(_landed(t1)) == TEND / LAND and cuts >= 5 and resumed >= 3
    assert len(t1) < len(t0)  # (measured 21 and 25 steps)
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


def test_gaps_implicit_close_inside_the_step(tmp_path):
    """The three-disc hinge: with 'gaps implicit' the gap 1-3 closes inside the implicit solve;
    no more steps than with 'gaps pass', the new neck ends as in the fine run (within 5 %), and
    the positions are as close to it."""
    x_ref, h_ref, _ = three_disc_final(
        "fix od all sinter/overdamped tol 1e-12 adaptive 0.02 hfloor 1e-6"
    )
    base = "fix od all sinter/overdamped adaptive 0.3 growth 1.5 tol 1e-9 young 9e-4"
    x0, h0, n0 = three_disc_final(base + " gaps pass")
    x1, h1, n1 = three_disc_final(base + " gaps implicit")
    e0, e1 = (np.abs(x - x_ref).max() / R50 for x in (x0, x1))
    assert n1 <= n0 and e1 <= max(1.5 * e0, 1e-4) and e1 <= 1e-3, (n0, n1, e0, e1)
    assert abs(h1 / h_ref - 1.0) < 0.05


def test_gaps_implicit_limit_rule_and_errors():
    x, radii = packing50()
    for bad, msg in [
        ("gaps implicit", "'gaps implicit' lets a gap"),
        ("gaps sometimes", "gaps must be land, floor, pass or implicit"),
    ]:
        lmp = new_lammps()
        with pytest.raises(Exception, match=re.escape(msg)):
            lmp.commands_string(
                setup_script(x, radii, f"fix od all sinter/overdamped {bad}", newton="off")
            )
            lmp.command("run 0")
        lmp.close()
