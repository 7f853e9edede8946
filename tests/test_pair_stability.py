"""pair sinter/coble warns when an explicit run's timestep passes the stability bound.

Velocity Verlet of the viscous law is stable for dt < 2 m_i / S_i (m_i / S_i with one contact),
S_i = sum over the contacts of atom i of max(c_n, 3.5 c_t): the bound of the driver's guard,
computed independently of the C++ by ``sinternet.stability`` (Python, from ``sinternet.physics``).  Past it a run need not
blow up and may go on wrong, so the pair style checks it during the run and warns once.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from odtools import atoms, box, fix_line, header, pair
from pairtools import run_lmp

from sinternet import stability
from sinternet.physics import COPPER

R = 40e-6
MASS = 1e-3
WARNING = re.compile(r"exceeds the explicit stability bound (\S+) s of atom (\d+) \((\d+) contacts")


def chain(radii_overlaps):
    """Discs on the x axis, each overlapping the last by the given share of R_p."""
    x, rad = [np.zeros(3)], [radii_overlaps[0][0]]
    for r, f in radii_overlaps[1:]:
        rp = 2 * rad[-1] * r / (rad[-1] + r)
        x.append(x[-1] + np.array([rad[-1] + r - f * rp, 0.0, 0.0]))
        rad.append(r)
    x = np.array(x)
    x[:, 0] -= x[:, 0].mean()
    return x, np.array(rad)


def driver_bound(x, radii, masses) -> tuple[float, int]:
    """The driver guard's bound of the state (``sinternet.stability``, in Python from
    ``sinternet.physics``) and its atom ID."""
    st = stability.stiffness(x, radii, masses, np.arange(1, len(radii) + 1), COPPER, amin=0.01)
    return st.dt_bound, st.particle


def script(x, radii, masses, dt: float, integrator: str, grid: str = "* 1 1") -> str:
    return (
        header(2)
        + f"processors {grid}\n"
        + box((-10 * R, -10 * R, -R), (10 * R, 10 * R, R))
        + atoms(x, radii, masses)
        + pair(amin=0.01, skin=0.05 * R)
        + integrator
        + f"\nfix e2d all enforce2d\ntimestep {float(dt)!r}\nthermo 10\nrun 3\n"
    )


def warned(log: str):
    m = WARNING.search(log)
    return None if m is None else (float(m.group(1)), int(m.group(2)), int(m.group(3)))


def two_discs():
    x, radii = chain([(R, 0.0), (1.1 * R, 2e-3)])
    bound, _ = driver_bound(x, radii, np.full(2, MASS))  # (one contact: m / S)
    return x, radii, bound


@pytest.mark.parametrize("share, expect", [(1.3, True), (0.7, False)])
def test_two_discs_warn_only_past_the_bound(tmp_path, share, expect):
    x, radii, bound = two_discs()
    run_lmp(script(x, radii, np.full(2, MASS), share * bound, "fix 1 all nve/sphere"), tmp_path)
    found = warned((tmp_path / "log.lammps").read_text())
    if not expect:
        assert found is None
        return
    assert found is not None
    assert found[0] == pytest.approx(bound, rel=5e-3) and found[2] == 1


def test_no_warning_in_run_0(tmp_path):
    """'run 0' integrates nothing (the driver runs it before it sets the masses): no check."""
    x, radii, bound = two_discs()
    text = script(x, radii, np.full(2, MASS), 10 * bound, "fix 1 all nve/sphere")
    run_lmp(text.replace("run 3", "run 0"), tmp_path)
    assert warned((tmp_path / "log.lammps").read_text()) is None


def test_no_warning_with_the_overdamped_fix(tmp_path):
    """fix sinter/overdamped has no inertia: no explicit bound, whatever the timestep."""
    x, radii, bound = two_discs()
    run_lmp(script(x, radii, np.full(2, MASS), 1e3 * bound, fix_line(1e-10, 0.0)), tmp_path)
    assert warned((tmp_path / "log.lammps").read_text()) is None


def v_shape():
    """A light disc (atom 2) right of x = 0 touching two discs left of it, one above and one
    below: with newton on the rank of atom 2 computes one of its two contacts and the other
    rank the other (a half list keeps a pair across ranks on the side of the lower y)."""
    r = np.array([R, 0.9 * R, 1.2 * R])
    f = (1e-3, 3e-3)
    x = np.zeros((3, 3))
    x[1, :2] = (0.3 * R, 0.0)
    for k, angle, share in ((0, 130.0, f[0]), (2, 230.0, f[1])):
        rp = 2 * r[k] * r[1] / (r[k] + r[1])
        d = r[k] + r[1] - share * rp
        x[k, :2] = x[1, :2] + d * np.array([np.cos(np.radians(angle)), np.sin(np.radians(angle))])
    return x, r


def test_bound_of_an_atom_split_over_two_ranks(tmp_path):
    """The light disc's bound 2 m / (c_12 + c_23) needs the contact that the other rank
    computes (the reverse communication); with its own contact only it would be about twice
    as large.  The 2-rank warning names the same atom and bound as the serial one."""
    x, radii = v_shape()
    masses = np.array([MASS, 0.3 * MASS, MASS])
    bound, atom = driver_bound(x, radii, masses)
    assert atom == 2
    assert x[0, 0] < 0 and x[2, 0] < 0 < x[1, 0]
    assert np.hypot(*(x[0, :2] - x[2, :2])) > radii[0] + radii[2]
    out = {}
    for ranks in (1, 2):
        d = tmp_path / f"r{ranks}"
        d.mkdir()
        run_lmp(script(x, radii, masses, 1.3 * bound, "fix 1 all nve/sphere"), d, np_ranks=ranks)
        out[ranks] = warned((d / "log.lammps").read_text())
    assert out[1] is not None and out[2] is not None
    assert out[1][1] == out[2][1] == 2 and out[1][2] == out[2][2] == 2
    assert out[1][0] == pytest.approx(bound, rel=5e-3)
    assert out[2][0] == pytest.approx(bound, rel=5e-3)
