"""``fix sinter/overdamped`` is safe with any settings (issue #11, part 3).

- the viscous operator is Eq. (1) for any geometry (gaps, near-contacts, pairs at touching,
  ``amin 0``): the fix's solve equals a direct dense solve assembled here in Python, on 1 and
  2 ranks, with both newton settings;
- a fixed step that cannot be accurate (a gap overshooting into a large overlap) stops the run
  with an error that names the keyword to change;
- every failure names its real cause (a net external force on a free cluster, a force no
  contact resists, an ill-conditioned system, the iteration limit);
- the fix's defaults (with the pair's ``amin 0``, as a new user writes it) are accurate on a
  small layer against a converged reference.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from odlaw import INERTIA, R50, packing50, setup_script, state, three_discs_closing
from pairtools import hex_patch, read_custom_dump, run_lmp

from sinternet.lammps_env import new_lammps
from sinternet.physics import COPPER

DUMP = "write_dump all custom v.dump id x y vx vy omegaz mass radius modify format float %.17g\n"


def random_cluster(seed: int, n: int = 9, R: float = R50) -> np.ndarray:
    """Centres of ``n`` discs of radius R grown one by one next to a random earlier disc:
    overlaps log-uniform from 1e-14 R (near-contacts) to 1e-2 R, some pairs at touching (a gap
    of 1e-14 R, a few dozen ulp: decided the same way by the pair style and by the test) or at
    gaps from 1e-12 R to 1e-3 R; no overlap deeper than 2e-2 R."""
    rng = np.random.default_rng(seed)
    x = [np.zeros(2)]
    while len(x) < n:
        base = x[rng.integers(len(x))]
        kind = rng.uniform()
        if kind < 0.6:
            sep = 2 * R - R * 10.0 ** rng.uniform(-14, -2)  # a contact
        elif kind < 0.75:
            sep = 2 * R + 1e-14 * R  # touching
        else:
            sep = 2 * R + R * 10.0 ** rng.uniform(-12, -3)  # a gap
        phi = rng.uniform(0, 2 * np.pi)
        cand = base + sep * np.array([np.cos(phi), np.sin(phi)])
        d = np.hypot(*(np.array(x) - cand).T)
        if np.all(d > 2 * R - 2e-2 * R - 1e-18):
            x.append(cand)
    return np.array(x)


def dense_system(x, radii, amin: float):
    """C (3N x 3N, DOFs vx, vy, w per disc) and F_s of Eq. (1) for every pair with
    |x_i - x_j|^2 < (R_i + R_j)^2 (the contact test of the pair style, so that pairs at
    touching within round-off count the same), a^2 = max(2 h R_p, (amin R_p)^2)."""
    from sinternet.physics import delta_b

    n = len(x)
    C = np.zeros((3 * n, 3 * n))
    b = np.zeros(3 * n)
    db = delta_b(COPPER)
    for i in range(n):
        for j in range(i + 1, n):
            d = x[i] - x[j]
            rsq = d @ d
            if not rsq < (radii[i] + radii[j]) ** 2:
                continue
            r = np.sqrt(rsq)
            nv = d / r
            t = np.array([-nv[1], nv[0]])
            rp = 2 * radii[i] * radii[j] / (radii[i] + radii[j])
            a2 = max(2 * (radii[i] + radii[j] - r) * rp, (amin * rp) ** 2)
            cn = np.pi * a2**2 / (8 * db)
            ct = COPPER.eta * np.pi * a2 * rp**2 / (8 * db)
            li = (rsq + radii[i] ** 2 - radii[j] ** 2) / (2 * r)
            idx = [3 * i, 3 * i + 1, 3 * i + 2, 3 * j, 3 * j + 1, 3 * j + 2]
            gn = np.array([nv[0], nv[1], 0.0, -nv[0], -nv[1], 0.0])
            gt = np.array([t[0], t[1], -li, -t[0], -t[1], -(r - li)])
            C[np.ix_(idx, idx)] += cn * np.outer(gn, gn) + ct * np.outer(gt, gt)
            b[idx] -= 9.0 / 8.0 * np.pi * rp * COPPER.gamma * gn
    return C, b


def min_norm_velocities(x, radii, masses, amin: float):
    """The velocities of C V = F_s that are orthogonal in the mass metric (m, I = 0.4 m R^2)
    to every null vector of C: the solve from rest with the inverse mass preconditioner (the
    limit of explicit DEM for mechanisms), with zero momentum and angular momentum of every
    cluster.  Returns V (N x 3) and C."""
    C, b = dense_system(x, radii, amin)
    m = np.repeat(masses, 3).astype(float)
    m[2::3] *= INERTIA * radii**2
    s = 1.0 / np.sqrt(m)
    A = s[:, None] * C * s[None, :]
    V = s * (np.linalg.pinv(A, rcond=1e-13, hermitian=True) @ (s * b))
    return V.reshape(-1, 3), C


def solve_once(
    tmp_path,
    x,
    radii,
    fix: str,
    np_ranks: int = 1,
    newton: str = "on",
    pair_amin: float = 0.0,
    name: str = "run",
):
    """One solve (run 0) in a subprocess; the dump's columns sorted by id."""
    d = tmp_path / name
    d.mkdir()
    script = setup_script(x, radii, fix, amin=pair_amin, newton=newton) + "timestep 1e-12\n"
    run_lmp(script + "run 0\n" + DUMP, d, np_ranks=np_ranks)
    return read_custom_dump(d / "v.dump")


