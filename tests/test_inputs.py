"""inputs/: in.sinter run by lmp (files, columns, row alignment), the per-case scripts, OVITO."""

from __future__ import annotations

import re

import numpy as np
import pytest
from runtools import IN_SINTER, REPO, frames, lmp, lmp_in_sinter, thermo, write_preset

COLUMNS_ATOMS = [
    "id",
    "type",
    "x",
    "y",
    "z",
    "vx",
    "vy",
    "vz",
    "radius",
    "fx",
    "fy",
    "fz",
    "omegaz",
    "tqz",
]
COLUMNS_CONTACTS = ["id1", "id2", "r", "N_s", "T_s", "a", "h", "hdot"]


@pytest.fixture(scope="module")
def lmp_run(tmp_path_factory):
    """in.sinter on the random 50-disc benchmark: 600 steps, a frame every 200."""
    d = tmp_path_factory.mktemp("lmp")
    data = write_preset("random50", d / "random50.data")
    out = d / "out"
    lmp_in_sinter(
        {
            "data": data,
            "tend": "600",
            "mass": "6e7",
            "dump_every": "200",
            "restart_every": "300",
            "out": out,
        },
        "-log",
        "none",
        "-screen",
        "none",
        "-nocite",
        cwd=d,
    )
    return out


def test_every_variable_is_documented():
    text = IN_SINTER.read_text()
    header = text.split("# ---- defaults")[0]
    names = re.findall(r"^variable\s+(\w+)\s+index", text, flags=re.M)
    assert {
        "data",
        "dt",
        "tend",
        "mass",
        "dump_every",
        "out",
        "integrator",
        "eta",
        "temperature",
        "restart_every",
    } <= set(names)
    for name in names:
        assert re.search(rf"^#\s+.*\b{name}\b", header, flags=re.M), f"{name} undocumented"


def test_package_ships_the_same_script():
    from sinternet.simulation import script_path

    assert script_path().read_text() == IN_SINTER.read_text()


def test_output_files(lmp_run):
    names = {p.name for p in lmp_run.iterdir()}
    assert {
        "atoms.dump",
        "contacts.dump",
        "thermo.dat",
        "log.lammps",
        "restart.300",
        "restart.600",
    } <= names
    t = thermo(lmp_run)
    assert t.shape[1] == 9  # step time dt KE contacts pressure Rg vmax fmax
    assert list(t[:, 0]) == [0, 200, 400, 600] and np.allclose(t[:, 1], t[:, 0])
    assert (t[:, 4] > 0).all()


def test_atoms_dump_columns_and_mdanalysis(lmp_run):
    fr = frames(lmp_run / "atoms.dump")
    assert [f[0] for f in fr] == [0, 200, 400, 600]
    assert fr[0][2] == COLUMNS_ATOMS
    text = (lmp_run / "atoms.dump").read_text()
    assert "ITEM: TIME\n" not in text  # MDAnalysis cannot parse it in per-atom dumps
    import MDAnalysis as mda

    u = mda.Universe(str(lmp_run / "atoms.dump"), format="LAMMPSDUMP")
    assert u.atoms.n_atoms == 50 and len(u.trajectory) == 4


def test_contacts_dump_columns_and_row_alignment(lmp_run):
    text = (lmp_run / "contacts.dump").read_text()
    assert text.startswith("ITEM: TIME\n")
    atoms = frames(lmp_run / "atoms.dump")
    contacts = frames(lmp_run / "contacts.dump")
    assert [f[0] for f in contacts] == [f[0] for f in atoms]
    for (_step, a, _acols), (_, c, ccols) in zip(atoms, contacts):
        assert ccols == COLUMNS_CONTACTS
        pos = {int(row[0]): row[[2, 3]] for row in a}
        rad = {int(row[0]): row[8] for row in a}
        i, j = c[:, 0].astype(int), c[:, 1].astype(int)
        r = np.array([np.linalg.norm(pos[p] - pos[q]) for p, q in zip(i, j)])
        # ids and forces from the same rows: r and h agree with the particle positions
        assert np.allclose(c[:, 2], r, rtol=1e-8, atol=0)
        h = np.array([rad[p] + rad[q] for p, q in zip(i, j)]) - c[:, 2]
        assert np.allclose(c[:, 6], h, rtol=1e-4, atol=1e-12)
        assert (c[:, 6] > 0).all()
        # a = sqrt(2 h R_p) with equal discs, and N_s at rest is the sintering pull
        assert np.allclose(c[:, 5], np.sqrt(2 * c[:, 6] * 40e-6), rtol=1e-6)
    assert (contacts[0][1][:, 3] < 0).all()  # at t = 0 (no motion) all contacts pull


