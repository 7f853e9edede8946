"""fix sinter/overdamped on 2 MPI ranks (``mpiexec -n 2``) against 1 rank.

The parts of the fix that only run in parallel: the forward and reverse communication of the CG
vectors and of the diagonal, the cluster labels propagated across ranks (a cluster split by the
subdomain boundary is one cluster), and the momentum projection summed over ranks.  A hand-built
set of structures straddling the boundary x = 0 of the two subdomains (``processors * 1 1``):
isolated discs on both sides, separate clusters, and mechanisms (a hinged chain, a hanging disc)
split over the ranks; then the paper's 500-disc layer.  Independent answers: the serial run, and
the zero momentum and angular momentum of every free cluster.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from odtools import INERTIA, atoms, box, cluster_momenta, contacts, fix_line, header, pair
from pairtools import read_custom_dump, run_lmp
from runtools import write_preset

from sinternet import packing

R = 40e-6
MASS = 4.5e-11
FINAL = (
    "write_dump all custom final.dump id x y vx vy omegaz radius mass modify sort id "
    "format float %.17g\n"
    'print "FINAL $(step) $(time:%.17g) $(f_od[4]) $(f_od[6])"\n'
    'print "SOLVER $(f_od[5]) $(f_od[12]) $(f_od[16]) $(f_od[17]) $(f_od[19])"\n'
)
INITIAL = "write_dump all custom initial.dump id x y modify sort id format float %.17g\n"


def structures():
    """Discs (2D): a 5-disc flower centred near x = 0 with a disc hanging on a petal, a hinged
    3-disc chain and a pair across x = 0, a 4-disc chain wholly on the right, and one isolated
    disc on each side.  Overlaps of 1e-3 .. 3e-3 R_p, unequal radii."""
    rng = np.random.default_rng(7)
    pts, rad = [], []

    def add(p, r):
        pts.append(np.array([p[0], p[1], 0.0]))
        rad.append(r)

    def touching(k, r, angle, f):
        """A disc of radius r touching disc k at the angle, overlap f R_p."""
        rk = rad[k]
        rp = 2 * rk * r / (rk + r)
        d = rk + r - f * rp
        add(pts[k][:2] + d * np.array([np.cos(angle), np.sin(angle)]), r)

    add((0.2 * R, 0.0), R)  # 0: the flower's centre
    for a in range(4):  # 1..4: petals
        touching(0, R * (0.96 + 0.02 * a), np.pi / 2 * a + 0.1 * a, 1e-3 * (1 + a * 0.5))
    touching(3, 0.9 * R, np.pi + 0.7, 2e-3)  # 5: hanging on petal 3
    add((-1.0 * R, 9 * R), R)  # 6, 7, 8: the chain
    touching(6, 0.95 * R, 0.2, 1.5e-3)
    touching(7, 1.05 * R, -0.5, 2.5e-3)
    add((-0.9 * R, -9 * R), R)  # 9, 10: the pair
    touching(9, 1.1 * R, 0.1, 2e-3)
    add((10 * R, 2 * R), R)  # 11..14: right chain
    touching(11, R, 0.0, 1e-3)
    touching(11, 0.9 * R, 2.0, 2e-3)
    touching(12, 1.1 * R, -1.0, 3e-3)
    add((-12 * R, 0.0), R)  # 15: isolated, left
    add((12 * R, -8 * R), 0.9 * R)  # 16: isolated, right
    x = np.array(pts)
    x[:, :2] += rng.uniform(-1e-4 * R, 1e-4 * R, size=(len(x), 2))
    return x, np.array(rad)


CLUSTERS = [np.arange(6), np.arange(6, 9), np.arange(9, 11), np.arange(11, 15)]
ISOLATED = (15, 16)


def structures_script(x, radii, fix, steps, grid="* 1 1"):
    return (
        header(2)
        + f"processors {grid}\n"
        + box((-16 * R, -16 * R, -R), (16 * R, 16 * R, R))
        + atoms(x, radii, MASS * (radii / R) ** 2)
        + pair(amin=0.01, skin=0.05 * R)
        + fix
        + "\nfix e2d all enforce2d\ntimestep 0.05\n"
        + f"thermo {steps}\n"
        + INITIAL
        + f"run {steps}\n"
        + FINAL
    )


def run_both(tmp_path, script, name):
    out = {}
    for ranks in (1, 2):
        d = tmp_path / f"{name}{ranks}"
        d.mkdir()
        run_lmp(script, d, np_ranks=ranks)
        log = (d / "log.lammps").read_text()
        out[ranks] = (read_custom_dump(d / "final.dump"), read_custom_dump(d / "initial.dump"), log)
    return out


def solver_counts(log: str) -> tuple[float, ...]:
    """The cumulative CG iterations and factorisations at the end of the run, the atoms of the
    factor's interface between the ranks, the rounds of closing gaps and the solves that the
    factor's update for them served (one rank)."""
    rows = re.findall(r"^SOLVER (\S+) (\S+) (\S+) (\S+) (\S+)$", log, flags=re.M)
    assert rows, "no SOLVER line in the log"
    return tuple(float(v) for v in rows[-1])


