"""Tests of the packing generator (python/sinternet/packing.py)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from sinternet import packing as pk
from sinternet.errors import UserError
from sinternet.packing import (
    PRESETS,
    Packing,
    make_preset,
    pack_from_options,
    random_packing,
    read_data,
    regular_packing,
    sample_radii,
    summary_lines,
    write_data,
    write_metadata,
)

H0 = pk.DEFAULT_H0_OVER_R


@pytest.fixture(scope="module")
def paper() -> Packing:
    """The paper's layer (500 discs, R = 127 um, D = 6.35 mm), seed 0, built once."""
    return make_preset("paper500", seed=0)


@pytest.fixture(scope="module")
def random50() -> Packing:
    return make_preset("random50", seed=0)


@pytest.fixture(scope="module")
def poly() -> Packing:
    return random_packing(n=300, radius=50e-6, area_fraction=0.8, polydispersity=0.2, seed=3)


def _pair_overlaps(p: Packing) -> tuple[np.ndarray, np.ndarray]:
    """All pair overlaps h/R_p by brute force (independent of the cKDTree code)."""
    i, j = np.triu_indices(p.n, 1)
    r = np.linalg.norm(p.positions[i] - p.positions[j], axis=1)
    h = p.radii[i] + p.radii[j] - r
    rp = 2 * p.radii[i] * p.radii[j] / (p.radii[i] + p.radii[j])
    return h / rp, np.column_stack((i, j))


# --- the paper's layer -----------------------------------------------------------------------
def test_paper_layer_is_the_requested_one(paper: Packing) -> None:
    assert paper.n == 500 and paper.method == "random" and paper.seed == 0
    assert np.all(paper.radii == 127e-6)
    assert paper.circle_diameter == 6.35e-3
    assert paper.area_fraction == pytest.approx(0.80, rel=1e-12)
    assert paper.positions.shape == (500, 2) and paper.positions.dtype == np.float64


def test_area_fraction_equals_request() -> None:
    p = random_packing(n=120, radius=10e-6, area_fraction=0.72, seed=5)
    assert p.area_fraction == pytest.approx(0.72, rel=1e-12)
    assert p.circle_diameter == pytest.approx(2 * 10e-6 * math.sqrt(120 / 0.72), rel=1e-12)


def test_no_excess_overlap_and_inside(paper: Packing) -> None:
    x, _ = _pair_overlaps(paper)
    touching = x[x > 0]
    assert len(touching) == len(paper.contacts())
    # every contact carries the initial neck h0 (documented bound: within 50 %, in practice 15 %)
    assert touching.max() <= 1.5 * H0 and touching.min() >= 0.5 * H0
    assert paper.max_overlap_over_Rp <= 1.15 * H0 and paper.min_overlap_over_Rp >= 0.85 * H0
    # no near-contact with a vanishing neck: non-touching surfaces are at least the capture gap
    assert -x[x <= 0].max() >= paper.params["capture_gap_over_R"] * (1 - 1e-9)
    assert paper.min_gap_over_Rp() >= H0 * (1 - 1e-9)
    # all centres in the circle; for the paper's layer the discs lie entirely inside it
    assert np.all(np.hypot(*paper.positions.T) <= paper.circle_radius)
    assert paper.inside_fraction == 1.0


def test_connected_dense_random_network(paper: Packing) -> None:
    assert paper.largest_cluster_fraction >= 0.95
    # a random layer below jamming, every near contact captured: about 3.3-3.45 for seeds
    # 0-2 (the old jammed protocol had 4), far below the crystal's 6
    assert 3.0 <= paper.coordination <= 4.0
    assert paper.six_coordinated_fraction < 0.5  # local order is reported, not dominant
    assert paper.rattler_fraction < 0.05
    assert paper.triangle_count() > 50  # 72-107 for seeds 0-2
    # contacts: sorted pairs i < j, each with h > 0
    c = paper.contacts()
    assert c.shape[1] == 2 and np.all(c[:, 0] < c[:, 1])
    assert np.array_equal(c, np.unique(c, axis=0))
    assert paper.coordination == pytest.approx(2 * len(c) / 500)


def test_benchmark_random50(random50: Packing) -> None:
    assert random50.n == 50 and np.all(random50.radii == 40e-6)
    assert random50.area_fraction == pytest.approx(50 * 40.0**2 / 320.0**2, rel=1e-12)
    assert random50.largest_cluster_fraction >= 0.8
    assert 0.5 * H0 <= random50.min_overlap_over_Rp <= random50.max_overlap_over_Rp <= 1.5 * H0
    assert np.all(np.hypot(*random50.positions.T) <= random50.circle_radius)


