"""fix sinter/overdamped ``precond factor``: CG preconditioned by an exact LDL^T factorisation
of C + beta M.

Checked against independent answers: the direct solve of Eq. (1) in the mass metric (the
m -> 0 limit of explicit DEM, with every mechanism of C) on random clusters with
near-contacts, touching pairs and gaps; the default preconditioner at a tight tol over a run
with young contacts and closing gaps (Newton passes that reuse the factor); and the settings
it cannot run with, which must stop with a message that names what to change.
"""

from __future__ import annotations

import numpy as np
import pytest
from odlaw import packing50, setup_script, state
from test_fix_safety import min_norm_velocities, random_cluster, solve_once

from sinternet.lammps_env import new_lammps

R50 = 40e-6


@pytest.mark.parametrize(
    "seed,newton,amin,ranks",
    [
        (0, "on", 0.01, 1),
        (1, "off", 3e-3, 1),
        (4, "on", 0.01, 1),
        (5, "off", 3e-3, 1),
        (2, "off", 0.01, 2),
        (3, "on", 0.01, 2),
        (6, "on", 3e-3, 2),
    ],
)
def test_factor_solve_is_the_m_to_0_limit_on_random_clusters(tmp_path, seed, newton, amin, ranks):
    """Random clusters (necks from 1e-14 R, touching pairs, gaps; the pair's amin 0) have
    mechanisms: discs rolling on their only neck, hinges, free discs.  The fix with the factor
    (tol 1e-10) gives the direct solve's velocities, the one mass-orthogonal to every
    mechanism, to 1e-6: the factor of C + beta M does not let beta choose how a mechanism
    moves.  On 2 ranks the clusters straddle the subdomain boundary (each rank factorises its
    part, rank 0 the interface's Schur complement): the same limit."""
    x = random_cluster(seed)
    radii = np.full(len(x), R50)
    fix = f"fix od all sinter/overdamped tol 1e-10 adaptive 0 precond factor amin {amin!r}"
    cols = solve_once(tmp_path, x, radii, fix, np_ranks=ranks, newton=newton)
    xs = np.column_stack([cols["x"], cols["y"]])
    ref, _ = min_norm_velocities(xs, cols["radius"], cols["mass"], amin)
    ours = np.column_stack([cols["vx"], cols["vy"], cols["omegaz"]])
    scale = np.array([1.0, 1.0, R50])
    rel = np.linalg.norm((ours - ref) * scale) / np.linalg.norm(ref * scale)
    assert rel <= 1e-6, f"seed {seed}: relative difference {rel:.2e}"


def _run(fix: str, x, radii, tend: float):
    """A layer run to ``tend`` (newton off, the pair's amin 0); the final state, the steps,
    the factorisations (f_od[12]), the cumulative CG iterations (f_od[5]), the rounds of
    closing gaps (f_od[17]) and the solves served by the factor's update for them (f_od[19])."""
    lmp = new_lammps(["-screen", "none", "-log", "none", "-nocite"])
    lmp.commands_string(
        setup_script(x, radii, f"{fix} stoptime {tend!r}", amin=0.0, newton="off")
        + "timestep 1\nvariable t equal time\n"
        f"fix halt all halt 1 v_t >= {tend * (1 - 1e-12)!r} error continue\n"
    )
    lmp.command("run 100000000")
    out = (
        state(lmp),
        int(lmp.get_thermo("step")),
        int(lmp.numpy.extract_fix("od", 0, 1, 11)),
        int(lmp.numpy.extract_fix("od", 0, 1, 4)),
        int(lmp.numpy.extract_fix("od", 0, 1, 16)),
        int(lmp.numpy.extract_fix("od", 0, 1, 18)),
    )
    lmp.close()
    return out