def final_values(log: str) -> list[float]:
    """step, time, contacts, free clusters at the end of the run (the FINAL line)."""
    rows = re.findall(r"^FINAL (\S+) (\S+) (\S+) (\S+)$", log, flags=re.M)
    assert rows, "no FINAL line in the log"
    return [float(v) for v in rows[-1]]


@pytest.mark.parametrize("precond", ["precond globalmass", "precond factor"])
def test_structures_split_over_two_ranks(tmp_path, precond):
    """Clusters, mechanisms and isolated discs split by the subdomain boundary: 2 ranks give
    the same trajectory as 1 (to 1e-9 of the displacement), count the same 4 free clusters,
    and every cluster keeps zero momentum and angular momentum; the isolated discs stay.
    With the factor (the whole layer's matrix factorised on rank 0), the mechanisms split over
    the ranks move as on one rank, in as many CG iterations (each rank's factor with the
    interface's Schur complement on rank 0 is the same exact inverse); they differ by more
    (1e-7) only because the factor amplifies the rounding along a mechanism by 1 / beta, and 2
    ranks sum in another order."""
    x, radii = structures()
    assert len(contacts(x, radii)) == 4 + 1 + 2 + 1 + 3
    script = structures_script(x, radii, fix_line(1e-12, 0.0, precond), 40)
    out = run_both(tmp_path, script, "s")
    (a, a0, log1), (b, _, log2) = out[1], out[2]
    assert final_values(log1)[3] == 4 and final_values(log2)[3] == 4  # free clusters
    disp = np.hypot(a["x"] - a0["x"], a["y"] - a0["y"]).max()
    assert disp > 1e-4 * R
    close = 1e-7 if precond == "precond factor" else 1e-9
    for key in ("x", "y"):
        assert np.abs(a[key] - b[key]).max() <= close * disp, key
    vscale = np.hypot(a["vx"], a["vy"]).max()
    for key in ("vx", "vy"):
        assert np.abs(a[key] - b[key]).max() <= 10 * close * vscale, key
    assert np.abs(a["omegaz"] - b["omegaz"]).max() * R <= 10 * close * vscale
    (iters1, factors1, kept1, *_), (iters2, factors2, kept2, *_) = (
        solver_counts(log1),
        solver_counts(log2),
    )
    if precond == "precond factor":
        assert factors1 == factors2 >= 40 and abs(iters2 - iters1) <= 0.05 * iters1
        assert iters1 <= 10 * factors1  # an exact inverse: a few iterations per solve
        assert kept1 == 0 and kept2 >= 4  # the flower and the pair straddle x = 0
    for s in (a, b):
        pos = np.column_stack([s["x"], s["y"], np.zeros_like(s["x"])])
        vel = np.column_stack([s["vx"], s["vy"], np.zeros_like(s["x"])])
        w = np.column_stack([np.zeros((len(s["x"]), 2)), s["omegaz"]])
        for members in CLUSTERS:
            p, L = cluster_momenta(pos, vel, w, s["mass"], s["radius"], members, INERTIA)
            m = s["mass"][members].sum()
            assert np.abs(p).max() <= 1e-9 * m * vscale
            assert abs(L[2]) <= 1e-9 * m * vscale * R
        for k in ISOLATED:
            assert s["vx"][k] == 0.0 and s["vy"][k] == 0.0
            assert s["x"][k] == x[k, 0] and s["y"][k] == x[k, 1]


