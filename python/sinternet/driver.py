"""Run a configuration through LAMMPS (``lammps.lammps`` + mpi4py): ``sinternet run``.

One source of truth for the simulation: the driver runs ``in.sinter`` through
:class:`sinternet.simulation.Simulation` in ``run N upto`` chunks.  Between chunks it reports
progress on rank 0 and checks the state:

* the explicit stability bound of :mod:`sinternet.stability` (``dt < 2 m / S_i``), also
  predicted at ``tend``; ``mass = "auto"`` picks the mass from that prediction.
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
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .config import PRESET_OVERRIDES, Config, load_config, to_toml, validate
from .dumps import truncate_dump
from .errors import UserError
from .rundir import (  # noqa: F401
    CONFIG_NAME,
    INPUT_NAME,
    METADATA_NAME,
    PROGRESS_NAME,
    RESTART_RE,
    RUN_FILES,
    SUMMARY_NAME,
    prepare_directory,
    restart_files,
    truncate_thermo,
    write_json_atomic,
)
from .runloop import (  # noqa: F401  (re-exported)
    INERTIA_WARN,
    PROGRESS_SECONDS,
    _loop,
    _pairs_set,
    _Printer,
    _radius_of_gyration,
    _s,
)
from .simulation import DATA_NAME, Simulation, check_no_spaces, lammps_variables, root_call, world
from .stability import (  # noqa: F401
    TANGENTIAL_WEIGHT,
    Stiffness,
    auto_mass,
    end_of_stability,
    state_stiffness,
    stiffness,
)


def run(
    cfg: Config,
    output: str | Path,
    *,
    quiet: bool = False,
    force: bool = False,
    input_text: str | None = None,
    comm=None,
) -> dict[str, Any]:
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
    comm = world(comm)
    out = Path(output).resolve()
    check_no_spaces(out)
    say = _Printer(comm.rank, quiet)
    validate(cfg)
    if cfg.run.integrator == "overdamped":
        _require_overdamped(comm)
    prep = root_call(comm, lambda: prepare_directory(cfg, out, force, quiet, input_text))
    for line in prep["lines"]:
        say(line)
    mass = cfg.run.mass
    sim = Simulation(comm, lammps_variables(cfg, out, 1.0 if mass == "auto" else mass, None))
    try:
        state = sim.state()
        material = cfg.material.material()
        now = state_stiffness(state, material, cfg.run.amin)
        if mass == "auto":
            pred_unit = state_stiffness(
                state, material, cfg.run.amin, cfg.run.tend, np.ones_like(state["mass"])
            )
            mass = auto_mass(pred_unit, cfg.run.dt, cfg.run.safety)
            sim.lmp.command(f"set group all mass {mass!r}")
            state = sim.state()
            now = state_stiffness(state, material, cfg.run.amin)
            say(
                f"mass scaling (auto): {mass:.3g} kg per particle, dt = {cfg.run.dt:g} s at "
                f"{cfg.run.safety:g} x the stability bound predicted at t = {cfg.run.tend:g} s"
            )
        resolved = _resolved(cfg, out, float(mass))
        if comm.rank == 0:
            (out / CONFIG_NAME).write_text(
                to_toml(
                    resolved,
                    header="sinternet run configuration, resolved (every value, the mass "
                    "used)\nwritten by sinternet " + __version__,
                )
            )
        rg0 = _radius_of_gyration(state["x"])
        pairs0 = sorted(_pairs_set(state["x"], state["radius"]))
        info = {
            "rg0": rg0,
            "initial_pairs": pairs0,
            "wall_time": 0.0,
            "resumed_from": [],
            "n_atoms": int(len(state["ids"])),
            "mass_mode": "auto" if cfg.run.mass == "auto" else "given",
        }
        pred = state_stiffness(state, material, cfg.run.amin, cfg.run.tend)
        _guard_start(resolved, state, material, now, pred, say)
        return _loop(sim, resolved, out, info, now, pred, say, comm)
    finally:
        sim.close()


def _require_overdamped(comm) -> None:
    """The plugin has the fix sinter/overdamped."""
    from .lammps_env import new_lammps

    lmp = new_lammps(("-log", "none", "-screen", "none", "-nocite"), comm=comm)
    try:
        has = lmp.has_style("fix", "sinter/overdamped")
    finally:
        lmp.close()
    if not has:
        raise UserError(
            'run.integrator = "overdamped" needs fix sinter/overdamped, which this '
            'build of the plugin does not provide; use integrator = "explicit"'
        )


def _resolved(cfg: Config, out: Path, mass: float) -> Config:
    import copy

    res = copy.deepcopy(cfg)
    res.packing.data = DATA_NAME
    for key in PRESET_OVERRIDES:
        setattr(res.packing, key, None)
    res.run.mass = mass
    res.run.dump_every = cfg.run.resolved_dump_every()
    res.run.restart_every = cfg.run.resolved_restart_every()
    res.run.progress_every = cfg.run.resolved_progress_every()
    res.source = out / CONFIG_NAME
    return res


def _guard_start(
    cfg: Config, state, material, now: Stiffness, pred: Stiffness, say, t_now: float = 0.0
) -> None:
    r = cfg.run
    say(
        f"stability: dt = {r.dt:g} s; explicit bound now {_s(now.dt_bound)} (particle "
        f"{now.particle}, {now.coordination} contacts), predicted at t = {r.tend:g} s "
        f"{_s(pred.dt_bound)}; mass {float(state['mass'][0]):.3g} kg"
    )
    if r.stability == "off" or r.integrator != "explicit":
        return
    problem = None
    if r.dt > now.dt_bound:
        problem = (
            f"dt = {r.dt:g} s is above the explicit stability bound {now.dt_bound:.3g} s "
            f"of the initial state (particle {now.particle}: {now.coordination} contacts, "
            f"c up to {now.c_max:.3g} N s/m, mass {float(state['mass'][0]):.3g} kg); use "
            f"dt <= {now.dt_bound:.3g} s, or run.mass >= {now.mass_for(r.dt):.3g} kg "
            '(mass = "auto" picks one)'
        )
    elif r.dt > pred.dt_bound:
        t_ok = end_of_stability(
            state["x"],
            state["radius"],
            state["mass"],
            state["ids"],
            material,
            r.amin,
            r.dt,
            t_now,
            r.tend,
        )
        problem = (
            f"dt = {r.dt:g} s is stable now but not after the necks grow: the explicit "
            f"bound falls to {pred.dt_bound:.3g} s at t = {r.tend:g} s (it passes dt at "
            f"t ~ {t_ok:.3g} s); use run.mass >= {pred.mass_for(r.dt):.3g} kg (mass = "
            f'"auto" picks one), dt <= {pred.dt_bound:.3g} s, or tend <= {t_ok:.3g} s'
        )
    if problem:
        if r.stability == "refuse":
            raise UserError(problem + ' (or run.stability = "warn")')
        say.warn(problem)


def resume(
    run_dir: str | Path, *, quiet: bool = False, tend: float | None = None, comm=None
) -> dict[str, Any]:
    """Continue a killed (or finished, with a later ``tend``) run from its last restart.

    The dumps and thermo.dat are cut back to the restart step, then the run goes on exactly as
    the unbroken run would (same chunks, same restart and dump steps).

    Raises
    ------
    UserError
        Not a run directory, no restart file, nothing left to run.
    """
    comm = world(comm)
    out = Path(run_dir).resolve()
    check_no_spaces(out)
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
            raise UserError(
                f"no restart file in {out}: the run stopped before its first restart "
                f"(every {cfg.run.restart_every} steps); start it again with --force"
            )
        step, path = restarts[-1]
        summ = out / SUMMARY_NAME
        if summ.exists():
            s = json.loads(summ.read_text())
            done = (
                s.get("simulated_time", 0.0) >= cfg.run.tend * (1 - 1e-12)
                if cfg.run.adaptive
                else s.get("steps", 0) >= cfg.run.nsteps
            )
            if s.get("status") == "complete" and done:
                raise UserError(
                    f"the run in {out} is already complete ({s['steps']} steps); "
                    "give a later --tend to extend it"
                )
        progress = json.loads((out / PROGRESS_NAME).read_text())
        for name in ("atoms.dump", "contacts.dump"):
            truncate_dump(out / name, step)
        truncate_thermo(out / "thermo.dat", step)
        if summ.exists():
            summ.unlink()
        if tend is not None:
            (out / CONFIG_NAME).write_text(
                to_toml(
                    cfg,
                    header="sinternet run configuration, resolved (every value, the mass "
                    "used)\nextended with --resume --tend by sinternet " + __version__,
                )
            )
        return {"step": step, "path": str(path), "progress": progress}

    prep = root_call(comm, prepare)
    step = prep["step"]
    info = prep["progress"]
    info["resumed_from"] = list(info.get("resumed_from", [])) + [step]
    say(f"resuming {out} from restart.{step} (t = {step * cfg.run.dt:g} s)")
    if cfg.run.integrator == "overdamped":
        _require_overdamped(comm)
    sim = Simulation(comm, lammps_variables(cfg, out, float(cfg.run.mass), Path(prep["path"])))
    try:
        if sim.step != step:
            raise UserError(f"restart.{step} holds step {sim.step}")
        state = sim.state()
        material = cfg.material.material()
        now = state_stiffness(state, material, cfg.run.amin)
        pred = state_stiffness(state, material, cfg.run.amin, max(0.0, cfg.run.tend - sim.time))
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