def test_determinism_from_seed(random50: Packing) -> None:
    again = make_preset("random50", seed=0)
    assert np.array_equal(again.positions, random50.positions)
    assert np.array_equal(again.radii, random50.radii)
    other = make_preset("random50", seed=1)
    assert not np.allclose(other.positions, random50.positions)


def test_h0_option_sets_the_neck() -> None:
    p = random_packing(n=80, radius=40e-6, area_fraction=0.8, seed=2, h0_over_R=5e-3)
    assert p.h0_over_R == 5e-3
    assert 0.5 * 5e-3 <= p.min_overlap_over_Rp <= p.max_overlap_over_Rp <= 1.5 * 5e-3


def test_single_disc() -> None:
    p = random_packing(n=1, radius=1e-4, circle_diameter=1e-3)
    assert p.n == 1 and len(p.contacts()) == 0 and p.coordination == 0.0
    assert math.isnan(p.max_overlap_over_Rp)


# --- the triangular lattice ------------------------------------------------------------------
@pytest.mark.parametrize("n", [50, 61, 7, 1])
def test_triangular_lattice_exact(n: int) -> None:
    p = regular_packing(n=n, radius=40e-6, circle_diameter=640e-6 if n <= 50 else 1e-3)
    spacing = 2 * 40e-6 - H0 * 40e-6
    assert p.method == "regular" and p.n == n and np.all(p.radii == 40e-6)
    assert np.allclose(p.positions.mean(axis=0), 0.0, atol=1e-18)
    x, pairs = _pair_overlaps(p)
    contacts = pairs[x > 0]
    # contacts are exactly the nearest neighbours at distance 2R - h0, overlap exactly h0
    assert np.allclose(x[x > 0], H0, rtol=1e-8, atol=0)
    assert np.array_equal(contacts, p.contacts())
    if n > 1:
        d = np.linalg.norm(p.positions[pairs[:, 0]] - p.positions[pairs[:, 1]], axis=1)
        assert d.min() == pytest.approx(spacing, rel=1e-12)
        # the next shell is sqrt(3) spacings away: nothing in between
        assert np.all((np.abs(d - spacing) < 1e-9 * spacing) | (d > 1.7 * spacing))
    # interior discs (all six lattice neighbours present) have exactly 6 contacts
    counts = p.contact_counts()
    if n > 1:
        lattice = p.positions / spacing
        for k in range(n):
            neighbours = np.sum(np.abs(np.linalg.norm(lattice - lattice[k], axis=1) - 1) < 1e-9)
            assert counts[k] == neighbours
        assert counts.max() == (6 if n >= 7 else 0)
    if n == 7:
        assert sorted(counts) == [3] * 6 + [6] and len(p.contacts()) == 12
    if n == 61:  # a perfect hexagon of side 4: 37 interior discs, 3 n (n-1)... edges = 156
        assert np.sum(counts == 6) == 37 and len(p.contacts()) == 156


def test_regular50_preset_and_tie_breaking() -> None:
    a = make_preset("regular50")
    b = regular_packing()
    assert np.array_equal(a.positions, b.positions)
    assert a.seed is None and a.circle_diameter == 640e-6
    assert a.area_fraction == pytest.approx(50 * 40.0**2 / 320.0**2, rel=1e-12)
    # interior: the 19 sites within two spacings, 7 of the 12 at sqrt(7) (their outer
    # neighbour at sqrt(13) is one of the 7 tie-broken sites)
    assert np.sum(a.contact_counts() == 6) == 26
    # the partly filled shell is spread around: the patch stays nearly centred
    assert a.layer_radius < 1.035 * a.circle_radius  # sqrt(13) (2R - h0) + R = 1.026 D/2
    assert np.all(np.hypot(*a.positions.T) <= a.circle_radius)


# --- polydispersity --------------------------------------------------------------------------
@pytest.mark.parametrize("distribution", ["lognormal", "uniform"])
def test_radius_distribution_statistics(distribution: str) -> None:
    rng = np.random.default_rng(0)
    r = sample_radii(20000, 1e-4, 0.2, distribution, rng)
    assert r.mean() == pytest.approx(1e-4, rel=1e-12)
    assert r.std() / r.mean() == pytest.approx(0.2, rel=0.03)
    assert r.min() > 0
    if distribution == "uniform":
        assert r.min() >= 1e-4 * (1 - math.sqrt(3) * 0.2) * 0.99  # up to the mean rescaling
        assert r.max() <= 1e-4 * (1 + math.sqrt(3) * 0.2) * 1.01
    else:
        log = np.log(r)
        skew = np.mean((log - log.mean()) ** 3) / log.std() ** 3
        assert abs(skew) < 0.1  # ln R is normal
    assert np.array_equal(r, sample_radii(20000, 1e-4, 0.2, distribution, np.random.default_rng(0)))