def test_factor_run_with_young_contacts_and_closing_gaps_matches_globalmass():
    """50 discs to 3000 s with young contacts and closing gaps solved in the step (Newton
    passes, links added within a step): the factor at tol 1e-9 ends where the default
    preconditioner at tol 1e-10 does, within 1e-4 of the RMS displacement, in the same steps;
    it factorises once per step, not once per solve nor per round of closing gaps (their
    links are a Woodbury update of the step's factor: measured 62 factorisations in 60 steps,
    5 rounds, one of them for the output after the run), and needs far fewer CG iterations."""
    x, radii = packing50(seed=4)
    keys = "adaptive 0.1 hfloor 3e-4 young 0.5 gaps implicit resume yes"
    tend = 3000.0
    ref, ref_steps, _, ref_iters, _, _ = _run(
        f"fix od all sinter/overdamped tol 1e-10 {keys}", x, radii, tend
    )
    ours, steps, factors, iters, rounds, updated = _run(
        f"fix od all sinter/overdamped tol 1e-9 precond factor {keys}", x, radii, tend
    )
    disp = np.hypot(*(ref["x"] - x).T)
    err = np.hypot(*(ours["x"] - ref["x"]).T)
    assert np.sqrt(np.mean(disp**2)) > 1e-3 * R50  # the layer did move
    rms = np.sqrt(np.mean(err**2)) / np.sqrt(np.mean(disp**2))
    assert rms <= 1e-4, f"RMS difference {rms:.2e} of the RMS displacement"
    assert steps == ref_steps
    assert rounds >= 1 and updated >= rounds, (rounds, updated)
    # (+ 2: the setup's first solve and the output solve after the run, solve_instant)
    assert steps <= factors <= steps + 2, (steps, factors, rounds)
    assert iters < ref_iters / 5, (iters, ref_iters)


def _error_of(script_fix: str, tmp_path, seed: int = 0) -> str:
    from pairtools import run_lmp

    x = random_cluster(seed)
    radii = np.full(len(x), R50)
    script = setup_script(x, radii, script_fix, amin=0.0) + "timestep 1e-12\nrun 0\n"
    d = tmp_path / f"err{seed}"
    d.mkdir()
    with pytest.raises(Exception) as err:
        run_lmp(script, d)
    return str(err.value)


@pytest.mark.parametrize(
    "fix", ["precond factor shift 0", "precond factor shift 1e-13", "precond factor shift 2"]
)
def test_factor_shift_outside_its_range_stops_with_a_message(tmp_path, fix):
    """A shift outside [1e-12, 1) stops the run, naming the shift and its range (below 1e-12
    the rounding that the factor amplifies by 1 / shift moved discs by 0.02-0.1 R)."""
    text = _error_of(f"fix od all sinter/overdamped {fix}", tmp_path)
    assert "shift must be in [1e-12, 1)" in text.split("ERROR:")[-1], text


def test_factor_in_3d_stops_with_a_message(tmp_path):
    """The factor's blocks are those of a 2d disc (v_x, v_y, omega_z): in 3d the run stops in
    init, naming precond globalmass."""
    from odtools import atoms, box, header, pair
    from pairtools import run_lmp

    x = np.array([[0.0, 0.0, 0.0], [2 * R50 * (1 - 1e-3), 0.0, 0.0]])
    radii = np.full(2, R50)
    script = (
        header(3)
        + box((-4 * R50, -4 * R50, -4 * R50), (6 * R50, 4 * R50, 4 * R50))
        + atoms(x, radii, np.full(2, 4.5e-11))
        + pair(amin=0.01, skin=0.05 * R50)
        + "fix od all sinter/overdamped precond factor\ntimestep 1\nrun 0\n"
    )
    d = tmp_path / "three"
    d.mkdir()
    with pytest.raises(Exception) as err:
        run_lmp(script, d)
    assert "precond factor is for 2d layers; use precond globalmass" in str(err.value)


def test_factor_solve_below_the_rounding_floor_names_tol(tmp_path):
    """Necks down to 1e-14 R without a floor (the fix's amin 0) span coefficients over 28
    orders: at tol 1e-10 the factor's solve fails at the rounding floor of the forces at every
    shift it tries, and the message says so and names the tol to raise (not maxiter, not a
    mechanism)."""
    text = _error_of(
        "fix od all sinter/overdamped tol 1e-10 adaptive 0 precond factor amin 0.0",
        tmp_path,
        seed=4,
    )
    last = text.split("ERROR:")[-1]
    assert "every shift up to 1e-05" in last and "raise tol above" in last, text
    assert "maxiter" not in last and "mechanism (" not in last


