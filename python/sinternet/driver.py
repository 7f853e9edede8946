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
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__, physics
from .config import Config, load_config, to_toml, validate
from .dumps import truncate_dump
from .errors import UserError
from .geometry import contact_pairs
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
from .simulation import (
    DATA_NAME,
    Simulation,
    check_no_spaces,
    lammps_message,
    lammps_variables,
    root_call,
    world,
)
from .stability import TANGENTIAL_WEIGHT, Stiffness, auto_mass, end_of_stability, stiffness  # noqa: F401

#: Inertia indicator above which the summary warns.
INERTIA_WARN = 0.1
#: Wall seconds between progress lines (the checks run after every chunk).
PROGRESS_SECONDS = 3.0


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


def _radius_of_gyration(x: np.ndarray) -> float:
    c = x[:, :2].mean(axis=0)
    return float(np.sqrt(((x[:, :2] - c) ** 2).sum(axis=1).mean()))


def _pairs_set(x: np.ndarray, radii: np.ndarray) -> set[tuple[int, int]]:
    c = contact_pairs(x, radii)
    return {(int(a) + 1, int(b) + 1) for a, b in zip(c.i, c.j)}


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
        now = stiffness(
            state["x"], state["radius"], state["mass"], state["ids"], material, cfg.run.amin
        )
        if mass == "auto":
            pred_unit = stiffness(
                state["x"],
                state["radius"],
                np.ones_like(state["mass"]),
                state["ids"],
                material,
                cfg.run.amin,
                grow_for=cfg.run.tend,
            )
            mass = auto_mass(pred_unit, cfg.run.dt, cfg.run.safety)
            sim.lmp.command(f"set group all mass {mass!r}")
            state = sim.state()
            now = stiffness(
                state["x"], state["radius"], state["mass"], state["ids"], material, cfg.run.amin
            )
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
        pred = stiffness(
            state["x"],
            state["radius"],
            state["mass"],
            state["ids"],
            material,
            cfg.run.amin,
            grow_for=cfg.run.tend,
        )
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
        raise UserError(
            'run.integrator = "overdamped" needs fix sinter/overdamped, which this '
            'build of the plugin does not provide; use integrator = "explicit"'
        )


def _resolved(cfg: Config, out: Path, mass: float) -> Config:
    import copy

    res = copy.deepcopy(cfg)
    res.packing.data = DATA_NAME
    for key in (
        "n",
        "radius",
        "circle_diameter",
        "area_fraction",
        "h0_over_R",
        "polydispersity",
        "h0_spread",
    ):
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


def _s(x: float) -> str:
    return f"{x:.3g} s" if math.isfinite(x) else "none (no contacts)"