def test_missing_data_is_a_clear_error(tmp_path):
    proc = lmp_in_sinter(
        {"out": tmp_path / "o"}, "-log", "none", "-nocite", cwd=tmp_path, check=False
    )
    assert proc.returncode != 0
    assert "give -var data FILE" in proc.stdout + proc.stderr


def test_bad_integrator_is_a_clear_error(tmp_path):
    data = write_preset("regular50", tmp_path / "r.data")
    proc = lmp_in_sinter(
        {"data": data, "integrator": "leapfrog", "out": tmp_path / "o"},
        "-log",
        "none",
        "-nocite",
        cwd=tmp_path,
        check=False,
    )
    assert proc.returncode != 0
    assert "integrator must be explicit or overdamped" in proc.stdout + proc.stderr


@pytest.mark.parametrize("case,preset", [("random50", "random50"), ("regular50", "regular50")])
def test_case_scripts_run(tmp_path, case, preset):
    data = write_preset(preset, tmp_path / f"{case}.data")
    out = tmp_path / "out"
    lmp(
        "-in",
        REPO / "inputs" / f"in.{case}",
        "-var",
        "sinter",
        IN_SINTER,
        "-var",
        "data",
        data,
        "-var",
        "out",
        out,
        "-var",
        "tend",
        "100",
        "-log",
        "none",
        "-screen",
        "none",
        "-nocite",
        cwd=tmp_path,
    )
    assert len(frames(out / "atoms.dump")) == 11


def test_case_scripts_document_the_packing():
    for case, preset in [
        ("paper500", "sinternet pack --output"),
        ("random50", "--preset random50"),
        ("regular50", "--preset regular50"),
    ]:
        text = (REPO / "inputs" / f"in.{case}").read_text()
        assert "include ${sinter}" in text and preset in text
    slurm = (REPO / "inputs" / "slurm_sinter.sh").read_text()
    assert "in.sinter" in slurm or "script_path" in slurm
    assert "srun lmp -in" in slurm


def test_ovito_recipe(lmp_run):
    """The OVITO recipe (sinternet.viewers): particles with radius/velocity/force, contact bonds
    carrying N_s.  Skipped where the ovito module is not installed (it is not a dependency)."""
    pytest.importorskip("ovito")
    from sinternet.viewers import ovito_pipeline

    pipeline = ovito_pipeline(lmp_run)
    assert pipeline.source.num_frames == 4
    data = pipeline.compute(3)
    assert data.particles.count == 50
    for prop in ("Radius", "Velocity", "Force", "Position"):
        assert prop in data.particles
    bonds = data.particles.bonds
    last = frames(lmp_run / "contacts.dump")[-1][1]
    assert bonds.count == len(last)
    assert np.allclose(np.sort(bonds["N_s"]), np.sort(last[:, 3]))


@pytest.mark.parametrize(
    "integrator,events,radii",
    [("overdamped", "implicit", 1.0), ("overdamped", "step", 0.25), ("explicit", "implicit", 0.25)],
)
def test_default_skin(tmp_path, integrator, events, radii):
    """skin 0: one radius of atom 1 for the overdamped integrator with od_events implicit (the
    fix's skin rule then does not limit the steps of wide layers), a quarter radius otherwise;
    an explicit skin is kept."""
    data = write_preset("random50", tmp_path / "r.data")
    radius = 40e-6  # the random50 preset's discs
    for given, expected in (("0", radii * radius), ("3e-6", 3e-6)):
        proc = lmp_in_sinter(
            {
                "data": data,
                "integrator": integrator,
                "od_events": events,
                "skin": given,
                "run": "no",
                "out": tmp_path / "o",
            },
            "-log",
            "none",
            "-nocite",
            cwd=tmp_path,
        )
        skin = re.findall(r"^in.sinter: neighbor skin (\S+) m$", proc.stdout, flags=re.M)
        assert float(skin[-1]) == pytest.approx(expected, rel=1e-12), (given, skin)
