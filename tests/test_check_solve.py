"""sinternet check-solve (sinternet.soft_modes): the direct m -> 0 solve, and what it finds.

The hand-built case is a near-mechanism: a patch of the triangular lattice whose top row spans
a hole of three sites, so that two discs (B, C) hang between two core discs (P, Q) on three
pins. On a line the three pins make a mechanism of the chain; B and C lifted by delta R make
it a near-mechanism of stiffness ~ delta^2 (3e-13 of the largest at delta = 3e-5, as soft as
the rim of the 8 000-disc layer). The independent answer is the dense pseudo-inverse of
M^-1/2 C M^-1/2.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from runtools import load_workflow, no_traceback, sinternet

from sinternet.errors import UserError
from sinternet.packing import Packing, write_data
from sinternet.soft_modes.check import STIFF_TRIANGLES, check_state, resolve
from sinternet.soft_modes.rigid_sets import rigid_sets
from sinternet.soft_modes.solvers import mass_error, mass_preconditioner, pcg
from sinternet.soft_modes.viscous_system import viscous_system

R = 1e-6
H = 0.02  # overlap of the lattice, in R
WIDTH, ROWS = 8, 4  # the top row (ROWS) spans the hole at sites 1..3 of row ROWS - 1


def bridged_layer(delta: float, hanging: bool = False):
    """The lattice patch with the chain B, C (returned as their indices) lifted by delta R;
    ``hanging``: and a disc on one neck above the top row's last disc (it rolls on it)."""
    d = (2.0 - H) * R
    x, chain = [], []
    for j in range(ROWS + 1):
        for i in range(WIDTH):
            if j == ROWS - 1 and i in (1, 2, 3):
                continue
            if j == ROWS and i in (2, 3):
                chain.append(len(x))
            x.append([(i + 0.5 * (j % 2)) * d, j * d * np.sqrt(3.0) / 2.0])
    if hanging:
        x.append([x[-1][0], x[-1][1] + d])
    x = np.array(x)
    x[chain, 1] += delta * R
    return x, np.full(len(x), R), chain


def dense_solution(system):
    """The m -> 0 solution by the dense pseudo-inverse (eigenvalues below 1e-14 dropped)."""
    live = system.live
    s = 1.0 / np.sqrt(system.mass[live])
    a = s[:, None] * system.C[live][:, live].toarray() * s[None, :]
    lam, u = np.linalg.eigh(a)
    keep = lam > 1e-14 * lam[-1]
    v = np.zeros(len(system.b))
    v[live] = s * (u[:, keep] @ ((u[:, keep].T @ (s * system.b[live])) / lam[keep]))
    return v, lam[keep][0] / lam[-1]


@pytest.mark.parametrize("delta, within", [(0.0, 1e-9), (1e-3, 1e-7), (3e-5, 1e-3)])
def test_direct_solve_equals_the_dense_pseudo_inverse(delta, within):
    x, radii, _ = bridged_layer(delta)
    system = viscous_system(x, radii)
    v, softest = dense_solution(system)
    if delta == 3e-5:
        assert softest < 1e-12  # the case is as soft as intended
    res = resolve(system, x)
    assert mass_error(res.v, v, system.mass) < within
    assert res.refinement < within


def test_large_components_take_the_sparse_path(monkeypatch):
    """Above DENSE_MAX live entries a component's modes come from subspace iteration: the same
    mechanisms (the straight chain's and the hanging disc's rolling) and the same solution."""
    import sinternet.soft_modes.floppy as ff

    x, radii, _ = bridged_layer(0.0, hanging=True)
    system = viscous_system(x, radii)
    dense = resolve(system, x)
    monkeypatch.setattr(ff, "DENSE_MAX", 2)
    sparse = resolve(system, x)
    assert dense.modes.null.shape == sparse.modes.null.shape == (3 * len(x), 2 + 3)
    a, b, m = dense.modes.null.toarray(), sparse.modes.null.toarray(), system.mass
    inside = b @ np.linalg.solve(b.T @ (m[:, None] * b), b.T @ (m[:, None] * a))
    assert np.sqrt(np.sum(m[:, None] * (a - inside) ** 2) / np.sum(m[:, None] * a**2)) < 1e-10
    assert mass_error(sparse.v, dense.v, m) < 1e-10
    assert mass_error(dense.v, dense_solution(system)[0], m) < 1e-9


