"""The files of a run directory of ``sinternet run``: their names, restart files, resuming.

A run directory holds ``input.toml`` (the config as given), ``config.toml`` (resolved: every
value, the mass used), ``packing.data`` (+ ``packing.json``), ``log.lammps``, ``thermo.dat``,
``atoms.dump``, ``contacts.dump``, ``restart.<step>``, ``progress.json`` and ``summary.json``.
"""

from __future__ import annotations

import json
import os
import re
import shutil
from pathlib import Path
from typing import Any

from sinternet.config import Config
from sinternet.errors import UserError
from sinternet.simulation import DATA_NAME

#: Names of the files of a run directory.
INPUT_NAME = "input.toml"
CONFIG_NAME = "config.toml"
METADATA_NAME = "packing.json"
SUMMARY_NAME = "summary.json"
PROGRESS_NAME = "progress.json"
RUN_FILES = ("atoms.dump", "contacts.dump", "thermo.dat", "log.lammps", SUMMARY_NAME, PROGRESS_NAME)
RESTART_RE = re.compile(r"^restart\.(\d+)$")


def restart_files(run_dir: Path) -> list[tuple[int, Path]]:
    """Restart files ``restart.<step>`` of a run directory, oldest first."""
    out = []
    for p in Path(run_dir).iterdir():
        m = RESTART_RE.match(p.name)
        if m and p.is_file() and p.stat().st_size > 0:
            out.append((int(m.group(1)), p))
    return sorted(out)


def truncate_thermo(path: Path, step: int | None = None) -> None:
    """Drop the lines of ``thermo.dat`` at steps >= ``step`` and repeated title lines.

    (A resumed ``fix ave/time ... append`` writes its two title lines again.)
    """
    if not path.exists():
        return
    keep = []
    seen_data = False
    for line in path.read_text().splitlines(keepends=True):
        if not line.strip():
            continue
        if line.startswith("#"):
            if not seen_data:
                keep.append(line)
            continue
        seen_data = True
        if step is None or int(float(line.split()[0])) < step:
            keep.append(line)
    path.write_text("".join(keep))


def write_json_atomic(path: Path, data: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=False) + "\n")
    os.replace(tmp, path)


def prepare_directory(
    cfg: Config, out: Path, force: bool, quiet: bool, input_text: str | None
) -> dict[str, Any]:
    """Rank 0: make the run directory, write the data file and the input config copy."""
    from . import packing as packing_mod

    out.mkdir(parents=True, exist_ok=True)
    existing = [n for n in RUN_FILES if (out / n).exists()] + [
        p.name for _, p in restart_files(out)
    ]
    if existing:
        if not force:
            raise UserError(
                f"{out} already holds a run ({', '.join(sorted(existing)[:3])}...); continue it "
                f"with 'sinternet run --resume {out}' or start over with --force"
            )
        for name in existing:
            (out / name).unlink()
    if input_text is not None:
        target = out / INPUT_NAME
        if not (cfg.source is not None and target.resolve() == cfg.source.resolve()):
            target.write_text(input_text)
    data_target = out / DATA_NAME
    lines: list[str] = []
    src = cfg.data_path()
    if src is not None:
        if src.resolve() != data_target.resolve():
            shutil.copyfile(src, data_target)
            meta = src.with_suffix(".json")
            if meta.is_file():
                shutil.copyfile(meta, out / METADATA_NAME)
        lines.append(f"data file {src}")
    else:
        p = cfg.packing
        packing = packing_mod.make_preset(p.preset, seed=p.seed, **p.overrides())
        packing_mod.write_data(packing, data_target)
        packing_mod.write_metadata(packing, out / METADATA_NAME)
        lines.append(f"packing {p.preset} (seed {p.seed}):")
        lines += ["  " + s for s in packing_mod.summary_lines(packing)]
    return {"lines": lines}
