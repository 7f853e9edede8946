"""The coarse-space study (workflows/coarse_space_study.py): the rigid sets are rigid, the safe
coarse spaces keep the mass-orthogonality to the mechanisms and the unsafe one does not, all
against independent answers (the nullity of C by SVD, a dense pseudo-inverse)."""

from __future__ import annotations

import doctest
import json

import numpy as np
import pytest
import scipy.sparse as sp
from runtools import load_workflow

from sinternet.packing import random_packing
from sinternet.soft_modes import floppy as ff
from sinternet.soft_modes import rigid_sets as rs
from sinternet.soft_modes import solvers as so
from sinternet.soft_modes import viscous_system as sv
from sinternet_studies import coarse_space as cs

R = 127e-6


def nullity(system: sv.ViscousSystem, members: np.ndarray) -> int:
    """The dimension of the null space of C over the necks inside ``members`` (SVD)."""
    inside = np.flatnonzero(np.isin(system.i, members) & np.isin(system.j, members))
    dofs = np.sort(np.concatenate([3 * members, 3 * members + 1, 3 * members + 2]))
    local = np.searchsorted(dofs, system.neck_dofs[inside])
    c = sv.neck_matrix(system.blocks[inside], local, len(dofs)).toarray()
    sq = np.sqrt(system.mass[dofs])
    k = c / np.outer(sq, sq)  # M^-1/2 C M^-1/2: translations and spins on one scale
    sing = np.linalg.svd(k, compute_uv=False)
    return int(np.sum(sing <= 1e-10 * sing[0]))


def layer(centres, overlap=0.02):
    """Equal discs of radius R at ``centres`` (in units of 2 R, so that neighbours at distance
    1 touch), moved together so that touching pairs overlap by ``overlap`` R."""
    x = np.asarray(centres, dtype=float) * 2.0 * R * (1.0 - overlap / 2.0)
    return x, np.full(len(x), R)


def labels_of(x, radii):
    system = sv.viscous_system(x, radii)
    return system, rs.rigid_sets(len(x), system.i, system.j, system.pins)


H = np.sqrt(3.0) / 2.0
CASES = {
    # name: centres, the sets expected (lists of discs)
    "triangle": ([(0, 0), (1, 0), (0.5, H)], [[0, 1, 2]]),
    "four-bar ring": ([(0, 0), (1, 0), (1, 1), (0, 1)], [[0], [1], [2], [3]]),
    "rhombus (two triangles)": ([(0, 0), (1, 0), (0.5, H), (1.5, H)], [[0, 1, 2, 3]]),
    "hanging disc": ([(0, 0), (1, 0), (0.5, H), (0.5, H + 1)], [[0, 1, 2], [3]]),
    # two triangles joined by two necks across a square (rule 3)
    "two pins": ([(0, 0), (1, 0), (0.5, -H), (0, 1), (1, 1), (0.5, 1 + H)], [[0, 1, 2, 3, 4, 5]]),
}


@pytest.mark.parametrize("name", CASES)
def test_rigid_sets_of_hand_built_frameworks(name):
    centres, expected = CASES[name]
    system, lab = labels_of(*layer(centres))
    got = sorted(sorted(np.flatnonzero(lab == v).tolist()) for v in np.unique(lab))
    assert got == sorted(expected)
    for members in got:
        if len(members) > 1:  # independent check: only the 3 rigid motions are left
            assert nullity(system, np.array(members)) == 3


def test_body_triangle_and_one_pin():
    """Three triangles joined pairwise by one neck each are one rigid set (rule 4); two joined
    by one neck are two sets, and their union is a mechanism (nullity 4)."""
    tri = np.array([(0, 0), (1, 0), (0.5, H)])
    two = np.concatenate([tri, tri + (2, 0)])  # discs 1 and 3 touch: one neck
    system, lab = labels_of(*layer(two))
    assert len(np.unique(lab)) == 2
    assert nullity(system, np.arange(6)) == 4
    three = np.concatenate([two, tri + (1, 2 * H)])  # its 0 touches 2, its 1 touches 5
    system, lab = labels_of(*layer(three))
    assert len(np.unique(lab)) == 1
    assert nullity(system, np.arange(9)) == 3


