"""The plugin is found the three ways users load it: entry point, ``plugin load``, Python."""

from __future__ import annotations

import importlib.metadata as md
import subprocess
from pathlib import Path

import lammps as lammps_pkg

import sinternet
from sinternet.lammps_env import executable, new_lammps, subprocess_env

SCRIPT = """units si
dimension 2
atom_style sphere
comm_modify vel yes
region box block -1 1 -1 1 -0.1 0.1
create_box 1 box
{load}
pair_style sinter/coble
plugin list
"""


def test_entry_point_names_the_plugin_directory():
    eps = md.entry_points(group="lammps.plugins")
    ours = [ep for ep in eps if ep.value.startswith("sinternet")]
    assert len(ours) == 1
    directory = Path(ours[0].load()())
    files = [p.name for p in directory.iterdir()]
    assert "sinternetplugin.so" in files and all(
        not f.endswith("plugin.so") or f == "sinternetplugin.so" for f in files
    )
    assert Path(sinternet.plugin_path()).parent == directory


def test_lmp_command_autoloads_the_plugin(tmp_path):
    (tmp_path / "in.x").write_text(SCRIPT.format(load=""))
    proc = subprocess.run(
        [executable("lmp"), "-in", "in.x", "-log", "none"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env=subprocess_env(),
    )
    assert proc.returncode == 0, proc.stdout
    assert "pair style plugin sinter/coble" in proc.stdout


def test_plugin_load_with_the_bare_binary(tmp_path):
    """The raw LAMMPS binary (no launcher, no LAMMPS_PLUGIN_PATH) with ``plugin load <path>``."""
    binary = Path(lammps_pkg.__file__).parent / "lmp"
    env = subprocess_env()
    env.pop("LAMMPS_PLUGIN_PATH", None)
    mpich_lib = next(p for p in md.files("mpich") if p.name == "libmpi.so.12").locate().parent
    env["LD_LIBRARY_PATH"] = f"{Path(mpich_lib).resolve()}:{env.get('LD_LIBRARY_PATH', '')}"
    (tmp_path / "in.y").write_text(SCRIPT.format(load=""))
    bare = subprocess.run(
        [str(binary), "-in", "in.y", "-log", "none"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env=env,
    )
    assert bare.returncode != 0  # without loading it, LAMMPS does not know the style
    (tmp_path / "in.z").write_text(SCRIPT.format(load=f"plugin load {sinternet.plugin_path()}"))
    loaded = subprocess.run(
        [str(binary), "-in", "in.z", "-log", "none"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env=env,
    )
    assert loaded.returncode == 0, loaded.stdout + loaded.stderr
    assert "pair style plugin sinter/coble" in loaded.stdout


def test_python_instance_has_the_style():
    lmp = new_lammps()
    assert lmp.has_style("pair", "sinter/coble")
    sinternet.load_plugin(lmp)  # loading twice is harmless
    lmp.close()