def _layer_run(
    fix: str,
    x,
    radii,
    tend: float,
    entry: int = 13,
    log: str = "none",
    with_steps: bool = False,
    thermo: str = "",
):
    """A layer run to ``tend`` (the pair's amin 0.01); the final positions and f_od[entry + 1]
    (by default f_od[14], the rounds of closing gaps whose passes went on from the step's
    start), and with ``with_steps`` the steps it took; ``thermo``: its columns, every step."""
    lmp = new_lammps(["-screen", "none", "-log", log, "-nocite"])
    lmp.commands_string(
        setup_script(x, radii, f"{fix} stoptime {tend!r}", newton="off")
        + "timestep 1\nvariable t equal time\n"
        f"fix halt all halt 1 v_t >= {tend * (1 - 1e-12)!r} error continue\n"
        + (f"thermo_style custom step {thermo}\nthermo 1\n" if thermo else "")
    )
    lmp.command("run 100000000")
    value = lmp.numpy.extract_fix("od", 0, 1, entry)
    out = (state(lmp)["x"], int(value) if entry == 13 else value)
    if with_steps:
        out = (*out, int(lmp.get_thermo("step")))
    lmp.close()
    return out


def test_closing_gaps_whose_passes_restart_from_the_step_start_stay_accurate():
    """A 50-disc layer (seed 11) on which a round of closing gaps (gaps implicit) has a far
    larger residual at the solved velocities than at the step's start, so that its passes go on
    from there (f_od[14]): the factor run ends where a fine-step run without young contacts or
    implicit gaps does (adaptive 0.01, tol 1e-10), within the error of the implicit step at
    such an event (measured 4.1 % RMS of the RMS displacement, 3.6e-3 R; the same without the
    restart, and 0.5 % on seed 10, which has none), and where the default preconditioner
    does; the start spares the steps that passes from the solved velocities take."""
    x, radii = packing50(seed=11)
    keys = "adaptive 0.1 hfloor 3e-4 young 0.5 gaps implicit resume yes"
    tend = 3000.0
    ref, _ = _layer_run(
        "fix od all sinter/overdamped tol 1e-10 adaptive 0.01 hfloor 1e-5", x, radii, tend
    )
    ours, starts, steps = _layer_run(
        f"fix od all sinter/overdamped tol 1e-9 precond factor {keys}",
        x,
        radii,
        tend,
        with_steps=True,
    )
    other, _ = _layer_run(f"fix od all sinter/overdamped tol 1e-10 {keys}", x, radii, tend)
    assert starts >= 1
    # the start from V0 spares the steps (measured 60; with the change of the residual taken
    # with the wrong sign, 97, at a result as close to the fine-step run)
    assert steps <= 70, steps
    disp = np.sqrt(np.mean(np.sum((ref - x) ** 2, axis=1)))
    err = np.hypot(*(ours - ref).T)
    assert np.sqrt(np.mean(err**2)) <= 0.05 * disp and err.max() <= 5e-3 * R50
    assert np.hypot(*(ours - other).T).max() <= 1e-5 * R50


def test_closing_gaps_restart_from_the_step_start_on_another_layer():
    """A second 50-disc layer (seed 111) whose passes go on from the step's start (f_od[14]):
    the factor at tol 1e-9 ends where the default preconditioner at tol 1e-10 does (measured
    3.0e-6 R; the layer moves 0.04 R RMS)."""
    x, radii = packing50(seed=111)
    keys = "adaptive 0.1 hfloor 3e-4 young 0.5 gaps implicit resume yes"
    ours, starts = _layer_run(
        f"fix od all sinter/overdamped tol 1e-9 precond factor {keys}", x, radii, 3000.0
    )
    other, _ = _layer_run(f"fix od all sinter/overdamped tol 1e-10 {keys}", x, radii, 3000.0)
    assert starts >= 1
    assert np.sqrt(np.mean(np.sum((other - x) ** 2, axis=1))) > 0.01 * R50
    assert np.hypot(*(ours - other).T).max() <= 1e-5 * R50