@pytest.fixture(scope="module")
def sintered():
    """150 discs at area fraction 0.8, pulled 3 % towards the centre (necks everywhere)."""
    p = random_packing(n=150, area_fraction=0.8, seed=2)
    x = np.asarray(p.positions, dtype=float)[:, :2] * 0.97
    return x, np.asarray(p.radii, dtype=float)


def test_every_rigid_set_of_a_random_layer_is_rigid(sintered):
    system, lab = labels_of(*sintered)
    sizes = np.bincount(lab)
    assert sizes.max() >= 20
    for v in np.flatnonzero(sizes >= 3):
        assert nullity(system, np.flatnonzero(lab == v)) == 3
    # and the layer as a whole is not rigid: the rules left discs out for a reason
    assert nullity(system, np.arange(len(lab))) > 3


def direct_solution(system: sv.ViscousSystem) -> np.ndarray:
    """The mass-orthogonal solution of C V = b: M^-1/2 pinv(M^-1/2 C M^-1/2) M^-1/2 b."""
    live = np.flatnonzero(system.live)
    s = 1.0 / np.sqrt(system.mass[live])
    k = s[:, None] * system.C[live][:, live].toarray() * s[None, :]
    v = np.zeros(len(system.mass))
    v[live] = s * (np.linalg.pinv(k, rcond=1e-12, hermitian=True) @ (s * system.b[live]))
    return v


def test_safe_coarse_space_keeps_the_mechanisms(sintered):
    x, radii = sintered
    system, lab = labels_of(x, radii)
    ref = direct_solution(system)
    d = 3.0 * 2.0 * radii.mean()
    v, _ = so.pcg(system, so.mass_preconditioner(system), 1e-9)
    assert so.mass_error(v, ref, system.mass) < 1e-6
    for per in (0, 4):
        z, r, g = cs.coarse_space(system, x, lab, d, per)
        assert z.shape[1] > 0
        # every coarse vector is mass-orthogonal to the null space of C
        zt = (z - r @ sp.csr_matrix(g)).toarray()
        live = np.flatnonzero(system.live)
        s = 1.0 / np.sqrt(system.mass[live])
        lam, vec = np.linalg.eigh(s[:, None] * system.C[live][:, live].toarray() * s[None, :])
        null = s[:, None] * vec[:, lam <= 1e-12 * lam[-1]]
        m = system.mass[live][:, None]
        overlap = (null.T @ (m * zt[live])) / np.sqrt(np.sum(m * zt[live] ** 2, axis=0))
        overlap /= np.sqrt(np.sum(m * null**2, axis=0))[:, None]
        assert null.shape[1] > 3 and np.abs(overlap).max() < 1e-8
        v, _ = so.pcg(system, so.TwoLevel(system, z, r, g), 1e-9)
        assert so.mass_error(v, ref, system.mass) < 1e-6
    # plain aggregation over all discs is not safe: the solver sets how the mechanisms move
    z, r, g = cs.coarse_space(system, x, np.zeros(len(x), dtype=int), d, 0, min_set=1)
    v, _ = so.pcg(system, so.TwoLevel(system, z, r, g), 1e-9, maxiter=3000)
    assert so.mass_error(v, ref, system.mass) > 1e-2


def test_floppy_components_give_the_whole_null_space(sintered):
    """The local mechanisms of the floppy components (the largest rigid set fixed) and the
    rigid motions of its cluster span the null space of C: the same dimension as the dense
    spectrum's zero modes, and C maps every column to zero."""
    x, radii = sintered
    system, lab = labels_of(x, radii)
    modes = ff.floppy_modes(system, x, lab)
    live = np.flatnonzero(system.live)
    s = 1.0 / np.sqrt(system.mass[live])
    lam = np.linalg.eigvalsh(s[:, None] * system.C[live][:, live].toarray() * s[None, :])
    nullity = int(np.sum(lam <= 1e-12 * lam[-1]))
    nb = modes.null.toarray()
    assert nullity > 3 and nb.shape[1] == nullity
    assert np.linalg.matrix_rank(nb * np.sqrt(system.mass)[:, None], tol=1e-8) == nullity
    cn = system.C @ nb
    scale = np.abs(system.C).max() * np.abs(nb).max()
    assert np.abs(cn).max() <= 1e-9 * scale


