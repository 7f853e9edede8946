"""fix sinter/overdamped on the 500-disc benchmark layer: steps against a direct solve, and the
benchmark's fast mode (self-convergence)."""

from __future__ import annotations

import numpy as np
import pytest
from odlaw import INERTIA, setup_script, state, viscous_system
from runtools import load_workflow

from sinternet.lammps_env import new_lammps
from sinternet.physics import COPPER, Material


def _bench_overdamped():

    return load_workflow("bench_overdamped")


def min_norm_velocities(x, radii, masses, m: Material = COPPER, amin: float = 0.0):
    """The velocities of least kinetic energy that balance the forces: C V = b solved by the
    eigen-decomposition of M^-1/2 C M^-1/2 (dense), M = diag(m, m, 0.4 m R^2) per disc.  Unlike
    :func:`direct_velocities` it needs no list of the mechanisms: a disc with one contact (it
    can roll on it) or a loose chain has zero modes of C besides the rigid motions of its
    cluster, and the least-energy solution has none of them.

    Returns the velocities (N, 3), the weights ``M^1/2`` (3N,) and an orthonormal basis (3N, k)
    of the zero modes in the coordinates ``M^1/2 V``."""
    C, b, _ = viscous_system(x, radii, m, amin)
    mdiag = np.column_stack([masses, masses, INERTIA * masses * radii**2]).ravel()
    s = 1.0 / np.sqrt(mdiag)
    lam, q = np.linalg.eigh(s[:, None] * C.toarray() * s[None, :])
    keep = lam > 1e-12 * lam[-1]
    y = q[:, keep] @ ((q[:, keep].T @ (s * b)) / lam[keep])
    return (s * y).reshape(len(x), 3), 1.0 / s, q[:, ~keep]


def test_benchmark_layer_steps_equal_a_direct_solve():
    """The benchmark's 500-particle layer (the paper's), checked independently of the fix: at
    each of three Euler steps (order 1, dt = 1 s) the fix's velocities equal the direct solve
    of C V = F_s assembled in Python from Eq. (1) at the fix's positions, and the positions
    move by dt V.

    C has 50 zero modes on this layer (rigid motions of its clusters and rattlers, and
    mechanisms), which the force balance leaves free.  The first solve (from V = 0) takes none
    of them, like the least-energy solve (measured 3.8e-14 of |V|).  Later solves start from
    the previous V; CG with the mass preconditioner moves V only within the range of C (in the
    coordinates M^1/2 V), so their part in the zero modes of the moved geometry is exactly the
    previous V's part in them (measured 5.7e-7 and 1.1e-6 of |V|, equal to the prediction to
    3e-16).  The part that the balance determines equals the direct solve at every step
    (measured <= 3.3e-12 relative).
    """
    bench = _bench_overdamped()
    x, radii, _ = bench.make_packing(0)
    assert len(x) == 500
    lmp = new_lammps()
    lmp.commands_string(
        setup_script(
            x, radii, "fix od all sinter/overdamped tol 1e-12 maxiter 100000 adaptive 0 order 1"
        )
        + "timestep 1.0\n"
    )
    lmp.command("run 0 post no")
    balanced, free, carried, moves, prev = [], [], [], [], None
    for _ in range(3):
        s = state(lmp)
        ref, w, zero = min_norm_velocities(s["x"], s["radius"], s["mass"], COPPER, amin=0.01)
        # the difference in the coordinates M^1/2 V, split into zero modes and the rest
        d = w * (np.column_stack([s["v"], s["w"]]) - ref).ravel()
        d_free = zero @ (zero.T @ d)
        norm = np.linalg.norm(w * ref.ravel())
        balanced.append(np.linalg.norm(d - d_free) / norm)
        free.append(np.linalg.norm(d_free) / norm)
        if prev is not None:  # Euler: x_n = x_(n-1) + dt v_(n-1)
            y_prev = w * np.column_stack([prev["v"], prev["w"]]).ravel()
            carried.append(np.linalg.norm(d_free - zero @ (zero.T @ y_prev)) / norm)
            moves.append(
                np.abs(s["x"] - prev["x"] - 1.0 * prev["v"]).max() / np.abs(prev["v"]).max()
            )
        prev = s
        lmp.command("run 1 pre no post no")
    lmp.close()
    assert zero.shape[1] >= 3  # (50 on this layer)
    assert max(balanced) <= 1e-11, balanced
    assert free[0] <= 1e-12 and max(carried) <= 1e-12, (free, carried)
    assert min(free[1:]) > 1e3 * max(carried)  # (the prediction is not trivially zero)
    # (round-off of the positions, ~3 mm, against a step of ~5 nm: measured 4.8e-11)
    assert max(moves) <= 1e-9, moves


def test_benchmark_fast_mode_self_convergence(tmp_path):
    """workflows/bench_overdamped.py --fast: the paper's layer to 1e4 s on 2 ranks.  A
    self-convergence check: the "reference" is the same fix at tight settings (tol 1e-10,
    adaptive 0.005), so this tests that the benchmark's setting is within 1 % of the fix's
    own converged answer and closer to it than explicit DEM; the fix itself is checked
    against an independent direct solve on this layer by the test above.  Measured on the
    amorphous paper500 layer: 0.65 % RMS and 2.2e-3 R max for the positions setting (tol 5e-4,
    adaptive 0.3, growth 1.3), 0.27 % and 2.3e-4 R for the driver's default, 94 % for
    explicit DEM."""
    import json

    bench = _bench_overdamped()
    out = tmp_path / "bench.json"
    bench.main(["--fast", "--output", str(out)])
    run = json.loads(out.read_text())["runs"][0]
    od, ex = run["overdamped"]["error"], run["explicit"]["error"]
    assert run["overdamped"]["time"] == pytest.approx(1e4, rel=1e-9)
    assert od["rms_dx_over_rms_displacement"] <= 0.01
    assert od["max_dx_over_R"] <= 0.005
    default = run["overdamped_default"]["error"]
    assert default["rms_dx_over_rms_displacement"] <= 0.005
    assert default["max_dx_over_R"] <= 5e-4
    assert ex["rms_dx_over_rms_displacement"] > od["rms_dx_over_rms_displacement"]
    assert run["overdamped"]["steps"] < 0.1 * run["explicit"]["steps"]
    # the work-precision chart of the run (a PNG next to the JSON)
    png = out.with_name("bench_work_precision_10000s.png")
    assert png.exists() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