@pytest.mark.parametrize(
    "seed,np_ranks,newton,amin",
    [
        (0, 1, "on", 0.01),
        (1, 1, "off", 3e-3),
        (2, 2, "off", 0.01),
        (3, 2, "on", 0.01),
        (4, 1, "on", 0.01),
        (5, 2, "off", 3e-3),
    ],
)
def test_operator_is_eq1_for_random_geometries(tmp_path, seed, np_ranks, newton, amin):
    """Random clusters with near-contacts (h down to 1e-14 R), pairs exactly at touching, gaps,
    the pair's amin 0: the fix's velocities (tol 1e-10, fix amin A) equal the direct solve of
    the symmetric positive semi-definite C of Eq. (1) with the neck floor A, to 1e-6."""
    x = random_cluster(seed)
    radii = np.full(len(x), R50)
    cols = solve_once(
        tmp_path,
        x,
        radii,
        f"fix od all sinter/overdamped tol 1e-10 maxiter 20000 adaptive 0 amin {amin!r}",
        np_ranks=np_ranks,
        newton=newton,
    )
    xs = np.column_stack([cols["x"], cols["y"]])
    ref, dense = min_norm_velocities(xs, cols["radius"], cols["mass"], amin)
    # (the Python operator: symmetric and positive semi-definite)
    assert np.allclose(dense, dense.T, rtol=0, atol=1e-12 * np.abs(dense).max())
    assert np.linalg.eigvalsh(dense).min() >= -1e-12 * np.abs(dense).max()
    ours = np.column_stack([cols["vx"], cols["vy"], cols["omegaz"]])
    scale = np.array([1.0, 1.0, R50])
    rel = np.linalg.norm((ours - ref) * scale) / np.linalg.norm(ref * scale)
    assert rel <= 1e-6, f"seed {seed}: relative difference {rel:.2e}"


def test_curvature_is_never_negative_at_touching_pairs():
    """Pairs at h = 0 and h = 1e-14 R with amin 0 everywhere (pair and fix): the operator never
    sees a negative coefficient, so a solve that cannot converge says why (ill-conditioning)
    instead of reporting a breakdown with a negative p.Cp."""
    x = random_cluster(7, n=12)
    lmp = new_lammps()
    lmp.commands_string(
        setup_script(
            x,
            np.full(len(x), R50),
            "fix od all sinter/overdamped tol 1e-12 maxiter 200 adaptive 0 amin 0",
            amin=0.0,
        )
        + "timestep 1e-12\n"
    )
    try:
        lmp.command("run 0")
    except Exception as exc:  # allowed: a clear failure with its cause
        msg = str(exc)
        assert "breakdown" not in msg and "p.Cp = -" not in msg
        assert "ill-conditioned" in msg and "amin" in msg
    lmp.close()


def test_fixed_step_overshoot_is_an_error():
    """Three discs whose outer pair closes a 5e-3 R gap: a fixed step that carries the gap into
    a large overlap stops with an error naming 'adaptive' and the largest safe timestep; a
    small fixed step runs; the default (adaptive) step lands the gap on contact."""
    x = three_discs_closing(R50)
    radii = np.full(3, R50)

    def run(fix: str, dt: float, steps: int):
        lmp = new_lammps()
        lmp.commands_string(
            setup_script(x, radii, fix, amin=0.0, half=1e-3)
            + f"timestep {dt!r}\nvariable h13 equal "
            f"{2 * R50!r}-sqrt((x[1]-x[3])^2+(y[1]-y[3])^2)\nvariable t equal time\n"
            "fix halt all halt 1 v_t >= 1999.999 error continue\n"
        )
        try:
            lmp.command(f"run {steps}")
            return None, lmp.extract_variable("h13") / R50, lmp.get_thermo("time")
        except Exception as exc:
            return str(exc), None, None
        finally:
            lmp.close()

    msg, _, _ = run("fix od all sinter/overdamped adaptive 0", 200.0, 10)
    assert msg is not None and "fixed timestep" in msg and "adaptive" in msg, msg
    assert re.search(r"timestep below [0-9.e+-]+ s", msg)
    msg, h, _ = run("fix od all sinter/overdamped adaptive 0", 0.01, 20)
    assert msg is None and h < 0
    msg, h, t = run("fix od all sinter/overdamped stoptime 2000", 1.0, 100000)
    assert msg is None and t == pytest.approx(2000.0) and 0 < h < 0.05