def test_a_component_beyond_the_limit_is_a_clear_error(monkeypatch):
    import sinternet.soft_modes.floppy as ff

    x, radii, _ = bridged_layer(0.0, hanging=True)
    monkeypatch.setattr(ff, "DENSE_MAX", 2)
    monkeypatch.setattr(ff, "MAX_COMPONENT", 1)
    with pytest.raises(UserError, match="floppy component of 2 discs.*up to 1"):
        check_state(x, radii)


def test_nearly_collinear_pins_stay_out_of_the_rigid_sets():
    """Rule 4 with its default threshold makes the chain part of the core (rigid, but soft);
    the check's STIFF_TRIANGLES keeps it floppy, and its near-mechanism in view."""
    x, radii, chain = bridged_layer(1e-3)
    system = viscous_system(x, radii)
    loose = rigid_sets(len(x), system.i, system.j, system.pins)
    stiff = rigid_sets(len(x), system.i, system.j, system.pins, STIFF_TRIANGLES)
    core = np.argmax(np.bincount(loose))
    assert np.all(loose[chain] == core)
    assert np.all(stiff[chain] != np.argmax(np.bincount(stiff)))


def test_check_finds_what_cg_misses_on_the_chain():
    x, radii, chain = bridged_layer(3e-5)
    system = viscous_system(x, radii)
    v, _ = dense_solution(system)
    cg, _ = pcg(system, mass_preconditioner(system), 1e-6)
    missed = mass_error(cg, v, system.mass)
    assert missed > 0.05  # M^-1 CG at the fix's default misses the chain's motion
    c = check_state(x, radii, tol=1e-6)
    assert not c.resolved and c.near_mechanisms >= 1
    assert c.missed == pytest.approx(missed, rel=1e-3)
    assert sorted(k for k, _, _ in c.worst[:2]) == sorted(chain)
    # the straight chain is an exact mechanism: nothing to miss
    x0, r0, _ = bridged_layer(0.0)
    assert check_state(x0, r0, tol=1e-6).resolved


def test_check_of_the_factor_preconditioner_is_its_own():
    """The same bridged chain with precond factor: the check solves with the factor of
    C + beta M (the fix's shift), its figures are that solve's (its miss against the dense
    solution, far fewer iterations than M^-1 CG), the report names it, and an unknown
    preconditioner is a one-line error."""
    from sinternet.soft_modes.check import FACTOR_SHIFT, report_lines
    from sinternet.soft_modes.solvers import ShiftedFactor

    x, radii, _ = bridged_layer(3e-5)
    system = viscous_system(x, radii)
    v, _ = dense_solution(system)
    fac, its = pcg(system, ShiftedFactor(system, FACTOR_SHIFT), 1e-6)
    c = check_state(x, radii, tol=1e-6, precond="factor")
    g = check_state(x, radii, tol=1e-6)
    assert c.precond == "factor" and g.precond == "globalmass"
    assert c.missed == pytest.approx(mass_error(fac, v, system.mass), rel=1e-3, abs=1e-9)
    assert c.iterations == its and c.iterations < g.iterations / 5
    assert "the factor of C + beta M" in report_lines(c)[1]
    assert "M^-1 CG" in report_lines(g)[1]
    with pytest.raises(UserError, match="precond must be one of globalmass, factor"):
        check_state(x, radii, precond="lu")


@pytest.fixture(scope="module")
def chain_data(tmp_path_factory):
    x, radii, _ = bridged_layer(3e-5)
    path = tmp_path_factory.mktemp("check") / "chain.data"
    write_data(Packing(x - x.mean(axis=0), radii, 40 * R, None, "regular", H), path)
    return path


