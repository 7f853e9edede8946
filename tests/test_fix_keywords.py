"""The keywords of ``fix sinter/overdamped`` (issue #14, the fix part): every bad value stops
with a LAMMPS error that names the keyword; ``precond jacobi``, ``dtmin``/``dtmax`` and
``inertia`` each do what their definitions say."""

from __future__ import annotations

import numpy as np
import pytest
from odlaw import R50, packing50, setup_script, state
from pairtools import hex_patch

from sinternet.lammps_env import new_lammps

BAD = [
    ("precond cholesky", "precond"),
    ("precond", "precond"),
    ("gaps shut", "gaps"),
    ("hfloor 0", "hfloor"),
    ("hfloor 1", "hfloor"),
    ("hfloor tiny", "hfloor"),
    ("growth 1", "growth"),
    ("growth 0.5", "growth"),
    ("growth fast", "growth"),
    ("dtmin -1", "dtmin"),
    ("dtmin none", "dtmin"),
    ("dtmax 0", "dtmax"),
    ("dtmax -2", "dtmax"),
    ("dtmin 2 dtmax 1", "dtmin"),
    ("inertia 0", "inertia"),
    ("inertia -0.4", "inertia"),
    ("inertia disc", "inertia"),
    ("order 3", "order"),
    ("order 0", "order"),
    ("order 2.5", "order"),
    ("tol 0", "tol"),
    ("tol 1", "tol"),
    ("maxiter 0", "maxiter"),
    ("maxiter 1.5", "maxiter"),
    ("passes 0", "passes"),
    ("passes 2.5", "passes"),
    ("adaptive 1", "adaptive"),
    ("adaptive -0.1", "adaptive"),
    ("adaptive 0.5", "adaptive"),
    ("adaptive 0.42 growth 1.5", "growth"),
    ("amin 1", "amin"),
    ("amin -0.01", "amin"),
    ("landevery 0", "landevery"),
    ("stoptime soon", "stoptime"),
    ("speed 1", "unknown keyword 'speed'"),
]


@pytest.mark.parametrize("bad,key", BAD, ids=[b for b, _ in BAD])
def test_bad_value_names_the_keyword(bad, key):
    x, radii = packing50()
    lmp = new_lammps()
    with pytest.raises(Exception) as info:
        lmp.commands_string(setup_script(x, radii, f"fix od all sinter/overdamped {bad}"))
    lmp.close()
    msg = str(info.value)
    assert "sinter/overdamped" in msg and key in msg, msg


def test_adaptive_rule_accepts_the_stable_side():
    """adaptive < 1/(1 + growth) (order 2) and < 1 (order 1) are accepted."""
    x, radii = packing50()
    for ok in ("adaptive 0.45 growth 1.2", "adaptive 0.39 growth 1.5", "adaptive 0.9 order 1"):
        lmp = new_lammps()
        lmp.commands_string(setup_script(x, radii, f"fix od all sinter/overdamped {ok}"))
        lmp.close()


def patch(n: int = 19, seed: int = 1):
    """A jittered triangular patch: every inner disc has 6 necks, none hangs on one."""
    x = hex_patch(n, R50, 2e-3 * R50, 2e-4 * R50, seed=seed)
    return x, np.full(len(x), R50)


def solved(fix: str, x, radii, runs: int = 0, masses=None):
    extra = (
        ""
        if masses is None
        else "".join(f"set atom {k + 1} mass {float(m)!r}\n" for k, m in enumerate(masses))
    )
    lmp = new_lammps()
    lmp.commands_string(setup_script(x, radii, fix, extra=extra) + "timestep 1e-3\n")
    lmp.command("run 0")
    for _ in range(runs):
        lmp.command("run 1 pre no post no")
    s = state(lmp)
    lmp.close()
    return s


