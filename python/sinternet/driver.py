"""Run a configuration through LAMMPS (``lammps.lammps`` + mpi4py): ``sinternet run``.

One source of truth for the simulation: the driver runs ``in.sinter`` (the very script of
``lmp -in inputs/in.sinter``, shipped inside the package) through ``lmp.file()`` with its
variables given as ``-var`` command-line arguments and ``run=no``, then issues the steps itself
as ``run N upto`` chunks (``pre no post no`` after the first), which LAMMPS integrates bitwise
like one ``run``.  Between chunks it reports progress on rank 0 and checks the state:

* the explicit stability bound ``dt < 2 m / S_i`` with ``S_i = sum_j c_ij`` over the contacts of
  particle ``i`` (``c = max(c_n, 3.5 c_t)``: ``c_n = pi a^4/(8 Delta_b)``; the tangential
  coefficient counts 3.5 times because rotation adds ``R^2/I = 2.5/m`` to each particle's
  inverse mass), i.e. :func:`physics.explicit_stable_dt` with ``c_max = S_i/z_i``.  At the start
  the bound is also predicted at ``tend`` by growing every neck with the closed form
  :func:`physics.two_particle_overlap`; ``mass = "auto"`` picks the mass from that prediction.
* blow-up: non-finite positions, a particle moving more than 0.1 R per step, the layer's radius
  of gyration doubling (``in.sinter`` has the same guard as ``fix halt``).
* the inertia indicator ``max_i |F_i| / F_s``: the largest net force (``m dv/dt``) relative to
  the sintering force ``F_s = 9/8 pi R gamma``; it is ~0 when inertia is negligible.

The run directory holds ``input.toml`` (the config as given), ``config.toml`` (resolved: every
value, the mass used), ``packing.data`` (+ ``packing.json``), ``log.lammps``, ``thermo.dat``,
``atoms.dump``, ``contacts.dump``, ``restart.<step>``, ``progress.json`` and ``summary.json``.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import sys
import time
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Callable

import numpy as np

from . import __version__
from . import physics
from .config import Config, load_config, to_toml, validate
from .errors import UserError

#: Names of the files of a run directory.
INPUT_NAME = "input.toml"
CONFIG_NAME = "config.toml"
DATA_NAME = "packing.data"
METADATA_NAME = "packing.json"
SUMMARY_NAME = "summary.json"
PROGRESS_NAME = "progress.json"
RUN_FILES = ("atoms.dump", "contacts.dump", "thermo.dat", "log.lammps", SUMMARY_NAME,
             PROGRESS_NAME)
RESTART_RE = re.compile(r"^restart\.(\d+)$")

#: Tangential viscous coefficient weight in the stability bound (see the module docstring).
TANGENTIAL_WEIGHT = 3.5
#: Inertia indicator above which the summary warns.
INERTIA_WARN = 0.1
#: Wall seconds between progress lines (the checks run after every chunk).
PROGRESS_SECONDS = 3.0


def script_path() -> Path:
    """The ``in.sinter`` shipped in the package (a copy of ``inputs/in.sinter``)."""
    path = Path(str(resources.files("sinternet") / "in.sinter"))
    if not path.is_file():  # pragma: no cover - broken install
        raise UserError(f"in.sinter is missing from the installed package ({path}); reinstall")
    return path


# ---------------------------------------------------------------------------------------------
# Stability, from the geometry of a state
# ---------------------------------------------------------------------------------------------
@dataclass
class Stiffness:
    """Viscous stiffness of a state and the explicit stability bound it implies.

    Attributes
    ----------
    dt_bound : float
        Largest stable time step (s) with the masses of the state (inf without contacts).
    particle : int
        Id of the particle that sets the bound (0 without contacts).
    coordination : int
        Its number of contacts.
    c_max : float
        Largest single-contact coefficient ``max(c_n, 3.5 c_t)`` (N s/m).
    stiffness : float
        ``S = sum_j c_ij`` of the limiting particle (N s/m).
    contacts : int
        Number of contacts (h > 0).
    mass_needed : float
        Mass (kg) for which ``dt`` equals ``safety`` times the bound (filled by the caller).
    """

    dt_bound: float
    particle: int
    coordination: int
    c_max: float
    stiffness: float
    contacts: int
    per_particle: np.ndarray  # S_i, for the mass that a given dt needs

    def mass_for(self, dt: float, safety: float = 1.0) -> float:
        """The uniform particle mass with which ``dt`` is ``safety`` times the bound."""
        if self.stiffness <= 0:
            return 0.0
        z = max(self.coordination, 1)
        return physics.mass_for_dt(dt, self.stiffness / z, z, safety) if z >= 2 else \
            self.stiffness * dt / safety

    def as_dict(self) -> dict[str, Any]:
        return {"dt_bound": _finite(self.dt_bound), "particle": self.particle,
                "coordination": self.coordination, "c_max": self.c_max,
                "stiffness": self.stiffness, "contacts": self.contacts}


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def contact_pairs(positions: np.ndarray, radii: np.ndarray):
    """Pairs in contact (r < R_i + R_j): index arrays i < j, overlaps h and reduced radii."""
    from scipy.spatial import cKDTree

    pts = np.asarray(positions)[:, :2]
    n = len(pts)
    if n < 2:
        empty = np.zeros(0)
        return empty.astype(int), empty.astype(int), empty, empty
    tree = cKDTree(pts)
    pairs = tree.query_pairs(2.0 * float(np.max(radii)), output_type="ndarray")
    if len(pairs) == 0:
        empty = np.zeros(0)
        return empty.astype(int), empty.astype(int), empty, empty
    i, j = pairs[:, 0], pairs[:, 1]
    r = np.linalg.norm(pts[i] - pts[j], axis=1)
    h = radii[i] + radii[j] - r
    keep = h > 0
    i, j, h = i[keep], j[keep], h[keep]
    rp = 2.0 * radii[i] * radii[j] / (radii[i] + radii[j])
    return i, j, h, rp


def stiffness(positions: np.ndarray, radii: np.ndarray, masses: np.ndarray, ids: np.ndarray,
              material: physics.Material, amin: float = 0.0, grow_for: float = 0.0) -> Stiffness:
    """The explicit stability bound of a state (optionally after ``grow_for`` more seconds).

    Parameters
    ----------
    positions, radii, masses, ids
        Per-particle arrays (positions (N, 2 or 3)).
    material
        The contact law's material.
    amin
        Minimum neck radius / R_p of the viscous terms (pair_style ... amin).
    grow_for
        Predict the bound ``grow_for`` seconds later: every neck grows by the closed form of
        two-particle sintering, :func:`physics.two_particle_overlap`, from its present overlap.
    """
    i, j, h, rp = contact_pairs(positions, radii)
    n = len(radii)
    if grow_for > 0 and len(h):
        h = physics.two_particle_overlap(grow_for, h, rp, material)
    a2 = np.maximum(2.0 * h * rp, (amin * rp) ** 2)
    db = physics.delta_b(material)
    cn = math.pi * a2 * a2 / (8.0 * db)
    ct = material.eta * math.pi * a2 * rp * rp / (8.0 * db)
    c = np.maximum(cn, TANGENTIAL_WEIGHT * ct)
    s = np.zeros(n)
    z = np.zeros(n, dtype=int)
    np.add.at(s, i, c)
    np.add.at(s, j, c)
    np.add.at(z, i, 1)
    np.add.at(z, j, 1)
    if not len(c):
        return Stiffness(math.inf, 0, 0, 0.0, 0.0, 0, s)
    # bound of particle k: explicit_stable_dt(m, S/z, z) = 2 m / S (z >= 2), m / S (z = 1)
    with np.errstate(divide="ignore"):
        bound = np.where(s > 0, np.where(z >= 2, 2.0, 1.0) * masses / s, np.inf)
    k = int(np.argmin(bound))
    return Stiffness(float(bound[k]), int(ids[k]), int(z[k]), float(c.max()), float(s[k]),
                     int(len(c)), s)


def auto_mass(stiff: Stiffness, dt: float, safety: float) -> float:
    """The mass scaling of ``mass = "auto"``: ``dt`` at ``safety`` x the bound, 2 digits up."""
    zs = np.where(stiff.per_particle > 0, 1.0, 0.0)
    if not zs.any():
        raise UserError("mass = \"auto\" needs contacts to size the mass; give run.mass in kg")
    m = stiff.mass_for(dt, safety)
    exponent = math.floor(math.log10(m)) - 1
    return math.ceil(m / 10**exponent) * 10**exponent


def end_of_stability(st0_positions, radii, masses, ids, material, amin, dt, t_now, t_end):
    """Largest end time (s) up to which the predicted bound stays above ``dt`` (bisection)."""
    def ok(t):
        return stiffness(st0_positions, radii, masses, ids, material, amin,
                         grow_for=t - t_now).dt_bound >= dt
    if not ok(t_now):
        return t_now
    lo, hi = t_now, t_end
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


# ---------------------------------------------------------------------------------------------
# Files of a run directory
# ---------------------------------------------------------------------------------------------
def restart_files(run_dir: Path) -> list[tuple[int, Path]]:
    """Restart files ``restart.<step>`` of a run directory, oldest first."""
    out = []
    for p in Path(run_dir).iterdir():
        m = RESTART_RE.match(p.name)
        if m and p.is_file() and p.stat().st_size > 0:
            out.append((int(m.group(1)), p))
    return sorted(out)


def truncate_dump(path: Path, step: int) -> int:
    """Cut a LAMMPS dump (per-atom or local, with or without ``ITEM: TIME``) before ``step``.

    Frames of timestep >= ``step`` are removed (the resumed run writes them again).  Returns
    the number of frames kept.
    """
    if not path.exists():
        return 0
    kept = 0
    cut = None
    with path.open("rb") as fh:
        offset = 0
        pending_time = None  # offset of an "ITEM: TIME" line that opens the next frame
        expect = None
        for line in fh:
            if expect == "time":
                expect = None
            elif expect == "step":
                expect = None
                if int(line.split()[0]) >= step:
                    cut = frame_start
                    break
                kept += 1
            elif line.startswith(b"ITEM: TIME") and not line.startswith(b"ITEM: TIMESTEP"):
                pending_time = offset
                expect = "time"
            elif line.startswith(b"ITEM: TIMESTEP"):
                frame_start = pending_time if pending_time is not None else offset
                pending_time = None
                expect = "step"
            offset += len(line)
    if cut is not None:
        with path.open("r+b") as fh:
            fh.truncate(cut)
    return kept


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


def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=False) + "\n")
    os.replace(tmp, path)


# ---------------------------------------------------------------------------------------------
# MPI helpers
# ---------------------------------------------------------------------------------------------
def _world(comm=None):
    if comm is not None:
        return comm
    from .lammps_env import mpi_comm

    return mpi_comm()


def _root_call(comm, fn: Callable[[], Any]) -> Any:
    """Run ``fn`` on rank 0 and broadcast its result, or its UserError, to every rank."""
    result, error = None, None
    if comm.rank == 0:
        try:
            result = fn()
        except UserError as exc:
            error = str(exc)
        except Exception as exc:  # a bug: still do not leave the other ranks waiting
            error = f"{type(exc).__name__}: {exc}"
    result, error = comm.bcast((result, error), root=0)
    if error is not None:
        raise UserError(error)
    return result


class _Printer:
    def __init__(self, rank: int, quiet: bool):
        self.on = rank == 0 and not quiet
        self.rank = rank

    def __call__(self, msg: str = "") -> None:
        if self.on:
            print(msg, flush=True)

    def warn(self, msg: str) -> None:
        if self.rank == 0:
            print(f"sinternet: warning: {msg}", file=sys.stderr, flush=True)


def _fmt_time(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    seconds = int(round(seconds))
    if seconds < 60:
        return f"{seconds} s"
    if seconds < 3600:
        return f"{seconds // 60} min {seconds % 60:02d} s"
    return f"{seconds // 3600} h {seconds % 3600 // 60:02d} min"


# ---------------------------------------------------------------------------------------------
# The run
# ---------------------------------------------------------------------------------------------
class _Simulation:
    """One LAMMPS instance running in.sinter on ``comm`` (every rank holds one)."""

    def __init__(self, comm, variables: dict[str, Any]):
        from .lammps_env import new_lammps

        self.comm = comm
        args = ["-log", "none", "-screen", "none", "-nocite"]
        for key, value in variables.items():
            args += ["-var", key, str(value)]
        self.variables = variables
        try:
            self.lmp = new_lammps(args, comm=comm)
        except Exception as exc:
            raise UserError(f"LAMMPS could not start: {exc}") from None
        try:
            self.lmp.file(str(script_path()))
        except Exception as exc:
            self.close()
            raise UserError(f"LAMMPS stopped while setting up in.sinter: {_lammps_message(exc)}"
                            f" (see {variables.get('out')}/log.lammps)") from None
        self.first = True

    def close(self) -> None:
        if getattr(self, "lmp", None) is not None:
            self.lmp.close()
            self.lmp = None

    @property
    def step(self) -> int:
        return int(self.lmp.extract_global("ntimestep"))

    @property
    def time(self) -> float:
        return float(self.lmp.extract_global("atime"))

    @property
    def dt(self) -> float:
        """The current time step (the overdamped fix changes it when adaptive)."""
        return float(self.lmp.extract_global("dt"))

    def run_to(self, step: int) -> None:
        pre = "yes" if self.first else "no"
        self.lmp.command(f"run {step} upto pre {pre} post no")
        self.first = False

    def state(self) -> dict[str, np.ndarray]:
        """Per-atom arrays ordered by id, on every rank (a collective gather)."""
        lmp = self.lmp

        def get(name, count, kind=1):
            return np.array(np.ctypeslib.as_array(lmp.gather_atoms(name, kind, count)))

        n = int(lmp.get_natoms())
        return {
            "ids": np.arange(1, n + 1),
            "x": get("x", 3).reshape(n, 3),
            "v": get("v", 3).reshape(n, 3),
            "f": get("f", 3).reshape(n, 3),
            "radius": get("radius", 1),
            "mass": get("rmass", 1),
        }


def _lammps_message(exc: Exception) -> str:
    text = str(exc).strip()
    text = text.replace("ERROR: ", "").replace("ERROR on proc 0: ", "")
    return " ".join(text.split())


def _radius_of_gyration(x: np.ndarray) -> float:
    c = x[:, :2].mean(axis=0)
    return float(np.sqrt(((x[:, :2] - c) ** 2).sum(axis=1).mean()))


def _pairs_set(x: np.ndarray, radii: np.ndarray) -> set[tuple[int, int]]:
    i, j, _, _ = contact_pairs(x, radii)
    return {(int(a) + 1, int(b) + 1) for a, b in zip(i, j)}


def _prepare_directory(cfg: Config, out: Path, force: bool, quiet: bool,
                       input_text: str | None) -> dict[str, Any]:
    """Rank 0: make the run directory, write the data file and the input config copy."""
    from . import packing as packing_mod

    out.mkdir(parents=True, exist_ok=True)
    existing = [n for n in RUN_FILES if (out / n).exists()] + [p.name for _, p in
                                                               restart_files(out)]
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


def _variables(cfg: Config, out: Path, mass: float, restart: Path | None) -> dict[str, Any]:
    r, m = cfg.run, cfg.material
    v: dict[str, Any] = {
        "dt": repr(r.dt), "tend": repr(r.tend), "mass": repr(float(mass)),
        "dump_every": r.resolved_dump_every(), "thermo_every": r.resolved_dump_every(),
        "restart_every": r.resolved_restart_every(), "out": str(out),
        "integrator": r.integrator, "temperature": repr(m.temperature), "eta": repr(m.eta),
        "dDb0": repr(m.dDb0), "Qb": repr(m.Qb), "gamma": repr(m.gamma), "omega": repr(m.omega),
        "amin": repr(r.resolved_amin()), "skin": repr(r.skin), "run": "no",
        "od_tol": repr(r.od_tol), "od_adaptive": repr(r.od_adaptive),
        "od_hfloor": repr(r.od_hfloor), "frames": r.frames,
    }
    if restart is None:
        v["data"] = str(out / DATA_NAME)
    else:
        v["restart"] = str(restart)
    return v


def _check_no_spaces(out: Path) -> None:
    if any(ch.isspace() for ch in str(out)):
        raise UserError(f"the output path may not contain spaces (LAMMPS splits words): {out}")


def run(cfg: Config, output: str | Path, *, quiet: bool = False, force: bool = False,
        input_text: str | None = None, comm=None) -> dict[str, Any]:
    """Run a configuration into the directory ``output``; returns the summary (every rank).

    Parameters
    ----------
    cfg
        A validated :class:`~sinternet.config.Config`.
    output
        Run directory (created; an existing run there is refused unless ``force``).
    quiet
        No progress lines (warnings and errors are still printed).
    force
        Replace a run that is already in ``output``.
    input_text
        The config file as given, copied to ``input.toml``.
    comm
        MPI communicator (default COMM_WORLD): ``mpiexec -n 2`` splits the work over 2 ranks.

    Raises
    ------
    UserError
        Bad request (output folder taken, dt above the stability bound, ...), or a run that
        became unstable or blew up (the summary then has ``status`` "unstable"/"blown up").
    """
    comm = _world(comm)
    out = Path(output).resolve()
    _check_no_spaces(out)
    say = _Printer(comm.rank, quiet)
    validate(cfg)
    if cfg.run.integrator == "overdamped":
        _require_overdamped(comm)
    prep = _root_call(comm, lambda: _prepare_directory(cfg, out, force, quiet, input_text))
    for line in prep["lines"]:
        say(line)
    mass = cfg.run.mass
    sim = _Simulation(comm, _variables(cfg, out, 1.0 if mass == "auto" else mass, None))
    try:
        state = sim.state()
        material = cfg.material.material()
        now = stiffness(state["x"], state["radius"], state["mass"], state["ids"], material,
                        cfg.run.amin)
        if mass == "auto":
            pred_unit = stiffness(state["x"], state["radius"], np.ones_like(state["mass"]),
                                  state["ids"], material, cfg.run.amin, grow_for=cfg.run.tend)
            mass = auto_mass(pred_unit, cfg.run.dt, cfg.run.safety)
            sim.lmp.command(f"set group all mass {mass!r}")
            state = sim.state()
            now = stiffness(state["x"], state["radius"], state["mass"], state["ids"], material,
                            cfg.run.amin)
            say(f"mass scaling (auto): {mass:.3g} kg per particle, dt = {cfg.run.dt:g} s at "
                f"{cfg.run.safety:g} x the stability bound predicted at t = {cfg.run.tend:g} s")
        resolved = _resolved(cfg, out, float(mass))
        if comm.rank == 0:
            (out / CONFIG_NAME).write_text(to_toml(
                resolved, header="sinternet run configuration, resolved (every value, the mass "
                "used)\nwritten by sinternet " + __version__))
        rg0 = _radius_of_gyration(state["x"])
        pairs0 = sorted(_pairs_set(state["x"], state["radius"]))
        info = {"rg0": rg0, "initial_pairs": pairs0, "wall_time": 0.0, "resumed_from": [],
                "n_atoms": int(len(state["ids"])),
                "mass_mode": "auto" if cfg.run.mass == "auto" else "given"}
        pred = stiffness(state["x"], state["radius"], state["mass"], state["ids"], material,
                         cfg.run.amin, grow_for=cfg.run.tend)
        _guard_start(resolved, state, material, now, pred, say)
        return _loop(sim, resolved, out, info, now, pred, say, comm)
    finally:
        sim.close()


def _require_overdamped(comm) -> None:
    from .lammps_env import new_lammps

    lmp = new_lammps(("-log", "none", "-screen", "none", "-nocite"), comm=comm)
    try:
        has = lmp.has_style("fix", "sinter/overdamped")
    finally:
        lmp.close()
    if not has:
        raise UserError("run.integrator = \"overdamped\" needs fix sinter/overdamped, which this "
                        "build of the plugin does not provide; use integrator = \"explicit\"")


def _resolved(cfg: Config, out: Path, mass: float) -> Config:
    import copy

    res = copy.deepcopy(cfg)
    res.packing.data = DATA_NAME
    for key in ("n", "radius", "circle_diameter", "area_fraction", "h0_over_R",
                "polydispersity"):
        setattr(res.packing, key, None)
    res.run.mass = mass
    res.run.dump_every = cfg.run.resolved_dump_every()
    res.run.restart_every = cfg.run.resolved_restart_every()
    res.run.progress_every = cfg.run.resolved_progress_every()
    res.source = out / CONFIG_NAME
    return res


def _guard_start(cfg: Config, state, material, now: Stiffness, pred: Stiffness, say,
                 t_now: float = 0.0) -> None:
    r = cfg.run
    say(f"stability: dt = {r.dt:g} s; explicit bound now {_s(now.dt_bound)} (particle "
        f"{now.particle}, {now.coordination} contacts), predicted at t = {r.tend:g} s "
        f"{_s(pred.dt_bound)}; mass {float(state['mass'][0]):.3g} kg")
    if r.stability == "off" or r.integrator != "explicit":
        return
    problem = None
    if r.dt > now.dt_bound:
        problem = (f"dt = {r.dt:g} s is above the explicit stability bound {now.dt_bound:.3g} s "
                   f"of the initial state (particle {now.particle}: {now.coordination} contacts, "
                   f"c up to {now.c_max:.3g} N s/m, mass {float(state['mass'][0]):.3g} kg); use "
                   f"dt <= {now.dt_bound:.3g} s, or run.mass >= {now.mass_for(r.dt):.3g} kg "
                   "(mass = \"auto\" picks one)")
    elif r.dt > pred.dt_bound:
        t_ok = end_of_stability(state["x"], state["radius"], state["mass"], state["ids"],
                                material, r.amin, r.dt, t_now, r.tend)
        problem = (f"dt = {r.dt:g} s is stable now but not after the necks grow: the explicit "
                   f"bound falls to {pred.dt_bound:.3g} s at t = {r.tend:g} s (it passes dt at "
                   f"t ~ {t_ok:.3g} s); use run.mass >= {pred.mass_for(r.dt):.3g} kg (mass = "
                   f"\"auto\" picks one), dt <= {pred.dt_bound:.3g} s, or tend <= {t_ok:.3g} s")
    if problem:
        if r.stability == "refuse":
            raise UserError(problem + " (or run.stability = \"warn\")")
        say.warn(problem)


def _s(x: float) -> str:
    return f"{x:.3g} s" if math.isfinite(x) else "none (no contacts)"


def _loop(sim: _Simulation, cfg: Config, out: Path, info: dict, now: Stiffness,
          pred: Stiffness, say, comm) -> dict[str, Any]:
    """Run the chunks from the current step to the end; write progress and the summary."""
    r = cfg.run
    nsteps = r.nsteps
    chunk = r.resolved_progress_every()
    material = cfg.material.material()
    start_step = sim.step
    start_wall = time.perf_counter()
    wall_before = info.get("wall_time", 0.0)
    stab_start = now
    warned_unstable = False
    warnings: list[str] = []
    inertia_series: list[tuple[float, float]] = []
    rmin = None
    status = "running"
    error: str | None = None
    state = sim.state()
    rmin = float(state["radius"].min())
    fs = physics.sintering_force(float(np.mean(state["radius"])), material)
    adaptive = r.adaptive
    t_start = sim.time

    def finished() -> bool:
        # adaptive steps: the fix lands on tend and fix halt ends the run there
        return sim.time >= r.tend * (1.0 - 1e-12) if adaptive else step >= nsteps

    def fraction() -> float:
        return sim.time / r.tend if adaptive else step / nsteps

    if adaptive:
        say(f"running to t = {r.tend:g} s with adaptive overdamped steps (od_adaptive "
            f"{r.od_adaptive:g}) on {comm.size} rank(s), {r.frames} frames evenly in time, "
            f"restart every {r.resolved_restart_every()} steps")
    else:
        say(f"running {nsteps - start_step} steps ({start_step} -> {nsteps}) on {comm.size} "
            f"rank(s), dump every {r.dump_every} steps, restart every {r.restart_every}")
    step = start_step
    last = {}
    last_print = -1.0
    while not finished():
        target = step + chunk if adaptive else min(nsteps, (step // chunk + 1) * chunk)
        try:
            sim.run_to(target)
        except Exception as exc:
            msg = _lammps_message(exc)
            if "Fix halt condition for fix-id guard" in msg:
                msg = ("the blow-up guard of in.sinter fired (a particle moved more than 0.1 R "
                       "in one step, the layer flew apart or particles were lost): explicit "
                       "integration is unstable; use a larger run.mass or a smaller dt")
            status, error = "blown up", f"LAMMPS stopped at step ~{sim.step}: {msg}"
            break
        step = sim.step
        state = sim.state()
        x, v, f = state["x"], state["v"], state["f"]
        if not (np.isfinite(x).all() and np.isfinite(v).all()):
            status, error = "blown up", f"non-finite positions or velocities at step {step}"
            break
        rg = _radius_of_gyration(x)
        vmax = float(np.sqrt((v[:, :2] ** 2).sum(axis=1)).max())
        # the step now (adaptive runs change it: a new contact snaps in fast over short steps)
        dt_now = sim.dt
        if vmax * dt_now > 0.1 * rmin or rg > 2.0 * info["rg0"]:
            status, error = "blown up", (f"the layer flies apart at step {step} (max |v| dt = "
                                         f"{vmax * dt_now / rmin:.3g} R, Rg/Rg0 = "
                                         f"{rg / info['rg0']:.3g})")
            break
        st = stiffness(x, state["radius"], state["mass"], state["ids"], material, r.amin)
        fmax = float(np.sqrt((f[:, :2] ** 2).sum(axis=1)).max())
        inertia = fmax / fs
        inertia_series.append((sim.time, inertia))
        wall = time.perf_counter() - start_wall
        speed = (step - start_step) / wall if wall > 0 else math.inf
        if adaptive:
            done_t = sim.time - t_start
            eta_s = (r.tend - sim.time) * wall / done_t if done_t > 0 else math.inf
        else:
            eta_s = (nsteps - step) / speed if speed > 0 else math.inf
        last = {"step": step, "time": sim.time, "rg": rg, "stiffness": st, "inertia": inertia,
                "ke": float(0.5 * (state["mass"] * (v[:, :2] ** 2).sum(axis=1)).sum()),
                "state": state}
        if finished() or wall - last_print >= PROGRESS_SECONDS or last_print < 0:
            last_print = wall
            of = "" if adaptive else f"/{nsteps}"
            say(f"step {step}{of} ({100.0 * fraction():5.1f} %)  t = {sim.time:.4g} s  "
                f"{speed:,.0f} steps/s  ETA {_fmt_time(eta_s)}  contacts {st.contacts}  "
                f"shrinkage {100.0 * (1.0 - rg / info['rg0']):.3f} %  dt bound "
                f"{_s(st.dt_bound)}  inertia {inertia:.2g}")
        if comm.rank == 0:
            _write_json(out / PROGRESS_NAME, {**info, "step": step, "time": sim.time,
                                              "wall_time": wall_before + wall})
        if r.integrator == "explicit" and r.stability != "off" and r.dt > st.dt_bound:
            msg = (f"the run became unstable at step {step} (t = {sim.time:.4g} s): dt = "
                   f"{r.dt:g} s is above the explicit bound {st.dt_bound:.3g} s of the current "
                   f"state (particle {st.particle}, {st.coordination} contacts: the necks grew "
                   f"faster than predicted); start again with run.mass >= "
                   f"{st.mass_for(r.dt, r.safety):.3g} kg or a smaller dt")
            if r.stability == "refuse":
                status, error = "unstable", msg
                break
            if not warned_unstable:
                say.warn(msg)
                warnings.append(msg)
                warned_unstable = True
    wall = time.perf_counter() - start_wall
    if status == "running":
        status = "complete"
    summary = _summary(cfg, out, info, sim, status, error, stab_start, pred, last,
                       inertia_series, warnings, wall, wall_before, start_step, comm)
    if comm.rank == 0:
        _write_json(out / SUMMARY_NAME, summary)
    if error is not None:
        raise UserError(error + f" (files kept in {out}; summary.json has status '{status}')")
    for w in summary["warnings"]:
        if w not in warnings:
            say.warn(w)
    say(f"done: {summary['steps']} steps, t = {summary['simulated_time']:.4g} s in "
        f"{_fmt_time(summary['wall_time'])} ({summary['steps_per_second']:,.0f} steps/s on "
        f"{comm.size} rank(s)); contacts {summary['contacts']['start']} -> "
        f"{summary['contacts']['end']} ({summary['contacts']['new']} new, "
        f"{summary['contacts']['lost']} lost), shrinkage {100 * summary['shrinkage']:.3f} %")
    say(f"run directory: {out} (summary.json, atoms.dump, contacts.dump, thermo.dat, log.lammps)")
    return summary


def _summary(cfg, out, info, sim, status, error, stab_start, pred, last, inertia_series,
             warnings, wall, wall_before, start_step, comm) -> dict[str, Any]:
    r = cfg.run
    step = sim.step
    state = last.get("state")
    if state is None:
        try:
            state = sim.state()
        except Exception:  # atoms lost in a blow-up: no end state to describe
            state = None
    pairs0 = {tuple(p) for p in info["initial_pairs"]}
    if state is None or not np.isfinite(state["x"]).all():
        return {"status": status, "error": error, "steps": step, "nsteps": r.nsteps,
                "simulated_time": sim.time, "tend": r.tend, "dt": r.dt,
                "integrator": r.integrator, "wall_time": wall,
                "wall_time_total": wall_before + wall, "ranks": comm.size,
                "atoms": info["n_atoms"], "mass_mode": info.get("mass_mode", "given"),
                "stability": {"start": stab_start.as_dict(), "predicted_end": pred.as_dict()},
                "contacts": {"start": len(pairs0)}, "warnings": list(warnings),
                "resumed_from": info.get("resumed_from", []), "sinternet": __version__}
    x, radii = state["x"], state["radius"]
    pairs_end = _pairs_set(x, radii)
    rg = _radius_of_gyration(x)
    st_end = last.get("stiffness") or stiffness(x, radii, state["mass"], state["ids"],
                                                cfg.material.material(), r.amin)
    inertia_end = last.get("inertia")
    qs_after = None
    for t, ind in reversed(inertia_series):
        if ind > INERTIA_WARN:
            qs_after = t
            break
    warnings = list(warnings)
    if inertia_series and qs_after is not None:
        if inertia_end is not None and inertia_end > INERTIA_WARN:
            warnings.append(f"inertia is not negligible at the end: max net force = "
                            f"{inertia_end:.2g} F_s (mass scaling too large?)")
        elif qs_after > 0.1 * sim.time:
            warnings.append(f"inertia was not negligible until t = {qs_after:.3g} s "
                            f"({100 * qs_after / max(sim.time, 1e-300):.0f} % of the run): max "
                            "net force above 0.1 F_s; a smaller mass (or dt) shortens it")
    if r.adaptive:  # the dumps go by simulated time: one every tend / frames, from t = 0
        frames = min(r.frames, int(sim.time / r.tend * r.frames * (1 + 1e-9))) + 1
    else:
        frames = r.dump_every and (step // r.dump_every + 1)
    return {
        "status": status,
        "error": error,
        "steps": step,
        "nsteps": r.nsteps,
        "simulated_time": sim.time,
        "tend": r.tend,
        "dt": r.dt,
        "integrator": r.integrator,
        "wall_time": wall,
        "wall_time_total": wall_before + wall,
        "steps_per_second": (step - start_step) / wall if wall > 0 else None,
        "ranks": comm.size,
        "atoms": info["n_atoms"],
        "mass": float(state["mass"][0]),
        "mass_mode": info.get("mass_mode", "given"),
        "real_mass": _real_mass(radii),
        "stability": {"start": stab_start.as_dict(), "predicted_end": pred.as_dict(),
                      "end": st_end.as_dict()},
        "contacts": {"start": len(pairs0), "end": len(pairs_end),
                     "new": len(pairs_end - pairs0), "lost": len(pairs0 - pairs_end)},
        "shrinkage": 1.0 - rg / info["rg0"],
        "radius_of_gyration": {"start": info["rg0"], "end": rg},
        "inertia": {"indicator": "max_i |F_net,i| / F_s, F_s = 9/8 pi R gamma",
                    "end": inertia_end,
                    "max": max((v for _, v in inertia_series), default=None),
                    "quasi_static_after": qs_after,
                    "series": [[t, v] for t, v in inertia_series]},
        "kinetic_energy": last.get("ke"),
        "frames": frames,
        "dump_every": r.dump_every,
        "restart_every": r.restart_every,
        "resumed_from": info.get("resumed_from", []),
        "warnings": warnings,
        "files": {"config": CONFIG_NAME, "data": DATA_NAME, "atoms": "atoms.dump",
                  "contacts": "contacts.dump", "thermo": "thermo.dat", "log": "log.lammps",
                  "restarts": [p.name for _, p in restart_files(out)] if comm.rank == 0 else []},
        "sinternet": __version__,
    }


def _real_mass(radii: np.ndarray) -> float:
    """Mass of a real copper sphere of the mean radius (for comparison with the scaling)."""
    r = float(np.mean(radii))
    return 4.0 / 3.0 * math.pi * r**3 * physics.COPPER_DENSITY


def resume(run_dir: str | Path, *, quiet: bool = False, tend: float | None = None,
           comm=None) -> dict[str, Any]:
    """Continue a killed (or finished, with a later ``tend``) run from its last restart.

    The dumps and thermo.dat are cut back to the restart step, then the run goes on exactly as
    the unbroken run would (same chunks, same restart and dump steps).

    Raises
    ------
    UserError
        Not a run directory, no restart file, nothing left to run.
    """
    comm = _world(comm)
    out = Path(run_dir).resolve()
    _check_no_spaces(out)
    say = _Printer(comm.rank, quiet)
    cfg_path = out / CONFIG_NAME
    if not cfg_path.is_file():
        raise UserError(f"{out} is not a sinternet run directory (no {CONFIG_NAME})")
    cfg = load_config(cfg_path)
    if tend is not None:
        if tend < cfg.run.tend:
            raise UserError(f"--tend {tend:g} s is before the configured end {cfg.run.tend:g} s")
        cfg.run.tend = float(tend)
        validate(cfg)

    def prepare():
        restarts = restart_files(out)
        if not restarts:
            raise UserError(f"no restart file in {out}: the run stopped before its first restart "
                            f"(every {cfg.run.restart_every} steps); start it again with --force")
        step, path = restarts[-1]
        summ = out / SUMMARY_NAME
        if summ.exists():
            s = json.loads(summ.read_text())
            done = (s.get("simulated_time", 0.0) >= cfg.run.tend * (1 - 1e-12) if cfg.run.adaptive
                    else s.get("steps", 0) >= cfg.run.nsteps)
            if s.get("status") == "complete" and done:
                raise UserError(f"the run in {out} is already complete ({s['steps']} steps); "
                                "give a later --tend to extend it")
        progress = json.loads((out / PROGRESS_NAME).read_text())
        for name in ("atoms.dump", "contacts.dump"):
            truncate_dump(out / name, step)
        truncate_thermo(out / "thermo.dat", step)
        if summ.exists():
            summ.unlink()
        if tend is not None:
            (out / CONFIG_NAME).write_text(to_toml(
                cfg, header="sinternet run configuration, resolved (every value, the mass "
                "used)\nextended with --resume --tend by sinternet " + __version__))
        return {"step": step, "path": str(path), "progress": progress}

    prep = _root_call(comm, prepare)
    step = prep["step"]
    info = prep["progress"]
    info["resumed_from"] = list(info.get("resumed_from", [])) + [step]
    say(f"resuming {out} from restart.{step} (t = {step * cfg.run.dt:g} s)")
    if cfg.run.integrator == "overdamped":
        _require_overdamped(comm)
    sim = _Simulation(comm, _variables(cfg, out, float(cfg.run.mass), Path(prep["path"])))
    try:
        if sim.step != step:
            raise UserError(f"restart.{step} holds step {sim.step}")
        state = sim.state()
        material = cfg.material.material()
        now = stiffness(state["x"], state["radius"], state["mass"], state["ids"], material,
                        cfg.run.amin)
        pred = stiffness(state["x"], state["radius"], state["mass"], state["ids"], material,
                         cfg.run.amin, grow_for=max(0.0, cfg.run.tend - sim.time))
        _guard_start(cfg, state, material, now, pred, say, t_now=sim.time)
        summary = _loop(sim, cfg, out, info, now, pred, say, comm)
    finally:
        sim.close()
        if comm.rank == 0:  # the appended thermo.dat repeats its title lines
            truncate_thermo(out / "thermo.dat")
    return summary


def run_file(config_path: str | Path, output: str | Path, **kwargs) -> dict[str, Any]:
    """:func:`run` a TOML config file (its text is copied to ``input.toml``)."""
    cfg = load_config(config_path)
    return run(cfg, output, input_text=Path(config_path).read_text(), **kwargs)