def test_factor_on_four_ranks(tmp_path):
    """precond factor on a 2 x 2 grid of ranks (newton on): the flower at the grid's centre
    is cut by both boundaries, so some of its atoms are touched by links of two other ranks,
    which with newton on may hold links whose atoms their owner never sees (the reverse
    communication tells the owners).  Against one rank: the same factorisations, as many CG
    iterations, the same trajectory to the factor's rounding (1e-7 of the displacement)."""
    x, radii = structures()
    x[:, 1] -= 0.5 * R  # (the flower's centre off y = 0, its petals across it)
    script = structures_script(x, radii, fix_line(1e-12, 0.0, "precond factor"), 40, "* * 1")
    logs, finals = {}, {}
    for ranks in (1, 4):
        d = tmp_path / f"g{ranks}"
        d.mkdir()
        run_lmp(script, d, np_ranks=ranks)
        logs[ranks] = (d / "log.lammps").read_text()
        finals[ranks] = read_custom_dump(d / "final.dump")
        start = read_custom_dump(d / "initial.dump")
    assert "4 by 1 by 1" not in logs[4] and "2 by 2 by 1" in logs[4]
    (iters1, factors1, kept1, *_), (iters4, factors4, kept4, *_) = (
        solver_counts(logs[1]),
        solver_counts(logs[4]),
    )
    assert factors1 == factors4 >= 40 and abs(iters4 - iters1) <= 0.05 * iters1
    assert kept1 == 0 and kept4 >= 6
    a, b = finals[1], finals[4]
    disp = np.hypot(a["x"] - start["x"], a["y"] - start["y"]).max()
    assert disp > 1e-4 * R
    for key in ("x", "y"):
        assert np.abs(a[key] - b[key]).max() <= 1e-7 * disp, key


def paper_layer_both(tmp_path, fix: str, tend: float, newton: str, name: str):
    """The paper's 500-disc layer, overdamped (``fix`` keywords) to ``tend`` on 1 and 2 ranks:
    the serial run's final dump, the largest difference of the positions, the largest
    displacement of the serial run, and the two logs."""
    data = write_preset("paper500", tmp_path / "paper500.data")
    return layer_both(tmp_path, data, "set group all mass 2e10\n", 0.25, fix, tend, newton, name)


def layer_both(tmp_path, data, setup: str, skin: float, fix: str, tend: float, newton, name):
    """A layer's data file (``setup``: commands after read_data; ``skin``: the neighbor skin in
    radii of 127 um) overdamped to ``tend`` on 1 and 2 ranks: the same steps, contacts and free
    clusters on both; as paper_layer_both."""
    script = (
        header(2, newton=newton)
        + f"read_data {data}\n{setup}"
        + pair(amin=0.01, skin=skin * 127e-6)
        + fix
        + "\nfix e2d all enforce2d\n"
        + "timestep 1e-3\nvariable t equal time\n"
        + f"fix halt all halt 1 v_t >= {tend:g} error continue\n"
        + "thermo 100000\n"
        + INITIAL
        + "run 100000\n"
        + FINAL
    )
    out = run_both(tmp_path, script, name)
    (a, a0, log1), (b, _, log2) = out[1], out[2]
    t1, t2 = final_values(log1), final_values(log2)
    assert t1[1] >= tend and t2[1] >= tend
    assert t1[0] == t2[0] and t1[2] == t2[2] and t1[3] == t2[3]  # steps, contacts, clusters
    disp = np.hypot(a["x"] - a0["x"], a["y"] - a0["y"]).max()
    d = max(np.abs(a["x"] - b["x"]).max(), np.abs(a["y"] - b["y"]).max())
    return a, d, disp, (log1, log2)


def test_paper_layer_two_ranks_equal_one(tmp_path):
    """The paper's 500-disc layer, overdamped with adaptive steps to 500 s: 2 ranks give the
    same positions as 1 (to 1e-7 of the displacement: the CG sums round differently, at the
    solver tolerance), the same contacts, clusters and number of steps."""
    a, d, disp, _ = paper_layer_both(
        tmp_path, fix_line(1e-10, 0.3, "growth 1.5 stoptime 500"), 500.0, "on", "p"
    )
    assert len(a["id"]) == 500 and disp > 1e-3 * 127e-6
    assert d <= 1e-7 * disp, f"1 vs 2 ranks differ by {d / disp:.2e} of the displacement"


@pytest.mark.parametrize(
    "gaps,precond", [("pass", ""), ("implicit", ""), ("implicit", "precond factor")]
)
def test_paper_layer_events_two_ranks_equal_one(tmp_path, gaps, precond):
    """The paper's layer with every growing contact implicit, gaps passing (or closing inside
    the step: gaps implicit, run.od_events = "implicit") and resume (young 0.5, newton off) to
    5000 s: 2 ranks take the same steps and end at the same positions as 1, to the solver's
    tolerance (tol 1e-8; the young contacts and closing gaps across the subdomain boundary are
    corrected by both owners, and a closing gap joins its clusters on both).  Also with the
    factor, whose matrix of the whole layer rank 0 gathers and factorises, and whose update for
    the gaps closing within a step (shared by the ranks) serves the same solves on both."""
    fix = fix_line(1e-8, 0.1, f"young 0.5 gaps {gaps} resume yes stoptime 5000 {precond}")
    name = "e" + gaps + ("f" if precond else "")
    _, d, disp, logs = paper_layer_both(tmp_path, fix, 5000.0, "off", name)
    if precond:  # the same CG iterations: the same exact inverse
        (it1, f1, kept1, rounds1, upd1), (it2, f2, kept2, rounds2, upd2) = map(solver_counts, logs)
        assert abs(it2 - it1) <= 0.05 * it1 and kept1 == 0 and kept2 > 10
        # (the rounds of closing gaps served by the factor's update on both: the same
        # factorisations; before the update worked on several ranks, two factorised anew)
        assert rounds1 == rounds2 >= 1 and upd1 == upd2 >= 1, (rounds1, rounds2, upd1, upd2)
        assert f1 == f2, (f1, f2)
    assert d <= 1e-6 * disp, f"1 vs 2 ranks differ by {d / disp:.2e} of the displacement"


