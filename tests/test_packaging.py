"""Versions are pinned in one place, pyproject.toml, and everything else reads them from there."""

import re
from pathlib import Path

from sinternet.config import tomllib

ROOT = Path(__file__).resolve().parents[1]


def _pins(requirements):
    out = {}
    for req in requirements:
        m = re.match(r"\s*([A-Za-z0-9_.\-]+)(\[[^\]]*\])?\s*==\s*([^;\s]+)", req)
        assert m, f"not pinned with ==: {req!r}"
        out[m.group(1).lower()] = m.group(3)
    return out


def test_every_dependency_is_pinned_and_the_lammps_pin_is_one():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    build = _pins(meta["build-system"]["requires"])
    run = _pins(meta["project"]["dependencies"])
    test = _pins(meta["project"]["optional-dependencies"]["test"])
    assert build["lammps"] == run["lammps"], (
        "the plugin must be built against the lammps it runs with"
    )
    assert {
        "mpi4py",
        "numpy",
        "scipy",
        "networkx",
        "h5py",
        "mdanalysis",
        "matplotlib",
        "tqdm",
    } <= set(run)
    assert "pytest" in test


def test_no_other_file_pins_a_version():
    for name in ("Makefile", "CMakeLists.txt", ".ci/run"):
        text = (ROOT / name).read_text()
        assert not re.search(r"[A-Za-z\]]==\d", text), (
            f"{name} pins a version: read it from pyproject.toml"
        )
