"""Tests of ``fix sinter/overdamped`` when a gap closes: a new contact forms, the step lands on
it (``gaps land``) or is floored, it stays closed with coarse steps, and ``landevery`` lands on
the output times.  Expected values from the physics, as in ``test_overdamped.py``.
"""

from __future__ import annotations

import numpy as np
import pytest
from odlaw import R50, balance, fix_vector, packing50, setup_script, state, three_discs_closing

from sinternet.lammps_env import new_lammps


def test_new_contact_forms():
    """Three discs: 1-2 and 2-3 sinter, 1 and 3 start 0.005 R apart and touch as the necks
    grow; the new contact forms without NaN or blow-up, forces stay balanced, the new neck
    then grows."""
    R = R50
    x = three_discs_closing(R)
    radii = np.full(3, R)
    lmp = new_lammps()
    lmp.commands_string(
        setup_script(
            x,
            radii,
            "fix od all sinter/overdamped tol 1e-12 adaptive 0.02 stoptime 1000",
            half=1e-3,
        )
        + "timestep 1e-2\nvariable h13 equal "
        f"{2 * R!r}-sqrt((x[1]-x[3])^2+(y[1]-y[3])^2)\n"
    )
    lmp.command("run 0 post no")
    seen = []
    while lmp.get_thermo("time") < 1000.0:
        lmp.command("run 2 pre no post no")
        s = state(lmp)
        assert all(np.all(np.isfinite(a)) for a in s.values())
        assert balance(s) <= 1e-9
        seen.append((lmp.get_thermo("time"), fix_vector(lmp, "od", 3), lmp.extract_variable("h13")))
    seen = np.array(seen)
    assert seen[0, 1] == 2 and seen[-1, 1] == 3
    formed = np.flatnonzero(seen[:, 1] == 3)[0]
    assert np.all(np.diff(seen[formed:, 2]) > 0)  # the new neck grows
    assert seen[-1, 2] < 0.1 * R  # no blow-up
    lmp.close()


def three_disc_contact(gaps: str, alpha: float = 0.02, hfloor: float = 1e-2):
    """The three discs of test_new_contact_forms: (steps, time) when 1-3 first overlap, and
    that overlap / R."""
    R = R50
    x = three_discs_closing(R)
    lmp = new_lammps()
    lmp.commands_string(
        setup_script(
            x,
            np.full(3, R),
            f"fix od all sinter/overdamped tol 1e-12 adaptive {alpha} "
            f"hfloor {hfloor} gaps {gaps} stoptime 1000",
            half=1e-3,
        )
        + f"timestep 1e-2\nvariable h13 equal {2 * R!r}-sqrt((x[1]-x[3])^2+(y[1]-y[3])^2)\n"
    )
    lmp.command("run 0 post no")
    t_before = 0.0
    while lmp.get_thermo("time") < 1000.0:
        t_before = lmp.get_thermo("time")
        lmp.command("run 1 pre no post no")
        if lmp.extract_variable("h13") > 0.0:
            break
    out = (
        lmp.get_thermo("step"),
        t_before,
        lmp.get_thermo("time"),
        lmp.extract_variable("h13") / R,
    )
    lmp.close()
    return out


def test_gap_lands_on_contact():
    """'gaps land': a closing gap closes in one step, landing with the overlap 0.1 alpha hfloor R_p
    (to the accuracy of the predicted closing speed), at the time at which the geometric
    approach of 'gaps floor' (hundreds of steps) finds the contact."""
    alpha, hfloor = 0.02, 1e-3
    steps_land, t0_land, t_land, h_land = three_disc_contact("land", alpha, hfloor)
    steps_floor, t0_floor, t_floor, h_floor = three_disc_contact("floor", alpha, hfloor)
    assert 0.0 < h_land <= 0.15 * alpha * hfloor
    assert h_floor <= 1.5 * alpha * hfloor
    # the contact time: both runs bracket it; the landing step ends within a small overlap's
    # travel after it, the floor run resolves it to within its last (small) step
    assert t0_land < t_floor and t_land > t0_floor
    assert t_land == pytest.approx(t_floor, rel=0.02)
    assert steps_land < 0.7 * steps_floor  # (most of the steps follow the two necks)


def test_new_contact_stays_closed_with_coarse_steps():
    """A new neck with a coarse step control (hfloor 1e-2, adaptive 0.2, growth 1.5): once the
    discs 1 and 3 touch they stay in contact and the neck grows.  (AB2 extrapolating the fast
    motion of the first instants of a neck moved the pair backwards and opened the contact
    again, step after step; such steps are explicit Euler.)"""
    R = R50
    lmp = new_lammps()
    lmp.commands_string(
        setup_script(
            three_discs_closing(R),
            np.full(3, R),
            "fix od all sinter/overdamped tol 1e-10 "
            "adaptive 0.2 hfloor 1e-2 growth 1.5 stoptime 2000",
            half=1e-3,
        )
        + f"timestep 1e-2\nvariable h13 equal {2 * R!r}-sqrt((x[1]-x[3])^2+(y[1]-y[3])^2)\n"
    )
    lmp.command("run 0 post no")
    h13, steps = [], 0
    while lmp.get_thermo("time") < 2000.0 and steps < 5000:
        lmp.command("run 1 pre no post no")
        steps += 1
        h13.append(lmp.extract_variable("h13"))
    lmp.close()
    h13 = np.array(h13)
    first = np.flatnonzero(h13 > 0.0)[0]
    assert np.all(h13[first:] > 0.0), "the new contact opened again"
    assert np.all(np.diff(h13[first:]) >= 0.0)
    assert steps < 200  # (with the contact chattering: thousands)


def test_landevery_lands_on_output_times():
    """'landevery T': the adaptive steps land on every multiple of T (to a few ulp past it) and
    no step is a sliver: the ones next to such a time are at least half the one before."""
    x, radii = packing50()
    lmp = new_lammps()
    lmp.commands_string(
        setup_script(
            x, radii, "fix od all sinter/overdamped adaptive 0.05 landevery 7.5 stoptime 60"
        )
        + "timestep 1e-3\n"
    )
    lmp.command("run 0 post no")
    times, dts = [], []
    while lmp.get_thermo("time") < 60.0 * (1 - 1e-12):
        dts.append(lmp.get_thermo("dt"))
        lmp.command("run 1 pre no post no")
        times.append(lmp.get_thermo("time"))
    lmp.close()
    times, dts = np.array(times), np.array(dts)
    for k in range(1, 9):
        hit = np.abs(times - 7.5 * k)
        j = int(hit.argmin())
        assert hit[j] <= 1e-12 * 7.5 * k, f"no step lands on {7.5 * k}"
        assert times[j] >= 7.5 * k  # on or just past: time >= T holds
        # no sliver: a landing step is at least half the step before it (the one that would
        # have stopped just short was halved instead)
        assert dts[j] >= 0.5 * dts[j - 1] * (1 - 1e-9), (k, dts[j - 1], dts[j])
    assert len(times) > 30  # the steps between landings are the controller's