def test_command_reports_and_writes_json(chain_data, tmp_path):
    out = tmp_path / "check.json"
    p = sinternet("check-solve", chain_data, "--json", out)
    assert "NOT resolved at tol 1e-05" in p.stdout and "tol 1e-8" in p.stdout
    data = json.loads(out.read_text())
    assert data["resolved"] is False and data["tol"] == 1e-5 and data["amin"] == 0.01
    chain = bridged_layer(3e-5)[2]  # the JSON names the discs by atom id (1-based)
    assert {w[0] for w in data["worst"][:2]} == {k + 1 for k in chain}
    strict = sinternet("check-solve", chain_data, "--strict", check=False)
    assert strict.returncode == 3
    loose = sinternet("check-solve", chain_data, "--tol", "1e-2", check=False)
    assert loose.returncode == 0 and "NOT resolved" in loose.stdout


def test_command_scan_names_the_loosest_tol(chain_data, tmp_path):
    """--scan: the state at tol 1e-4 ... 1e-8 (one line each, in the JSON too), and the
    loosest tol that resolves it, or that none does."""
    out = tmp_path / "scan.json"
    p = sinternet("check-solve", chain_data, "--scan", "--json", out)
    scan = json.loads(out.read_text())["scan"]
    assert [s["tol"] for s in scan] == [1e-4, 1e-5, 1e-6, 1e-7, 1e-8]
    assert p.stdout.count("  scan: tol ") == 5
    assert [s["iterations"] for s in scan] == sorted(s["iterations"] for s in scan)
    loosest = next((s["tol"] for s in scan if s["resolved"]), None)
    if loosest is None:
        assert "no tol down to 1e-08 resolves this state" in p.stdout
    else:
        assert f"the loosest tol that resolves this state: {loosest:g}" in p.stdout


def test_command_names_discs_by_their_atom_ids(chain_data, tmp_path):
    """A data file with other ids, in another order (as write_data of a LAMMPS run can give):
    the report names the chain's discs by their own ids."""
    lines = chain_data.read_text().splitlines()
    start = lines.index("Atoms # sphere") + 2
    n = len(bridged_layer(3e-5)[0])
    rows = [ln.split() for ln in lines[start : start + n]]
    new_id = {int(r[0]): 1000 + 7 * int(r[0]) for r in rows}  # ids 1..n -> 1007, 1014, ...
    shuffled = [" ".join([str(new_id[int(r[0])])] + r[1:]) for r in reversed(rows)]
    path = tmp_path / "renumbered.data"
    path.write_text("\n".join(lines[1:start] + shuffled + lines[start + n :]) + "\n")
    out = tmp_path / "c.json"
    sinternet("check-solve", path, "--json", out)
    worst = {w[0] for w in json.loads(out.read_text())["worst"][:2]}
    assert worst == {new_id[k + 1] for k in bridged_layer(3e-5)[2]}


def test_data_files_get_the_fix_defaults():
    """check-solve's settings for a data file are the fix's own defaults (read from its
    header, so that they cannot drift apart)."""
    from sinternet.soft_modes.command import FIX_AMIN, FIX_TOL

    header = Path(__file__).resolve().parents[1] / "lammps_plugin" / "fix_sinter_overdamped.h"
    text = header.read_text()
    assert float(re.search(r"double tol = ([0-9.e+-]+);", text).group(1)) == FIX_TOL
    assert float(re.search(r"double neck = ([0-9.e+-]+);", text).group(1)) == FIX_AMIN


@pytest.mark.parametrize(
    "args, message",
    [
        (["/no/such/state"], "no run directory or data file"),
        (["{data}", "--amin", "1.5"], "--amin must be in [0, 1)"),
        (["{data}", "--maxiter", "3"], "raise --maxiter"),
        (["{data}", "--every", "2"], "--every needs a run directory"),
    ],
)
def test_command_errors_are_one_line(chain_data, args, message):
    p = sinternet("check-solve", *[a.format(data=chain_data) for a in args], check=False)
    assert p.returncode == 2 and no_traceback(p.stderr)
    assert message in p.stderr and len(p.stderr.strip().splitlines()) == 1