def test_precond_jacobi_solves_to_the_same_velocities():
    """Without mechanisms the balance fixes every velocity (up to the rigid motions, which
    the projection fixes for both): jacobi and globalmass agree to the tolerance."""
    x, radii = patch()
    a = solved("fix od all sinter/overdamped tol 1e-10 precond globalmass", x, radii)
    b = solved("fix od all sinter/overdamped tol 1e-10 precond jacobi", x, radii)
    va = np.column_stack([a["v"], a["w"] * R50])
    vb = np.column_stack([b["v"], b["w"] * R50])
    assert np.linalg.norm(va) > 0
    assert np.linalg.norm(va - vb) <= 1e-7 * np.linalg.norm(va)


def step_series(fix: str, steps: int = 40):
    # seed 1 of the amorphous random50: its 40 steps hold no contact event that a step of
    # 0.015 s would carry too far (seeds 0, 2, 4, 5 do: there dtmin 0.015 is rightly an error)
    x, radii = packing50(seed=1)
    lmp = new_lammps()
    lmp.commands_string(setup_script(x, radii, fix) + "timestep 1e-2\n")
    lmp.command("run 0 post no")
    dts = []
    for _ in range(steps):
        lmp.command("run 1 pre no post no")
        dts.append(lmp.numpy.extract_fix("od", 0, 1, 2))  # f_od[3]: the current dt
    lmp.close()
    return np.array(dts)


def test_dtmin_dtmax_bound_the_adaptive_step():
    free = step_series("fix od all sinter/overdamped adaptive 0.1 growth 1.2")
    assert free.max() > 0.5 and free.min() < 0.05  # the step grows from 1e-2 s
    capped = step_series("fix od all sinter/overdamped adaptive 0.1 growth 1.2 dtmax 0.2")
    assert capped.max() == pytest.approx(0.2) and np.all(capped <= 0.2)
    floored = step_series("fix od all sinter/overdamped adaptive 0.1 growth 1.2 dtmin 0.015")
    assert free[:3].min() < 0.015
    assert np.all(floored >= 0.015) and floored[:3].min() == pytest.approx(0.015)
    # a dtmin above the stability limit of the step is an error that names it
    with pytest.raises(Exception, match="dtmin 0.2 forces a step that cannot be accurate"):
        step_series("fix od all sinter/overdamped adaptive 0.1 dtmin 0.2")


def angular_momentum(s, factor: float) -> float:
    m, r = s["mass"], s["radius"]
    com = (m[:, None] * s["x"]).sum(0) / m.sum()
    d = s["x"] - com
    return float(
        np.sum(m * (d[:, 0] * s["v"][:, 1] - d[:, 1] * s["v"][:, 0]) + factor * m * r**2 * s["w"])
    )


@pytest.mark.parametrize("factor", [0.4, 0.5])
def test_inertia_sets_the_conserved_angular_momentum(factor):
    """After every solve the free cluster has zero angular momentum with I = inertia m R^2
    (and zero momentum); with the other factor it does not (the spins are not zero; the masses
    differ, so the spins do not cancel in it)."""
    x, radii = patch(n=12, seed=3)
    masses = np.random.default_rng(0).uniform(0.5, 2.0, len(x))
    s = solved(
        f"fix od all sinter/overdamped tol 1e-12 inertia {factor}", x, radii, runs=3, masses=masses
    )
    m, r = s["mass"], s["radius"]
    orbital = np.sum(m * np.hypot(*s["v"].T) * R50)
    spin = np.sum(m * r**2 * s["w"])  # what the factor multiplies
    assert abs(spin) >= 1e-4 * orbital  # the spins take part
    assert np.abs((m[:, None] * s["v"]).sum(0)).max() <= 1e-9 * orbital / R50
    # the angular momentum with the given factor is zero, with the other one it is not
    other = 0.9 - factor
    assert abs(angular_momentum(s, other)) == pytest.approx(abs(0.1 * spin), rel=1e-3)
    assert abs(angular_momentum(s, factor)) <= 1e-4 * abs(0.1 * spin)