def test_polydisperse_packing(poly: Packing) -> None:
    assert poly.radii.mean() == pytest.approx(50e-6, rel=1e-12)
    assert poly.radii.std() / poly.radii.mean() == pytest.approx(0.2, abs=0.04)
    assert poly.area_fraction == pytest.approx(0.8, rel=1e-12)
    x, _ = _pair_overlaps(poly)
    assert 0.5 * H0 <= x[x > 0].min() and x[x > 0].max() <= 1.5 * H0
    assert poly.largest_cluster_fraction >= 0.9
    assert poly.params["distribution"] == "lognormal" and poly.params["polydispersity"] == 0.2


# --- files -----------------------------------------------------------------------------------
def test_data_file_round_trip(tmp_path: Path, random50: Packing, poly: Packing) -> None:
    for p in (random50, poly, regular_packing()):
        path = write_data(p, tmp_path / f"{p.method}.data")
        back = read_data(path)
        assert np.array_equal(back.positions, p.positions)
        assert np.array_equal(back.radii, p.radii)
        assert back.circle_diameter == p.circle_diameter
        assert (back.seed, back.method, back.h0_over_R) == (p.seed, p.method, p.h0_over_R)
        assert back.params["density"] == pk.COPPER_DENSITY
        assert np.array_equal(back.contacts(), p.contacts())


def test_data_file_layout(tmp_path: Path, random50: Packing) -> None:
    path = write_data(random50, tmp_path / "r.data", density=8000.0, box_margin=3.0)
    lines = path.read_text().splitlines()
    assert lines[0].startswith("LAMMPS data file") and '"seed": 0' in lines[0]
    assert "50 atoms" in lines and "1 atom types" in lines
    half = 3.0 * random50.circle_radius
    box = {ln.split()[-1]: [float(v) for v in ln.split()[:2]] for ln in lines if ln.endswith("hi")}
    assert box["xhi"] == [-half, half] and box["yhi"] == [-half, half]
    assert box["zhi"][1] >= 2 * random50.radii.max() and box["zhi"][0] == -box["zhi"][1]
    start = lines.index("Atoms # sphere") + 2
    rows = [ln.split() for ln in lines[start : start + 50]]
    assert [int(r[0]) for r in rows] == list(range(1, 51))
    assert all(r[1] == "1" and float(r[3]) == 8000.0 and float(r[6]) == 0.0 for r in rows)
    assert float(rows[0][2]) == 2 * random50.radii[0]


def test_lammps_reads_the_data_file(tmp_path: Path, random50: Packing) -> None:
    pytest.importorskip("mpi4py.MPI")  # loads libmpi for the lammps wheel
    lammps = pytest.importorskip("lammps")
    path = write_data(random50, tmp_path / "r.data")
    lmp = lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    try:
        for cmd in (
            "units si",
            "dimension 2",
            "atom_style sphere",
            "boundary f f p",
            f"read_data {path}",
        ):
            lmp.command(cmd)
        assert lmp.get_natoms() == 50
        x = np.array(lmp.numpy.extract_atom("x"))[:, :2]
        ids = np.array(lmp.numpy.extract_atom("id"))
        radius = np.array(lmp.numpy.extract_atom("radius"))
        order = np.argsort(ids)
        assert np.array_equal(x[order], random50.positions)
        assert np.array_equal(radius[order], random50.radii)
        mass = np.array(lmp.numpy.extract_atom("rmass"))[order]
        assert mass == pytest.approx(pk.COPPER_DENSITY * 4 / 3 * math.pi * random50.radii**3)
    finally:
        lmp.close()


def test_metadata(tmp_path: Path, paper: Packing) -> None:
    meta = json.loads(write_metadata(paper, tmp_path / "m.json").read_text())
    assert meta["seed"] == 0 and meta["N"] == 500 and meta["method"] == "random"
    assert meta["circle_diameter"] == 6.35e-3
    assert meta["area_fraction"] == pytest.approx(0.8)
    assert meta["contacts"] == len(paper.contacts())
    assert meta["mean_coordination"] == pytest.approx(paper.coordination)
    assert meta["largest_cluster_fraction"] == paper.largest_cluster_fraction
    assert meta["overlap_over_Rp"]["max"] == paper.max_overlap_over_Rp
    assert meta["radii"]["mean"] == pytest.approx(127e-6)
    assert sum(meta["coordination_histogram"]) == 500


def test_summary_lines(paper: Packing) -> None:
    lines = summary_lines(paper)
    assert all(isinstance(ln, str) and "\n" not in ln for ln in lines)
    text = " ".join(lines)
    for word in (
        "500 discs",
        "area fraction 0.8000",
        "mean coordination",
        "largest cluster",
        "h/R_p",
        "6-coordinated",
    ):
        assert word in text