def _shift_series(log) -> dict[int, float]:
    """The shift in use (f_od[15]) at each step of a log's thermo output."""
    series, columns = {}, None
    for line in log.read_text().splitlines():
        words = line.split()
        if words[:1] == ["Step"]:
            columns = words
        elif columns and len(words) == len(columns) and words[0].isdigit():
            series[int(words[0])] = float(words[columns.index("f_od[15]")])
        elif words[:1] == ["Loop"]:
            columns = None
    return series


def test_a_failed_factor_solve_is_done_again_at_a_larger_shift(tmp_path):
    """A 50-disc layer (seed 47) on which a CG solve with the factor at the least shift, 1e-12,
    diverges at tol 1e-10 (the rounding along near-mechanisms that the factor amplifies by
    1 / shift; before, the run stopped, "CG stalled", with the residual grown to 1e6 of the
    sintering forces).  The solve is done again at shift 1e-10 (f_od[15]) for the rest of that
    step, the next step tries 1e-12 again and goes through (the layer fails no other), and the
    run ends where the default preconditioner at tol 1e-11 does, within what the shifts'
    rounding gives (measured 1.6e-3 R; 4e-5 R at a shift of 1e-10 from the start).  The
    warning says how the solve failed, which residual it names (a divergence's least) and
    how long the larger shift stays.  (At the default shift this layer failed a solve too,
    until the Woodbury update for closing gaps spared the factorisation of its round.)"""
    x, radii = packing50(seed=47)
    keys = "adaptive 0.1 hfloor 3e-4 young 0.5 gaps implicit resume yes"
    log = tmp_path / "log.lammps"
    ours, _ = _layer_run(
        f"fix od all sinter/overdamped tol 1e-10 precond factor shift 1e-12 {keys}",
        x,
        radii,
        3000.0,
        14,
        str(log),
        thermo="f_od[15]",
    )
    warned = [ln for ln in log.read_text().splitlines() if "WARNING" in ln and "shift" in ln]
    assert len(warned) == 1, warned
    assert "diverged at shift 1e-12" in warned[0] and "at its least" in warned[0], warned
    assert "shift 1e-10 for the rest of the step, then 1e-12 again" in warned[0], warned
    raised = {step for step, shift in _shift_series(log).items() if shift != 1e-12}
    assert len(raised) == 1 and all(
        _shift_series(log)[step] == pytest.approx(1e-10) for step in raised
    ), _shift_series(log)
    other, _ = _layer_run(f"fix od all sinter/overdamped tol 1e-11 {keys}", x, radii, 3000.0)
    assert np.sqrt(np.mean(np.sum((other - x) ** 2, axis=1))) > 0.01 * R50
    assert np.hypot(*(ours - other).T).max() <= 3e-3 * R50


def test_a_shift_that_fails_again_at_once_is_kept_twice_as_long(tmp_path):
    """The seed-47 layer at tol 1e-11: the first solve fails at shift 1e-12 (step 0: 1e-10 for
    the rest of it).  In the first step back at 1e-12 a solve fails again, at 1e-10 and at
    1e-8 too, so the raised shift (1e-6) is kept for that step and the next one (the hold
    doubles, from none to one), then 1e-12 serves every later step.  A raise kept for the rest
    of the run tripled the CG iterations of 55 steps at 32 000 discs that did not need it."""
    x, radii = packing50(seed=47)
    keys = "adaptive 0.1 hfloor 3e-4 young 0.5 gaps implicit resume yes"
    log = tmp_path / "log.lammps"
    _layer_run(
        f"fix od all sinter/overdamped tol 1e-11 precond factor shift 1e-12 {keys}",
        x,
        radii,
        3000.0,
        14,
        str(log),
        thermo="f_od[15]",
    )
    series = _shift_series(log)
    assert series[0] == pytest.approx(1e-10), series
    assert series[1] == pytest.approx(1e-6) and series[2] == pytest.approx(1e-6), series
    assert len(series) > 20 and all(series[k] == 1e-12 for k in series if k >= 3), series
    warned = [ln for ln in log.read_text().splitlines() if "WARNING" in ln and "shift" in ln]
    assert len(warned) == 4, warned
    assert all("and the next 1, then 1e-12 again" in ln for ln in warned[1:]), warned


