"""sinternet: DEM of solid-state sintering with LAMMPS, read as contact and force networks."""

from __future__ import annotations

from importlib import metadata as _metadata
from pathlib import Path as _Path

try:
    __version__ = _metadata.version("sinternet")
except _metadata.PackageNotFoundError:  # running from a source tree
    __version__ = "0.0.0+unknown"

PLUGIN_NAME = "sinternetplugin.so"


def plugin_dir() -> str:
    """Directory that holds the compiled plugin (the ``lammps.plugins`` entry point).

    LAMMPS's ``lmp`` launcher from the ``lammps`` wheel calls every entry point of the group
    ``lammps.plugins`` and adds the returned directories to ``LAMMPS_PLUGIN_PATH``; LAMMPS then
    loads each file ending in ``plugin.so`` found there.
    """
    return str(_Path(__file__).resolve().parent / "lib")


def plugin_path() -> str:
    """Absolute path of the compiled plugin, for ``plugin load <path>``."""
    path = _Path(plugin_dir()) / PLUGIN_NAME
    if not path.exists():
        raise FileNotFoundError(
            f"the sinternet LAMMPS plugin is not built: {path} is missing; run 'pip install .'"
        )
    return str(path)


def load_plugin(lmp) -> None:
    """Load the plugin into a ``lammps.lammps`` instance (no-op if it is already loaded)."""
    if lmp.has_style("pair", "sinter/coble"):
        return
    lmp.command(f"plugin load {plugin_path()}")