def _loop(
    sim: Simulation, cfg: Config, out: Path, info: dict, now: Stiffness, pred: Stiffness, say, comm
) -> dict[str, Any]:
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
        say(
            f"running to t = {r.tend:g} s with adaptive overdamped steps (od_adaptive "
            f"{r.od_adaptive:g}) on {comm.size} rank(s), {r.frames} frames evenly in time, "
            f"restart every {r.resolved_restart_every()} steps"
        )
    else:
        say(
            f"running {nsteps - start_step} steps ({start_step} -> {nsteps}) on {comm.size} "
            f"rank(s), dump every {r.dump_every} steps, restart every {r.restart_every}"
        )
    step = start_step
    last = {}
    last_print = -1.0
    while not finished():
        target = step + chunk if adaptive else min(nsteps, (step // chunk + 1) * chunk)
        try:
            sim.run_to(target)
        except Exception as exc:
            msg = lammps_message(exc)
            if "Fix halt condition for fix-id guard" in msg:
                msg = (
                    "the blow-up guard of in.sinter fired (a particle moved more than 0.1 R "
                    "in one step, the layer flew apart or particles were lost): explicit "
                    "integration is unstable; use a larger run.mass or a smaller dt"
                )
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
            status, error = (
                "blown up",
                (
                    f"the layer flies apart at step {step} (max |v| dt = "
                    f"{vmax * dt_now / rmin:.3g} R, Rg/Rg0 = "
                    f"{rg / info['rg0']:.3g})"
                ),
            )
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
        last = {
            "step": step,
            "time": sim.time,
            "rg": rg,
            "stiffness": st,
            "inertia": inertia,
            "ke": float(0.5 * (state["mass"] * (v[:, :2] ** 2).sum(axis=1)).sum()),
            "state": state,
        }
        if finished() or wall - last_print >= PROGRESS_SECONDS or last_print < 0:
            last_print = wall
            of = "" if adaptive else f"/{nsteps}"
            say(
                f"step {step}{of} ({100.0 * fraction():5.1f} %)  t = {sim.time:.4g} s  "
                f"{speed:,.0f} steps/s  ETA {_fmt_time(eta_s)}  contacts {st.contacts}  "
                f"shrinkage {100.0 * (1.0 - rg / info['rg0']):.3f} %  dt bound "
                f"{_s(st.dt_bound)}  inertia {inertia:.2g}"
            )
        if comm.rank == 0:
            write_json_atomic(
                out / PROGRESS_NAME,
                {**info, "step": step, "time": sim.time, "wall_time": wall_before + wall},
            )
        if r.integrator == "explicit" and r.stability != "off" and r.dt > st.dt_bound:
            msg = _unstable_message(cfg, step, sim.time, st)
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
    summary = _summary(
        cfg,
        out,
        info,
        sim,
        status,
        error,
        stab_start,
        pred,
        last,
        inertia_series,
        warnings,
        wall,
        wall_before,
        start_step,
        comm,
    )
    if comm.rank == 0:
        write_json_atomic(out / SUMMARY_NAME, summary)
    if error is not None:
        raise UserError(error + f" (files kept in {out}; summary.json has status '{status}')")
    for w in summary["warnings"]:
        if w not in warnings:
            say.warn(w)
    say(
        f"done: {summary['steps']} steps, t = {summary['simulated_time']:.4g} s in "
        f"{_fmt_time(summary['wall_time'])} ({summary['steps_per_second']:,.0f} steps/s on "
        f"{comm.size} rank(s)); contacts {summary['contacts']['start']} -> "
        f"{summary['contacts']['end']} ({summary['contacts']['new']} new, "
        f"{summary['contacts']['lost']} lost), shrinkage {100 * summary['shrinkage']:.3f} %"
    )
    say(f"run directory: {out} (summary.json, atoms.dump, contacts.dump, thermo.dat, log.lammps)")
    return summary


def _unstable_message(cfg: Config, step: int, time_now: float, st: Stiffness) -> str:
    r = cfg.run
    return (
        f"the run became unstable at step {step} (t = {time_now:.4g} s): dt = {r.dt:g} s is "
        f"above the explicit bound {st.dt_bound:.3g} s of the current state (particle "
        f"{st.particle}, {st.coordination} contacts: the necks grew faster than predicted); "
        f"start again with run.mass >= {st.mass_for(r.dt, r.safety):.3g} kg or a smaller dt"
    )


def _summary(
    cfg,
    out,
    info,
    sim,
    status,
    error,
    stab_start,
    pred,
    last,
    inertia_series,
    warnings,
    wall,
    wall_before,
    start_step,
    comm,
) -> dict[str, Any]:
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
            "ranks": comm.size,
            "atoms": info["n_atoms"],
            "mass_mode": info.get("mass_mode", "given"),
            "stability": {"start": stab_start.as_dict(), "predicted_end": pred.as_dict()},
            "contacts": {"start": len(pairs0)},
            "warnings": list(warnings),
            "resumed_from": info.get("resumed_from", []),
            "sinternet": __version__,
        }
    x, radii = state["x"], state["radius"]
    pairs_end = _pairs_set(x, radii)
    rg = _radius_of_gyration(x)
    st_end = last.get("stiffness") or stiffness(
        x, radii, state["mass"], state["ids"], cfg.material.material(), r.amin
    )
    inertia_end = last.get("inertia")
    qs_after = None
    for t, ind in reversed(inertia_series):
        if ind > INERTIA_WARN:
            qs_after = t
            break
    warnings = list(warnings)
    if inertia_series and qs_after is not None:
        if inertia_end is not None and inertia_end > INERTIA_WARN:
            warnings.append(
                f"inertia is not negligible at the end: max net force = "
                f"{inertia_end:.2g} F_s (mass scaling too large?)"
            )
        elif qs_after > 0.1 * sim.time:
            warnings.append(
                f"inertia was not negligible until t = {qs_after:.3g} s "
                f"({100 * qs_after / max(sim.time, 1e-300):.0f} % of the run): max "
                "net force above 0.1 F_s; a smaller mass (or dt) shortens it"
            )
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
        "stability": {
            "start": stab_start.as_dict(),
            "predicted_end": pred.as_dict(),
            "end": st_end.as_dict(),
        },
        "contacts": {
            "start": len(pairs0),
            "end": len(pairs_end),
            "new": len(pairs_end - pairs0),
            "lost": len(pairs0 - pairs_end),
        },
        "shrinkage": 1.0 - rg / info["rg0"],
        "radius_of_gyration": {"start": info["rg0"], "end": rg},
        "inertia": {
            "indicator": "max_i |F_net,i| / F_s, F_s = 9/8 pi R gamma",
            "end": inertia_end,
            "max": max((v for _, v in inertia_series), default=None),
            "quasi_static_after": qs_after,
            "series": [[t, v] for t, v in inertia_series],
        },
        "kinetic_energy": last.get("ke"),
        "frames": frames,
        "dump_every": r.dump_every,
        "restart_every": r.restart_every,
        "resumed_from": info.get("resumed_from", []),
        "warnings": warnings,
        "files": {
            "config": CONFIG_NAME,
            "data": DATA_NAME,
            "atoms": "atoms.dump",
            "contacts": "contacts.dump",
            "thermo": "thermo.dat",
            "log": "log.lammps",
            "restarts": [p.name for _, p in restart_files(out)] if comm.rank == 0 else [],
        },
        "sinternet": __version__,
    }


def _real_mass(radii: np.ndarray) -> float:
    """Mass of a real copper sphere of the mean radius (for comparison with the scaling)."""
    r = float(np.mean(radii))
    return 4.0 / 3.0 * math.pi * r**3 * physics.COPPER_DENSITY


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
        now = stiffness(
            state["x"], state["radius"], state["mass"], state["ids"], material, cfg.run.amin
        )
        pred = stiffness(
            state["x"],
            state["radius"],
            state["mass"],
            state["ids"],
            material,
            cfg.run.amin,
            grow_for=max(0.0, cfg.run.tend - sim.time),
        )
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