def test_soft_space_keeps_the_mechanisms(sintered):
    x, radii = sintered
    system, lab = labels_of(x, radii)
    modes = ff.floppy_modes(system, x, lab)
    ringed = ff.floppy_modes(system, x, lab, rings=1)
    assert ringed.null.shape == modes.null.shape  # the same mechanisms, grown or not
    for m in (modes, ringed):
        z, r, g = ff.soft_space(m, 1e-2)
        assert z.shape[1] > 0
        v, _ = so.pcg(system, so.TwoLevel(system, z, r, g), 1e-9)
        assert ff.null_content(modes, v) < 1e-8
        assert so.mass_error(v, direct_solution(system), system.mass) < 1e-6


def test_rigid_sets_example_runs():
    failures, tried = doctest.testmod(rs)
    assert tried > 0 and failures == 0


def test_study_fast(tmp_path):
    study = load_workflow("coarse_space_study")
    out = study.main(["--fast", "--output", str(tmp_path / "cs.json")])
    assert json.loads((tmp_path / "cs.json").read_text()) == json.loads(json.dumps(out))
    assert "| unsafe |" in (tmp_path / "cs.md").read_text()
    for row in out["rows"]:
        c = row["cases"]
        assert 0.5 < row["in_rigid_sets"] <= 1.0
        # the rules are sound: the exact rigid component holds their largest set
        assert row["exact_rigid_component"] >= row["largest_rigid_set"] - 1e-12
        safe = ("mass", "rigid", "local", "local_fine_smoothed", "ideal_40", "ideal_safe_40")
        safe += ("soft_0.01", "soft_ring_0.01")
        assert row["floppy"]["local_mechanisms"] >= 0
        for name in safe + ("ideal_exact_40",):
            assert c[name]["mass_error_1e-06"] < 1e-4, name
        for name in ("unsafe", "unsafe_fine_smoothed"):
            assert c[name]["mass_error_1e-06"] > 1e-2, name
        # the exact slow modes cut the iterations; restricted to the rigid sets they cut less
        assert c["ideal_40"]["iterations_1e-06"] < c["ideal_safe_40"]["iterations_1e-06"]
        assert c["ideal_safe_40"]["iterations_1e-06"] < c["mass"]["iterations_1e-06"]


def test_shifted_factor_keeps_the_mechanisms(sintered):
    """CG preconditioned by the exact inverse of C + beta M (beta = 1e-9 lambda_max) reaches
    the mass-orthogonal solution (the dense pseudo-inverse) in a few iterations on a layer
    with mechanisms, where M^-1-CG needs hundreds; a factor of C + beta I, which does not map
    M n onto n, leaves a part along the mechanisms that the m -> 0 limit forbids."""
    x, radii = sintered
    system = sv.viscous_system(x, radii)
    ref = direct_solution(system)
    factor = so.ShiftedFactor(system, 1e-9)
    v, its = so.pcg(system, factor, 1e-8, 100)
    assert its <= 5, its
    assert so.mass_error(v, ref, system.mass) < 1e-6
    _, its_mass = so.pcg(system, so.mass_preconditioner(system), 1e-8, 100000)
    assert its_mass > 20 * its
    # the same with the identity in place of M: not mass-orthogonal to the mechanisms
    mean_mass = np.full(len(system.mass), system.mass[system.live].mean())
    w, _ = so.pcg(system, so.ShiftedFactor(system, 1e-9, diagonal=mean_mass), 1e-8, 100)
    assert so.mass_error(w, ref, system.mass) > 100 * so.mass_error(v, ref, system.mass)


def test_shifted_factor_study_fast(tmp_path):
    study = load_workflow("shifted_factor_study")
    out = study.main(["--fast", "--output", str(tmp_path / "sf.json")])
    assert json.loads((tmp_path / "sf.json").read_text()) == json.loads(json.dumps(out))
    assert "LU(C + 1e-09 λ_max M)" in (tmp_path / "sf.md").read_text()
    for row in out["rows"]:
        mass_its = row["mass_cg"][1]["iterations"]
        for entry in row["shifted"]:
            for solve in entry["solves"]:
                assert solve["iterations"] <= 5 < mass_its
                assert solve["missed"] < 1e-4 and solve["null_part"] < 1e-4