def test_study_of_the_benchmark_final_states(tmp_path):
    """workflows/check_final_states.py: each kept overdamped state checked at its case's tol
    (parsed from bench_scaling's settings), explicit states skipped, a table written."""

    study = load_workflow("check_final_states")
    x, _ = study.packing(150, 1)
    kept = tmp_path / "kept"
    kept.mkdir()
    for case in ("implicit", "explicit", "tight"):
        np.save(kept / f"n150_t1000_p1_{case}.npy", x)
    out = tmp_path / "states.json"
    result = study.main(
        [
            "--positions",
            str(kept),
            "--case-tol",
            "tight=1e-8",
            "--tols",
            "1e-6",
            "--output",
            str(out),
        ]
    )
    rows = {r["case"]: r for r in result["rows"]}
    assert set(rows) == {"implicit", "tight"}
    assert [c["tol"] for c in rows["implicit"]["checks"]] == [1e-4, 1e-6]
    assert [c["tol"] for c in rows["tight"]["checks"]] == [1e-8, 1e-6]
    assert all(c["resolved"] and c["discs"] == 150 for r in rows.values() for c in r["checks"])
    assert "| 150 | 1000 | 1 | implicit |" in out.with_suffix(".md").read_text()


def test_end_of_run_warnings_name_the_cause(tmp_path):
    """A loose tol (no disc flagged) and a near-mechanism (discs flagged) get different advice."""
    from sinternet.runloop import _unresolved_message

    loose = _unresolved_message(
        {"missed": 0.015, "flagged": 0, "worst": [(7, 1.0, 0.1)]}, 1e-4, tmp_path
    )
    assert "1.5 % of the velocities' mass norm" in loose and "a tighter run.od_tol" in loose
    assert "near-mechanisms" not in loose
    near = _unresolved_message(
        {"missed": 0.997, "flagged": 16, "worst": [(212, 1.0, 38.9)]}, 1e-4, tmp_path
    )
    assert "near-mechanisms unresolved" in near and "atom 212" in near and "1e-8" in near
    assert f"sinternet check-solve {tmp_path}" in near


def rhombus_chain(count: int):
    """``count`` rhombi (two touching triangles, one redundant neck each) in a chain, each
    hanging on the one before by a single neck: count - 1 mechanisms with the first one held,
    where the Maxwell count (3 per disc less 2 per neck) says 0."""
    h = np.sqrt(3.0) / 2.0
    rhombus = np.array([(0.0, 0.0), (1.0, 0.0), (0.5, h), (1.5, h)])
    step = rhombus[3] + np.array([np.cos(np.pi / 6), -np.sin(np.pi / 6)])
    x = np.concatenate([rhombus + k * step for k in range(count)])
    return x * 2.0 * R * (1.0 - H / 2.0), np.full(len(x), R)


def test_sparse_path_finds_mechanisms_beyond_the_maxwell_count(monkeypatch):
    import sinternet.soft_modes.floppy as ff

    x, radii = rhombus_chain(30)
    system = viscous_system(x, radii)
    assert len(system.i) == 30 * 5 + 29  # the chain touches only where it should
    dense = resolve(system, x)
    monkeypatch.setattr(ff, "DENSE_MAX", 30)
    sparse = resolve(system, x)
    assert dense.modes.null.shape[1] == sparse.modes.null.shape[1] == 29 + 3
    assert mass_error(sparse.v, dense.v, system.mass) < 1e-9


def test_a_mode_at_the_precision_floor_is_reported():
    """Lifted by 1e-6 R the chain's local mode is 2e-14 lambda_max: within 10x of where double
    precision tells it from a mechanism. The check says its figures are uncertain there, and
    not at 3e-5 R."""
    from sinternet.soft_modes.check import report_lines

    for delta, floor in ((1e-6, True), (3e-5, False)):
        x, radii, _ = bridged_layer(delta)
        c = check_state(x, radii)
        assert c.at_precision_floor is floor and c.as_dict()["at_precision_floor"] is floor
        assert any("double precision" in line for line in report_lines(c)) is floor
