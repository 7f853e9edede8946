"""Bad input to pair style sinter/coble: a clear LAMMPS error and a non-zero exit, never a crash."""

from __future__ import annotations

import pytest
from pairtools import run_lmp

from sinternet.physics import COPPER

GOOD_COEFF = f"pair_coeff * * {COPPER.pair_coeff_args()}"


def script(
    units="si",
    atom_style="sphere",
    comm="comm_modify vel yes",
    style="pair_style sinter/coble",
    coeff=GOOD_COEFF,
    ntypes=1,
    run="run 1",
):
    if atom_style == "sphere":
        particles = "set type 1 diameter 2.54e-4\nset type 1 mass 1.0"
    else:
        particles = "mass * 1.0"
    return f"""units {units}
dimension 2
atom_style {atom_style}
{comm}
boundary f f p
region box block -1e-3 1e-3 -1e-3 1e-3 -1e-4 1e-4
create_box {ntypes} box
create_atoms 1 single -1.26e-4 0 0 units box
create_atoms 1 single 1.26e-4 0 0 units box
{particles}
{style}
{coeff}
fix 1 all nve
{run}
"""


CASES = {
    "atom style without radius": (script(atom_style="atomic"), "atom_style sphere"),
    "ghost velocities off": (script(comm="comm_modify vel no"), "comm_modify vel yes"),
    "units not si": (script(units="metal"), "units si"),
    "missing keyword": (
        script(coeff=GOOD_COEFF.replace(" eta 0.001", "")),
        "missing keyword 'eta'",
    ),
    "unknown keyword": (script(coeff=GOOD_COEFF + " viscosity 2"), "unknown keyword 'viscosity'"),
    "non-numeric value": (
        script(coeff=GOOD_COEFF.replace("gamma 1.72", "gamma hot")),
        "Expected floating point parameter instead of 'hot'",
    ),
    "keyword without value": (
        script(coeff="pair_coeff * * temperature"),
        "keyword 'temperature' needs a value",
    ),
    "keyword twice": (script(coeff=GOOD_COEFF + " eta 0"), "keyword 'eta' given twice"),
    "temperature zero": (
        script(coeff=GOOD_COEFF.replace("temperature 1300.0", "temperature 0")),
        "temperature must be > 0 K",
    ),
    "negative temperature": (
        script(coeff=GOOD_COEFF.replace("temperature 1300.0", "temperature -5")),
        "temperature must be > 0 K",
    ),
    "dDb0 zero": (script(coeff=GOOD_COEFF.replace("dDb0 5.12e-15", "dDb0 0")), "dDb0 must be > 0"),
    "omega negative": (
        script(coeff=GOOD_COEFF.replace("omega 1.18e-29", "omega -1e-29")),
        "omega must be > 0",
    ),
    "gamma zero": (script(coeff=GOOD_COEFF.replace("gamma 1.72", "gamma 0")), "gamma must be > 0"),
    "Qb negative": (script(coeff=GOOD_COEFF.replace("Qb 105000.0", "Qb -1")), "Qb must be >= 0"),
    "eta negative": (script(coeff=GOOD_COEFF.replace("eta 0.001", "eta -0.1")), "eta must be >= 0"),
    "type out of range": (script(coeff=GOOD_COEFF.replace("* *", "1 3")), "out of bounds"),
    "coefficients not set": (script(coeff=""), "All pair coeffs are not set"),
    "unlike types not mixed": (
        script(
            coeff=GOOD_COEFF.replace("* *", "1 1") + "\n" + GOOD_COEFF.replace("* *", "2 2"),
            ntypes=2,
        ),
        "coefficients for atom types 1 2 are not set",
    ),
    "unknown pair_style setting": (
        script(style="pair_style sinter/coble 0.5"),
        "unknown keyword '0.5'",
    ),
    "amin out of range": (
        script(style="pair_style sinter/coble amin 2"),
        "amin is the minimum neck radius",
    ),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_is_a_clear_error(tmp_path, case):
    text, message = CASES[case]
    proc = run_lmp(text, tmp_path, check=False)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0, out[-2000:]
    assert "ERROR" in out
    assert message in out, out[-2000:]
    # an orderly LAMMPS error, not a crash
    assert "Segmentation" not in out and proc.returncode > 0


def test_good_input_runs(tmp_path):
    """The template itself is valid, so each failure above is due to its one change."""
    proc = run_lmp(script(), tmp_path, check=False)
    assert proc.returncode == 0, proc.stdout[-2000:]