def test_failure_messages_name_the_cause():
    """A net external force on a free cluster, a force on a disc without contacts, an
    ill-conditioned system and the iteration limit: each error says which."""
    x, radii = packing50()

    def error_of(fix: str, extra: str = "", xs=x, rs=radii, amin: float = 0.01) -> str:
        lmp = new_lammps()
        try:
            lmp.commands_string(
                setup_script(xs, rs, fix, amin=amin, extra=extra) + "timestep 1e-3\n"
            )
            lmp.command("run 1")
        except Exception as exc:
            return str(exc)
        finally:
            lmp.close()
        return ""

    px = hex_patch(19, R50, 2e-3 * R50, 2e-4 * R50, seed=1)
    msg = error_of(
        "fix od all sinter/overdamped",
        "fix push all addforce 1e-4 0 0\n",
        xs=px,
        rs=np.full(len(px), R50),
    )
    assert "net force" in msg and "free cluster" in msg, msg
    lone = np.vstack([x, [[x[:, 0].max() + 10 * R50, 0.0]]])
    msg = error_of(
        "fix od all sinter/overdamped",
        "group lone id 51\nfix push lone addforce 1e-4 0 0\n",
        xs=lone,
        rs=np.append(radii, R50),
    )
    assert "atom 51" in msg and "no contact" in msg, msg
    msg = error_of("fix od all sinter/overdamped tol 1e-12 maxiter 2")
    assert "did not converge" in msg and "maxiter" in msg, msg
    near = random_cluster(7, n=12)
    msg = error_of(
        "fix od all sinter/overdamped tol 1e-12 maxiter 100 adaptive 0 amin 0",
        xs=near,
        rs=np.full(len(near), R50),
        amin=0.0,
    )
    assert "did not converge" in msg and "ill-conditioned" in msg and "amin" in msg, msg


def layer_run(fix: str, x, radii, tend: float):
    lmp = new_lammps()
    lmp.commands_string(
        setup_script(x, radii, f"{fix} stoptime {tend!r}", amin=0.0, newton="off")
        + "timestep 1\nvariable t equal time\n"
        f"fix halt all halt 1 v_t >= {tend * (1 - 1e-12)!r} error continue\n"
    )
    lmp.command("run 100000000")
    s = state(lmp)
    steps = lmp.get_thermo("step")
    lmp.close()
    return s, steps


def test_defaults_are_accurate_on_a_small_layer():
    """50 discs, the pair's amin 0 and 'timestep 1' as a new user writes it: the fix's defaults
    reach 3000 s within 1 % RMS of the displacement (max 0.01 R) of a converged reference
    (tol 1e-10, adaptive 0.01)."""
    x, radii = packing50(seed=4)
    tend = 3000.0
    ours, steps = layer_run("fix od all sinter/overdamped", x, radii, tend)
    ref, ref_steps = layer_run(
        "fix od all sinter/overdamped tol 1e-10 adaptive 0.01", x, radii, tend
    )
    disp = np.hypot(*(ref["x"] - x).T)
    err = np.hypot(*(ours["x"] - ref["x"]).T)
    rms = np.sqrt(np.mean(err**2)) / np.sqrt(np.mean(disp**2))
    assert np.sqrt(np.mean(disp**2)) > 1e-3 * R50  # the layer did move
    assert rms <= 0.01, f"RMS error {rms:.2%} of the RMS displacement"
    assert err.max() <= 0.01 * R50
    assert steps < ref_steps / 5


def test_large_layer_warns_of_near_mechanisms(tmp_path):
    """From 600 discs (at tol 1e-5 every 500-disc layer checked was within 1 % of tol 1e-8,
    two of eighteen of 600-4 000 discs were not) a tol above 1e-8 gets one warning per fix
    that names the check of a state and tol 1e-8; tol 1e-8 gets none, nor does a smaller
    layer."""
    cases = [(600, "", 1), (600, " tol 1e-8", 0), (599, "", 0)]
    for n, keywords, warnings in cases:
        text = _layer_log(tmp_path, n, keywords, "run 0\nrun 0\n")  # (init twice: one warning)
        assert text.count(f"{n} discs at tol") == warnings, (n, keywords)
        if warnings:
            assert "sinternet check-solve" in text and "tol 1e-8" in text