def test_factor_update_serves_gaps_closing_between_the_ranks(tmp_path):
    """A random layer of 2 000 discs to 10^4 s with the factor at tol 1e-8 and the implicit
    setting: its rounds of gaps closing within a step include gaps between the two ranks'
    atoms (6 of them measured, on both ranks with newton off: the ranks share each once).  The
    factor's update serves the same solves on 2 ranks as on 1, with the same factorisations,
    and the CG iterations agree within 1 % (the exact inverse on both: measured 194 on both;
    with those gaps counted twice in the update, 197); the two end at the same positions to
    the solver's tolerance (24 factorisations and 31 updated solves on both, 2e-8 R apart)."""
    data = tmp_path / "layer2000.data"
    packing.write_data(packing.random_packing(n=2000, area_fraction=0.8, seed=1), data)
    keys = "young 0.5 gaps implicit resume yes stoptime 10000 precond factor"
    fix = fix_line(1e-8, 0.1, keys)
    _, d, disp, logs = layer_both(tmp_path, data, "", 1.0, fix, 1.0e4, "off", "w")
    (it1, f1, kept1, rounds1, upd1), (it2, f2, kept2, rounds2, upd2) = map(solver_counts, logs)
    assert kept1 == 0 and kept2 > 10 and rounds1 == rounds2 >= 10, (kept2, rounds1, rounds2)
    assert upd1 == upd2 >= rounds1 and f1 == f2, (upd1, upd2, f1, f2)
    assert abs(it2 - it1) <= 0.01 * it1, (it1, it2)
    assert d <= 1e-6 * disp, f"1 vs 2 ranks differ by {d / disp:.2e} of the displacement"


def percolation_lattice(side: int = 40, keep: float = 0.45, seed: int = 3):
    """A triangular lattice of touching discs (overlap 2e-3 R, no contact between next
    neighbours) with each site kept at probability ``keep``, near the site-percolation threshold
    1/2: clusters of every size, long branched ones crossing the subdomain boundary among them."""
    rng = np.random.default_rng(seed)
    d = 2 * R * (1 - 1e-3)
    i, j = np.meshgrid(np.arange(side), np.arange(side), indexing="ij")
    xy = np.column_stack([(i + 0.5 * (j % 2)).ravel() * d, j.ravel() * d * np.sqrt(3) / 2])
    xy = xy[rng.random(len(xy)) < keep]
    xy -= xy.mean(axis=0)
    xy += rng.uniform(-1e-5 * R, 1e-5 * R, size=xy.shape)
    return np.column_stack([xy, np.zeros(len(xy))]), np.full(len(xy), R)


def components_of_two_or_more(x, radii) -> int:
    """The independent answer: connected components of the overlap graph (scipy)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    pairs = contacts(x, radii)
    n = len(radii)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    return int(np.sum(np.bincount(label) >= 2))


@pytest.mark.parametrize("newton", ["on", "off"])
def test_clusters_of_a_percolation_lattice(tmp_path, newton):
    """The free clusters of a site-percolation lattice near its threshold (hundreds of clusters,
    long branched ones across the subdomain boundary): 1 and 2 ranks count as many as the
    connected components of >= 2 discs of the overlap graph."""
    x, radii = percolation_lattice()
    half = float(np.abs(x).max()) + 4 * R
    expected = components_of_two_or_more(x, radii)
    assert expected > 30
    script = (
        header(2, newton=newton)
        + "processors * 1 1\n"
        + box((-half, -half, -R), (half, half, R))
        + atoms(x, radii, np.full(len(radii), MASS))
        + pair(amin=0.01, skin=0.05 * R)
        + fix_line(1e-8, 0.0)
        + "\nfix e2d all enforce2d\ntimestep 0.01\nthermo 0\nrun 1\n"
        + FINAL
    )
    for ranks in (1, 2):
        d = tmp_path / f"lattice{ranks}"
        d.mkdir()
        run_lmp(script, d, np_ranks=ranks)
        assert final_values((d / "log.lammps").read_text())[3] == expected, ranks