def test_a_maxiter_below_the_factor_cap_is_named_as_the_cause():
    """A maxiter below the factor's own cap of 1 000 iterations per solve is the cause of a
    solve that stops there, not rounding: the run stops naming maxiter, with no new shift (a
    tol below the factor's rounding at every shift: the amin-0 test above)."""
    x, radii = packing50(seed=58)
    keys = "adaptive 0.1 hfloor 3e-4 young 0.5 gaps implicit resume yes"
    with pytest.raises(Exception) as err:
        _layer_run(
            f"fix od all sinter/overdamped tol 1e-9 maxiter 3 precond factor {keys}", x, radii, 3e3
        )
    text = str(err.value)
    assert "raise maxiter (now 3)" in text and "every shift" not in text, text


def test_factor_without_atom_ids_stops_with_a_message(tmp_path):
    """The factor's matrix is keyed by atom ID (contacts with ghosts land on their owners'
    rows): without IDs the run stops in init, naming the setting."""
    from odtools import pair
    from pairtools import run_lmp

    script = (
        "units si\ndimension 2\natom_style sphere\ncomm_modify vel yes\nboundary f f p\n"
        "atom_modify id no\nregion b block -4e-4 4e-4 -4e-4 4e-4 -4e-5 4e-5\ncreate_box 1 b\n"
        "create_atoms 1 single 0 0 0 units box\ncreate_atoms 1 single 7.99e-5 0 0 units box\n"
        "set group all diameter 8e-5\nset group all mass 4.5e-11\n"
        + pair(amin=0.01, skin=2e-6)
        + "fix od all sinter/overdamped precond factor\nfix e2d all enforce2d\ntimestep 1\nrun 0\n"
    )
    d = tmp_path / "noid"
    d.mkdir()
    with pytest.raises(Exception) as err:
        run_lmp(script, d)
    assert "precond factor needs atom IDs" in str(err.value), str(err.value)[-800:]


def test_factor_update_for_closing_gaps_keeps_solves_exact():
    """A random layer of 4 000 discs to 10^4 s with closing gaps inside the steps: a round of
    gaps found to close is served by the Woodbury update of the step's factor (f_od[19]), not
    a new factorisation (f_od[12]: one per step), and the update is the exact inverse of the
    new C + beta M, so the solves take as few CG iterations as with a fresh factor (measured
    227 iterations for 194 solves; with the factor lacking the gaps' links, 629 for 261)."""
    from sinternet.packing import random_packing

    p = random_packing(n=4000, area_fraction=0.8, seed=1)
    keys = "tol 1e-8 precond factor adaptive 0.1 hfloor 3e-4 young 0.5 gaps implicit resume yes"
    tend = 1.0e4
    lmp = new_lammps(["-screen", "none", "-log", "none", "-nocite"])
    lmp.commands_string(
        setup_script(
            np.asarray(p.positions)[:, :2],
            np.asarray(p.radii),
            f"fix od all sinter/overdamped {keys} stoptime {tend!r}",
            newton="off",
        )
        + "timestep 1\nvariable t equal time\n"
        f"fix halt all halt 1 v_t >= {tend * (1 - 1e-12)!r} error continue\n"
    )
    lmp.command("run 100000000")
    counts = {k: int(lmp.numpy.extract_fix("od", 0, 1, k - 1)) for k in (5, 10, 12, 17, 18, 19)}
    steps = int(lmp.get_thermo("step"))
    lmp.close()
    solves = steps + counts[18] + counts[10]  # (each step's or retry's first solve, each pass)
    assert counts[17] >= 5 and counts[19] >= counts[17], counts
    assert counts[12] <= steps + 2, (steps, counts)  # (+ setup, + the output after the run)
    assert counts[5] <= 1.5 * solves, (solves, counts)
