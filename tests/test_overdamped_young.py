"""fix sinter/overdamped: young contacts (implicit per contact) and 'gaps pass' (issue #11).

A growing contact below ``young R_p`` is integrated with c_n replaced by its mean over the step's
overlap, (Phi(h0 + dt hdot) - Phi(h0)) / (dt hdot) with Phi' = c_n, solved by Newton.  For a free
pair, c_n hdot = F_s, so Phi(h(t)) = Phi(h0) + F_s t exactly, for any step: checked here against
that closed form of the regularised law (amin), computed in Python.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from odlaw import R50, R_BIG, fix_vector, packing50, setup_script, state, three_discs_closing

from sinternet.lammps_env import new_lammps
from sinternet.physics import COPPER, delta_b


def phi(h, rp, amin):
    """Phi(h) = int_0^h c_n(h') dh' of the regularised law c_n = kn max(2 h R_p, (amin R_p)^2)^2."""
    kap = 4.0 * np.pi / (8.0 * delta_b(COPPER)) * rp**2
    hm = 0.5 * amin**2 * rp
    h = np.asarray(h, dtype=float)
    return np.where(h <= hm, kap * hm**2 * h, kap * hm**3 + kap * (h**3 - hm**3) / 3.0)


def free_pair_overlap(t, h0, rp, amin):
    """h(t) of a free pair: Phi(h) = Phi(h0) + F_s t, by bisection."""
    fs = 9.0 / 8.0 * np.pi * rp * COPPER.gamma
    target = phi(h0, rp, amin) + fs * np.asarray(t, dtype=float)
    lo, hi = np.zeros_like(target), np.full_like(target, rp)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        below = phi(mid, rp, amin) < target
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    return 0.5 * (lo + hi)


def free_pair_run(fix: str, h0: float, tend: float, amin: float = 0.01):
    R = R_BIG
    x = np.array([[-R + 0.5 * h0, 0.0], [R - 0.5 * h0, 0.0]])
    lmp = new_lammps()
    lmp.commands_string(
        setup_script(x, np.full(2, R), fix, amin=amin, half=1e-3, newton="off")
        + f"timestep 1e-3\nvariable h equal {2 * R!r}-(x[2]-x[1])\n"
    )
    out = []
    while not out or out[-1][0] < tend:
        lmp.command("run 1 pre no post no")
        out.append(
            (
                lmp.get_thermo("time"),
                lmp.extract_variable("h"),
                lmp.get_thermo("step"),
                fix_vector(lmp, "od", 17),
            )
        )
    newton = fix_vector(lmp, "od", 9)
    lmp.close()
    return np.array(out), newton


def test_young_free_pair_is_exact_at_any_step():
    """A new neck (h0 = 1e-6 R, below the amin plateau) with young contacts: the overlap is the
    closed form of the regularised law at every step, to the solver tolerance, with steps
    limited only by dtmax (the explicit rule holds them to a few % of the neck's age)."""
    h0 = 1e-6 * R_BIG
    out, newton = free_pair_run(
        "fix od all sinter/overdamped tol 1e-10 adaptive 0.3 growth 1.5 young 0.01 dtmax 200",
        h0,
        2000.0,
    )
    t, h, steps, retries = out.T
    ref = free_pair_overlap(t, h0, R_BIG, 0.01)
    assert np.abs(h / ref - 1.0).max() <= 1e-6
    assert h[-1] > 0.002 * R_BIG and 10 <= steps[-1] <= 12  # (the first step at dtmax)
    # (f_od[18]: the steps tried again at another dt; only the first, from timestep 1e-3 up
    # to dtmax in its rounds; every later step's guess is dtmax)
    assert retries[0] >= 1 and np.all(retries == retries[0])
    # one Newton pass per try: its slope, the chord of Phi to the free pair's end, lands the
    # pair there (the tangent c_n(h1) crept to it: 50 passes for these 10 steps)
    assert newton == steps[-1] + retries[-1]
    # the explicit treatment of the same neck: twice the steps and more (measured 24)
    ref_out, _ = free_pair_run(
        "fix od all sinter/overdamped tol 1e-12 adaptive 0.3 growth 1.5", h0, 2000.0
    )
    assert ref_out[-1, 2] >= 2 * steps[-1]
    # ... and it is less accurate (measured 4 % on h at the end)
    assert np.abs(ref_out[-1, 1] / free_pair_overlap(ref_out[-1, 0], h0, R_BIG, 0.01) - 1) > 1e-4


def wall_closing_run(fix: str, gap: float, speed: float, tend: float) -> np.ndarray:
    """Disc 1 at rest, disc 2 a wall outside the fix group (fix nve, m = 1e30 kg) moving
    towards it at ``speed`` from ``gap``: rows (time, overlap, step, gaps closed within the
    step f_od[11], cumulative rounds of passes for gaps found to close f_od[17]) after every
    step."""
    R = R_BIG
    x = np.array([[0.0, 0.0], [2 * R + gap, 0.0]])
    fixes = (
        "group disc id 1\ngroup wall id 2\nset atom 2 mass 1e30\n"
        f"velocity wall set {-speed!r} 0 0\nfix od disc sinter/overdamped {fix}\nfix mv wall nve"
    )
    lmp = new_lammps()
    lmp.commands_string(
        setup_script(x, np.full(2, R), fixes, half=6 * R, newton="off")
        + f"timestep 1e-1\nvariable h equal {2 * R!r}-(x[2]-x[1])\n"
    )
    out = []
    while not out or out[-1][0] < tend:
        lmp.command("run 1 pre no post no")
        out.append(
            (
                lmp.get_thermo("time"),
                lmp.extract_variable("h"),
                lmp.get_thermo("step"),
                fix_vector(lmp, "od", 10),
                fix_vector(lmp, "od", 16),
            )
        )
    lmp.close()
    return np.array(out)


def test_gap_closing_inside_a_step_is_exact():
    """'gaps implicit': a wall closes a gap on a disc at rest at tc = 1100 s, inside a step of
    200 s (dtmax).  Before contact the disc does not move; from tc on the free new neck follows
    Phi(h) = F_s (t - tc).  The gap becomes a young contact for the rest of its step, its
    sintering force acting from tc: the overlap is that closed form at every step, the step
    of the contact included (measured 1e-12); 'gaps pass' cuts the step at the contact and is
    off by 3e-4, 'gaps land' by 0.9 at the first instants."""
    speed = 2e-5 * R_BIG  # (R per 50 000 s)
    gap = 1100.0 * speed
    tc = gap / speed
    base = "tol 1e-10 adaptive 0.3 growth 1.5 young 0.01 dtmax 200"
    errors, steps = {}, {}
    for gaps in ("implicit", "pass", "land"):
        t, h, step, closed, rounds = wall_closing_run(f"{base} gaps {gaps}", gap, speed, 2000.0).T
        before = t < tc
        # (f_od[11] at the end of a step: the gaps the next step closes, solved with it; here
        # one, at the last step before tc, found in one round of passes: f_od[17])
        assert closed.sum() == (1 if gaps == "implicit" else 0)
        assert rounds[-1] == closed.sum() and rounds[np.argmax(~before) - 1] == rounds[-1]
        assert gaps != "implicit" or closed[np.argmax(~before) - 1] == 1
        assert (
            before.sum() >= 4 and np.abs(h[before] + gap - speed * t[before]).max() < 1e-9 * R_BIG
        )
        ref = free_pair_overlap(t[~before] - tc, 0.0, R_BIG, 0.01)
        errors[gaps] = np.abs(h[~before] / ref - 1.0).max()
        steps[gaps] = step[-1]
    assert errors["implicit"] < 1e-7 and errors["pass"] > 1e3 * errors["implicit"]
    assert errors["land"] > 0.1
    assert steps["implicit"] <= steps["pass"] <= steps["land"]


def three_disc_final(fix: str, tend: float = 2000.0):
    R = R50
    lmp = new_lammps()
    lmp.commands_string(
        setup_script(
            three_discs_closing(R),
            np.full(3, R),
            fix + f" stoptime {tend}",
            half=1e-3,
            newton="off",
        )
        + f"timestep 1e-2\nvariable h13 equal {2 * R!r}-sqrt((x[1]-x[3])^2"
        "+(y[1]-y[3])^2)\n"
    )
    lmp.command("run 0 post no")
    steps = 0
    while lmp.get_thermo("time") < tend and steps < 100000:
        lmp.command("run 1 pre no post no")
        steps += 1
    nlocal = lmp.extract_global("nlocal")
    ids = np.array(lmp.numpy.extract_atom("id")[:nlocal])
    x = np.array(lmp.numpy.extract_atom("x")[:nlocal])[np.argsort(ids), :2]
    h13 = lmp.extract_variable("h13")
    lmp.close()
    return x, h13, steps


@pytest.fixture(scope="module")
def three_disc_reference():
    return three_disc_final("fix od all sinter/overdamped tol 1e-12 adaptive 0.02 hfloor 1e-6")


def test_young_contact_in_a_hinge(three_disc_reference):
    """Three discs, 1 and 3 closing a gap as 1-2 and 2-3 sinter, to 2000 s (the new neck 1-3
    then grows to ~1e-2 R): at the positions setting (adaptive 0.3, growth 1.5) young contacts
    take half the steps at the same error against a fine run (adaptive 0.02, hfloor 1e-6);
    'gaps pass' fewer still, at a larger but bounded error; 'gaps implicit' (the gap closing
    inside a step, its pull from the closing time on) as accurate as the fine steps (measured:
    51, 27, 19, 32 steps; 2.4e-4, 2.2e-4, 6.3e-4, 2.4e-4 R)."""
    x_ref, h_ref, _ = three_disc_reference
    base = "fix od all sinter/overdamped adaptive 0.3 growth 1.5"
    x0, h0, n0 = three_disc_final(f"{base} tol 1e-12")
    x1, h1, n1 = three_disc_final(f"{base} tol 1e-9 young 9e-4")
    x2, h2, n2 = three_disc_final(f"{base} tol 1e-9 young 9e-4 gaps pass")
    x3, h3, n3 = three_disc_final(f"{base} tol 1e-9 young 9e-4 gaps implicit")
    e0, e1, e2, e3 = (np.abs(x - x_ref).max() / R50 for x in (x0, x1, x2, x3))
    assert h_ref > 0.005 * R50 and min(h0, h1, h2, h3) > 0.005 * R50
    assert e1 <= 1.2 * e0 and n1 <= 0.7 * n0
    assert e2 <= 1e-3 and n2 < n1
    assert e3 <= e0 and n3 <= 0.65 * n0


def test_young_errors():
    x, radii = packing50()
    for bad, newton, msg in [
        ("young 1.5", "off", "young must be in [0, 1)"),
        ("gaps pass", "off", "'gaps pass' lets a gap"),
        ("young 1e-3", "on", "young needs 'newton off'"),
        ("gaps sometimes", "off", "gaps must be land, floor, pass or implicit"),
        ("gaps implicit", "off", "'gaps implicit' lets a gap"),
    ]:
        lmp = new_lammps()
        with pytest.raises(Exception, match=re.escape(msg)):
            lmp.commands_string(
                setup_script(x, radii, f"fix od all sinter/overdamped {bad}", newton=newton)
            )
            lmp.command("run 0")
        lmp.close()
    # a gap closing inside a step resists with the law at a = amin R_p: amin 0 cannot
    lmp = new_lammps()
    with pytest.raises(Exception, match=re.escape("'gaps implicit' needs a minimum neck")):
        lmp.commands_string(
            setup_script(
                x,
                radii,
                "fix od all sinter/overdamped young 0.5 gaps implicit amin 0",
                amin=0.0,
                newton="off",
            )
        )
        lmp.command("run 0")
    lmp.close()


def test_fixed_step_with_young_contacts_is_checked():
    """adaptive 0 with young contacts: what the young contacts do not make implicit is checked
    at the fixed step.  The three-disc hinge at 400 s: with gaps land the gap 1-3 would close
    into a large overlap within a step, an error naming 'adaptive' (before, the run went on
    silently); with gaps implicit the gap closes inside the step and its neck forms."""
    R = R50
    script = lambda fix: (
        setup_script(three_discs_closing(R), np.full(3, R), fix, half=1e-3, newton="off")
        + (f"timestep 400\nvariable h13 equal {2 * R!r}-sqrt((x[1]-x[3])^2+(y[1]-y[3])^2)\n")
    )
    lmp = new_lammps()
    with pytest.raises(Exception, match=r"gap between atoms 1 and 3 .* use the keyword 'adaptive'"):
        lmp.commands_string(script("fix od all sinter/overdamped adaptive 0 young 0.5"))
        lmp.command("run 10")
    lmp.close()
    lmp = new_lammps()
    lmp.commands_string(script("fix od all sinter/overdamped adaptive 0 young 0.5 gaps implicit"))
    lmp.command("run 10")
    assert lmp.extract_variable("h13") > 1e-3 * R
    lmp.close()


def implicit_final(x, radii, fix: str, tend: float = 1000.0):
    """A 50-disc layer from timestep 1 s to ``tend``: final positions, steps tried again."""
    lmp = new_lammps(["-screen", "none", "-log", "none", "-nocite"])
    lmp.commands_string(
        setup_script(x, radii, f"{fix} stoptime {tend!r}", newton="off")
        + f"timestep 1\nvariable t equal time\nfix halt all halt 1 v_t >= {tend * (1 - 1e-12)!r} "
        "error continue\n"
    )
    try:
        lmp.command("run 100000000")
        return state(lmp)["x"], fix_vector(lmp, "od", 17)
    finally:
        lmp.close()


@pytest.mark.parametrize(("seed", "rms_bound", "max_bound"), [(58, 0.03, 5e-3), (47, 0.15, 0.02)])
def test_gaps_implicit_from_a_far_too_long_first_timestep(seed, rms_bound, max_bound):
    """The implicit setting started from timestep 1 s, 60 times its first step, on two 50-disc
    layers with dangling discs on fresh necks, against a fine-step run without young contacts
    or implicit gaps (adaptive 0.01, hfloor 1e-5) to 3 000 s.  Before, the first step's gaps
    were activated at the try at 1 s, without velocities to tell when they close (they set the
    velocities along the mechanisms of a dangling pair), and the second step resumed to the
    step of the 1 s try's velocities:
    19.8 % RMS and 0.041 R off (seed 58), 209 % and 0.52 R (seed 47, a disc rolling away
    3.5 R).  Measured now: 1.2 % and 2.4e-3 R, 10 % and 0.0105 R, as from timestep 1e-3."""
    x, radii = packing50(seed=seed)
    final = lambda fix: implicit_final(x, radii, fix, 3000.0)[0]
    ref = final("fix od all sinter/overdamped tol 1e-10 adaptive 0.01 hfloor 1e-5")
    ours = final(
        "fix od all sinter/overdamped tol 1e-10 adaptive 0.1 hfloor 3e-4 young 0.5 "
        "gaps implicit resume yes"
    )
    disp = np.sqrt(np.mean(np.sum((ref - x) ** 2, axis=1)))
    err = np.hypot(*(ours - ref).T)
    assert disp > 0.01 * R50
    assert np.sqrt(np.mean(err**2)) <= rms_bound * disp and err.max() <= max_bound * R50


def test_passes_that_do_not_converge_halve_the_step():
    """Seed 58's layer (a dangling disc, 46, closes a gap to 47 at 0.02 s), the implicit setting
    at tol 1e-9 allowed fewer Newton passes than its tries need (about 9: each pass cuts the
    residual tenfold): the tries that do not converge are repeated at half the step (f_od[18]),
    and the run is as accurate against an event-resolving run as with the default 200 passes
    (measured: 0.46 % RMS and 4e-4 R with 9 passes, 1.9 % and 2.5e-3 R with 200).  Before, a
    try after one whose gaps closed went on from its velocities: disc 46 kept rolling on its
    one neck as the inert gap no longer held it, 15 % RMS and 0.021 R off.  At a fixed step
    there is nothing to halve: the run stops, naming the keyword passes."""
    x, radii = packing50(seed=58)
    keys = "tol 1e-9 adaptive 0.1 hfloor 3e-4 young 0.5 gaps implicit resume yes"
    ref, _ = implicit_final(
        x, radii, "fix od all sinter/overdamped tol 1e-10 adaptive 0.01 hfloor 1e-5"
    )
    disp = np.sqrt(np.mean(np.sum((ref - x) ** 2, axis=1)))
    err = lambda y: (np.sqrt(np.mean(np.sum((y - ref) ** 2, axis=1))) / disp,
                     np.hypot(*(y - ref).T).max() / R50)  # fmt: skip
    x200, tries200 = implicit_final(x, radii, f"fix od all sinter/overdamped {keys}")
    # the fewest passes with which the run completes (with fewer, the first step's halvings
    # from timestep 1 s to 0.125 s do not converge either)
    for passes in range(6, 13):
        try:
            xp, triesp = implicit_final(
                x, radii, f"fix od all sinter/overdamped {keys} passes {passes}"
            )
            break
        except Exception as exc:
            assert re.search(
                rf"did not converge at step \d+ .* after {passes} passes, at steps down to "
                r"[0-9.e-]+ s\): .*allow more \(passes\)",
                str(exc),
            ), exc
    else:
        pytest.fail("no passes in 6-12 completes the run")
    assert triesp > tries200
    rms200, max200 = err(x200)
    rmsp, maxp = err(xp)
    assert rmsp <= rms200 and maxp <= max200
    assert rmsp <= 0.01 and maxp <= 1e-3
    with pytest.raises(Exception, match=r"after 1 passes, at the fixed step\): .*\(passes\)"):
        implicit_final(x, radii, f"fix od all sinter/overdamped {keys} adaptive 0 passes 1", 10.0)
