"""Helpers shared by the pair-style tests: scripts, running ``lmp``, reading dumps.

Independent of the C++: the expected values in the tests come from ``sinternet.physics`` and
from formulas written out in the tests themselves.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np

from sinternet.lammps_env import executable, mpiexec_command, subprocess_env
from sinternet.physics import COPPER, Material

HEADER_2D = """units si
dimension 2
atom_style sphere
comm_modify vel yes
boundary f f p
"""


def pair_lines(m: Material = COPPER, style: str = "pair_style sinter/coble") -> str:
    return f"{style}\npair_coeff * * {m.pair_coeff_args()}\n"


def atoms_commands(
    x: np.ndarray,
    radii: np.ndarray,
    v: np.ndarray | None = None,
    w: np.ndarray | None = None,
    mass: float = 1.0,
    z: np.ndarray | None = None,
) -> str:
    """``create_atoms single`` + ``set atom`` lines for particles (ids 1..N)."""
    lines = []
    n = len(radii)
    for k in range(n):
        zk = 0.0 if z is None else z[k]
        lines.append(
            f"create_atoms 1 single {float(x[k, 0])!r} {float(x[k, 1])!r} {float(zk)!r} units box"
        )
    for k in range(n):
        lines.append(f"set atom {k + 1} diameter {float(2 * radii[k])!r}")
        lines.append(f"set atom {k + 1} mass {mass!r}")
        if v is not None:
            vz = v[k, 2] if v.shape[1] > 2 else 0.0
            lines.append(
                f"set atom {k + 1} vx {float(v[k, 0])!r} vy {float(v[k, 1])!r} vz {float(vz)!r}"
            )
        if w is not None:
            lines.append(
                f"set atom {k + 1} omega {float(w[k, 0])!r} {float(w[k, 1])!r} {float(w[k, 2])!r}"
            )
    return "\n".join(lines) + "\n"


def box_command(half: float, zhalf: float | None = None, dim: int = 2) -> str:
    zh = half if zhalf is None else zhalf
    if dim == 2:
        zh = min(zh, half)
    return (
        f"region box block {-half!r} {half!r} {-half!r} {half!r} {-zh!r} {zh!r}\ncreate_box 1 box\n"
    )


def hex_patch(n: int, radius: float, h0: float, jitter: float, seed: int) -> np.ndarray:
    """Centres of the ``n`` sites of a triangular lattice (spacing 2R - h0) nearest the origin,
    each moved by up to ``jitter`` (m) at random: a contact-rich, slightly irregular patch."""
    rng = np.random.default_rng(seed)
    d = 2 * radius - h0
    m = int(np.ceil(np.sqrt(n))) + 3
    pts = [
        (d * (i + 0.5 * (j % 2)), d * j * np.sqrt(3) / 2)
        for i in range(-m, m + 1)
        for j in range(-m, m + 1)
    ]
    pts = np.array(pts)
    pts = pts[np.lexsort((pts[:, 0], pts[:, 1], np.hypot(pts[:, 0], pts[:, 1]).round(12)))][:n]
    return pts + rng.uniform(-jitter, jitter, size=pts.shape)


def run_lmp(
    script: str, cwd: Path, np_ranks: int = 1, name: str = "in.test", check: bool = True
) -> subprocess.CompletedProcess:
    """Write ``script`` into ``cwd`` and run it with the venv's ``lmp`` (under mpiexec if > 1)."""
    path = Path(cwd) / name
    path.write_text(script)
    cmd = [executable("lmp"), "-in", name, "-log", "log.lammps"]
    if np_ranks > 1:
        cmd = mpiexec_command(np_ranks) + cmd
    proc = subprocess.run(
        cmd, cwd=cwd, capture_output=True, text=True, env=subprocess_env(), timeout=600
    )
    if check and proc.returncode != 0:
        raise AssertionError(
            f"lmp failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-2000:]}"
        )
    return proc


def read_custom_dump(path: Path) -> dict[str, np.ndarray]:
    """Last frame of a ``dump custom``/``write_dump`` file as columns keyed by name, sorted by id."""
    lines = Path(path).read_text().splitlines()
    start = max(i for i, ln in enumerate(lines) if ln.startswith("ITEM: ATOMS"))
    names = lines[start].split()[2:]
    rows = np.array([[float(t) for t in ln.split()] for ln in lines[start + 1 :] if ln.strip()])
    cols = {nm: rows[:, k] for k, nm in enumerate(names)}
    order = np.argsort(cols["id"])
    return {nm: c[order] for nm, c in cols.items()}


def read_local_dump(path: Path) -> dict[str, np.ndarray]:
    """Last frame of a ``dump local`` file as columns keyed by name."""
    lines = Path(path).read_text().splitlines()
    start = max(i for i, ln in enumerate(lines) if ln.startswith("ITEM: ENTRIES"))
    names = lines[start].split()[2:]
    rows = np.array([[float(t) for t in ln.split()] for ln in lines[start + 1 :] if ln.strip()])
    rows = rows.reshape(-1, len(names))
    return {nm: rows[:, k] for k, nm in enumerate(names)}