def test_large_layer_warns_of_the_global_step_at_every_event(tmp_path):
    """From 4 000 discs the global step at every event (adaptive without young contacts) gets
    one warning per fix naming the implicit setting (at 2 000 discs every setting formed the
    same new contacts, at 8 000 the rim's network was hypersensitive to the step); with young
    contacts, a fixed step or a smaller layer, none."""
    cases = [
        (4000, " tol 1e-8", 1),
        (4000, " tol 1e-8 young 0.5 gaps implicit resume yes", 0),
        (4000, " tol 1e-8 adaptive 0", 0),
        (3999, " tol 1e-8", 0),
    ]
    for n, keywords, warnings in cases:
        # (init twice: one warning; young contacts need newton off)
        text = _layer_log(tmp_path, n, keywords, "run 0\nrun 0\n", newton="off")
        assert text.count("with the global step at every event") == warnings, (n, keywords)
        if warnings:
            assert "young 0.5 gaps implicit resume yes" in text
        # (tol 1e-8: the near-mechanism warning stays out of it)
        assert "discs at tol" not in text


def test_fix_modify_sets_the_tol_between_runs(tmp_path):
    """The fix's default tol is 1e-5 (its solve's relative residual f_ID[2] meets it, and not
    a tol far tighter); fix_modify ID tol T applies from the next run, and fix_modify ID
    maxiter N too (an iteration limit of 1 stops the solve, naming maxiter); a bad value names
    the keyword."""
    show = 'print "RESIDUAL $(f_od[2]:%.6e)"\n'
    text = _layer_log(
        tmp_path, 200, "", "run 0\n" + show + "fix_modify od tol 1e-9\nrun 0\n" + show
    )
    first, second = (float(v) for v in re.findall(r"^RESIDUAL (\S+)$", text, flags=re.M))
    assert 1e-8 < first <= 1e-5, first
    assert second <= 1e-9, second
    bad = [
        ("fix_modify od tol 2\n", "tol must be in (0, 1)"),
        ("fix_modify od tol\n", "fix_modify tol needs a value"),
        ("fix_modify od maxiter 1\nrun 1\n", "maxiter"),
    ]
    for commands, message in bad:
        with pytest.raises(Exception) as err:
            _layer_log(tmp_path, 200, " tol 1e-12", commands)
        assert message in str(err.value), (commands, str(err.value))


def _layer_log(tmp_path, n: int, keywords: str, commands: str, newton: str = "on") -> str:
    """The log of a regular layer of n discs under the fix with ``keywords`` after
    ``commands``."""
    from sinternet.packing import regular_packing

    p = regular_packing(n, radius=R50, h0_over_R=0.01, area_fraction=0.8)
    log = tmp_path / f"log.{n}{keywords.strip().replace(' ', '_')}"
    lmp = new_lammps(["-log", str(log), "-screen", "none", "-nocite"])
    script = setup_script(
        p.positions, p.radii, f"fix od all sinter/overdamped{keywords}", newton=newton
    )
    lmp.commands_string(script + commands)
    lmp.close()
    return log.read_text()


@pytest.mark.parametrize(("share", "runs"), [(1e-8, True), (1e-5, False)])
def test_a_contactless_disc_with_a_rounding_force_is_no_error(share, runs, tmp_path):
    """A disc without contacts under a force below 1e-6 of the RMS sintering force (what the
    rounding removed from a free cluster leaves on a disc a closing gap joined to it for part
    of a step) runs on with a warning and stays at rest; a force 1e-5 of it stops the run
    naming the disc, as any force that no contact resists."""
    x, radii = packing50()
    lone = np.vstack([x, [[x[:, 0].max() + 10 * R50, 0.0]]])
    log = tmp_path / "log.lammps"
    lmp = new_lammps(["-screen", "none", "-log", str(log), "-nocite"])
    error = None
    try:
        lmp.commands_string(
            setup_script(lone, np.append(radii, R50), "fix od all sinter/overdamped tol 1e-9")
            + "compute pl all pair/local force\n"
            + f"dump pl all local 1 {tmp_path / 'pl.txt'} c_pl\nrun 0\nundump pl\n"
        )
        rms = float(np.sqrt(np.mean(lmp.numpy.extract_compute("pl", 2, 1) ** 2)))
        lmp.commands_string(
            f"group lone id 51\nfix push lone addforce {share * rms!r} 0 0\ntimestep 1\nrun 3\n"
        )
        lone_v = state(lmp)["v"][50]
    except Exception as exc:
        error = str(exc)
    finally:
        lmp.close()
    if runs:
        assert error is None, error
        assert "atom 51 has no contact" in log.read_text()
        assert np.all(lone_v == 0.0)
    else:
        assert error is not None and "atom 51 has a force" in error, error