# --- presets and the command line ------------------------------------------------------------
def test_presets_and_options(random50: Packing) -> None:
    assert set(PRESETS) == {"paper500", "random50", "regular50"}
    p = pack_from_options(
        "random50",
        n=None,
        radius=None,
        diameter=None,
        area_fraction=None,
        seed=None,
        h0=None,
        polydispersity=None,
    )
    assert np.array_equal(p.positions, random50.positions)
    q = pack_from_options("random50", area_fraction=0.7, seed=4, n=30)
    assert q.n == 30 and q.seed == 4 and q.area_fraction == pytest.approx(0.7)
    r = pack_from_options("regular50", diameter=1e-3, h0=2e-3)
    assert r.circle_diameter == 1e-3 and r.min_overlap_over_Rp == pytest.approx(2e-3)


# --- impossible requests ---------------------------------------------------------------------
@pytest.mark.parametrize(
    "call, words",
    [
        (lambda: random_packing(n=100, area_fraction=0.9), "above 0.84"),
        (lambda: random_packing(n=500, circle_diameter=5.5e-3), "above 0.84"),
        (lambda: random_packing(n=0), "positive integer"),
        (lambda: random_packing(n=-3), "positive integer"),
        (lambda: random_packing(n=2.5), "positive integer"),
        (lambda: random_packing(radius=0.0), "positive"),
        (lambda: random_packing(radius=-1e-6), "positive"),
        (lambda: random_packing(radius=float("nan")), "positive"),
        (lambda: random_packing(n=10, circle_diameter=-1.0), "positive"),
        (lambda: random_packing(n=1, radius=1e-4, circle_diameter=1e-4), "too small for one disc"),
        (lambda: random_packing(area_fraction=0.0), "positive"),
        (lambda: random_packing(circle_diameter=1e-2, area_fraction=0.5), "not both"),
        (lambda: random_packing(polydispersity=-0.1), "polydispersity"),
        (lambda: random_packing(polydispersity=0.8), "polydispersity"),
        (lambda: random_packing(polydispersity=0.1, distribution="gauss"), "distribution"),
        (lambda: random_packing(h0_over_R=0.0), "h0"),
        (lambda: random_packing(h0_over_R=0.5), "h0"),
        (lambda: random_packing(seed=-1), "seed"),
        (lambda: regular_packing(n=50, circle_diameter=400e-6), "above 0.90"),
        (lambda: regular_packing(n=8, circle_diameter=240e-6), "too small"),
        (lambda: regular_packing(radius=0), "positive"),
        (lambda: make_preset("paper600"), "unknown packing preset"),
        (lambda: make_preset("regular50", polydispersity=0.1), "equal discs"),
        (lambda: make_preset("random50", colour="red"), "unknown option"),
        (lambda: pack_from_options("random50", nn=3), "unknown packing option"),
        (lambda: pack_from_options("random50", diameter=1e-3, area_fraction=0.5), "not both"),
    ],
)
def test_impossible_requests_are_refused(call, words: str) -> None:
    with pytest.raises(UserError) as err:
        call()
    message = str(err.value)
    assert words in message and "\n" not in message and len(message) < 200


def test_read_data_errors(tmp_path: Path) -> None:
    with pytest.raises(UserError, match="cannot read"):
        read_data(tmp_path / "missing.data")
    bad = tmp_path / "bad.data"
    bad.write_text("title\n\n3 atoms\n")
    with pytest.raises(UserError, match="Atoms section"):
        read_data(bad)


def test_bench_packing_fast(tmp_path: Path) -> None:
    import runpy

    bench = runpy.run_path(
        str(Path(__file__).resolve().parents[1] / "workflows" / "bench_packing.py")
    )
    out = tmp_path / "bench.json"
    assert bench["main"](["--fast", "--output", str(out)]) == 0
    data = json.loads(out.read_text())
    assert [c["n"] for c in data["cases"]] == [50, 200, 500]
    assert all(c["wall_seconds"] > 0 and c["cpu_seconds"] > 0 for c in data["cases"])
    assert all(0.5 <= c["overlap_over_h0"]["min"] for c in data["cases"])
    assert all(c["crystalline_fraction"] <= 0.2 for c in data["cases"])
    # the fitted exponent is the least-squares slope: check it on the data it was fitted to
    x = np.log([c["n"] * math.log(c["n"]) for c in data["cases"]])
    y = np.log([c["cpu_seconds"] for c in data["cases"]])
    assert data["fit"]["p_cpu"] == pytest.approx(np.polyfit(x, y, 1)[0], rel=1e-9)
