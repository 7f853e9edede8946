"""The chunk loop of ``sinternet run`` and the run's summary (:mod:`sinternet.driver` starts
and resumes the runs).

Between ``run N upto`` chunks the loop reports progress on rank 0 and checks the state: the
blow-up of the layer, the inertia indicator and the explicit stability bound; at the end it
writes ``summary.json``.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__, physics
from .config import Config, RunConfig
from .errors import UserError
from .geometry import contact_pairs
from .rundir import CONFIG_NAME, PROGRESS_NAME, SUMMARY_NAME, restart_files, write_json_atomic
from .simulation import DATA_NAME, Simulation, lammps_message, root_call
from .stability import Stiffness, state_stiffness

#: Layers above this many discs get a line before the end-of-run solve check (it takes a while).
SLOW_CHECK = 8000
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
    move_limit = sim.move_limit
    fs = physics.sintering_force(float(np.mean(state["radius"])), material)
    adaptive = r.adaptive
    t_start = sim.time

    def finished() -> bool:
        # adaptive steps: the fix lands on tend and fix halt ends the run there
        return sim.time >= r.tend * (1.0 - 1e-12) if adaptive else step >= nsteps

    def fraction() -> float:
        return sim.time / r.tend if adaptive else step / nsteps

    _announce(r, comm, say, start_step)
    step = start_step
    last = {}
    last_print = -1.0
    while not finished():
        target = step + chunk if adaptive else min(nsteps, (step // chunk + 1) * chunk)
        try:
            sim.run_to(target)
        except Exception as exc:
            status, error = "blown up", f"LAMMPS stopped at step ~{sim.step}: {_stopped(exc, r)}"
            break
        step = sim.step
        state = sim.state()
        x, v, f = state["x"], state["v"], state["f"]
        if not (np.isfinite(x).all() and np.isfinite(v).all()):
            status, error = "blown up", f"non-finite positions or velocities at step {step}"
            break
        rg = _radius_of_gyration(x)
        # the step now (adaptive runs change it: a new contact snaps in fast over short steps)
        flies = _flies_apart(step, v, rg, sim.dt, rmin, info["rg0"], move_limit)
        if flies:
            status, error = "blown up", flies
            break
        st = state_stiffness(state, material, r.amin)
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
    ctx = _RunContext(cfg, out, info, sim, comm, stab_start, pred)
    outcome = _Outcome(status, error, last, inertia_series, warnings, wall, wall_before, start_step)
    summary = _summary(ctx, outcome)
    if status == "complete" and r.integrator == "overdamped" and r.od_check == "warn":
        _end_of_run_check(summary, last.get("state") or sim.state(), cfg, comm, out, say)
    _finish(summary, out, status, error, warnings, say, comm)
    return summary


def _end_of_run_check(summary: dict, state: dict, cfg: Config, comm, out: Path, say) -> None:
    """The final ``state``'s solve checked (``summary["solve_check"]``): a line when it is
    resolved, a warning of the summary when not, or when the check could not run."""
    r = cfg.run
    if summary["atoms"] > SLOW_CHECK:
        say("checking the final state's solve (a direct solve; 25 s at 32 000 discs)")
    check = summary["solve_check"] = _solve_check(state, cfg, comm)
    if check["resolved"]:
        say(
            f"final state's solve resolved at od_tol {r.od_tol:g}: it misses "
            f"{100 * check['missed']:.2g} % of a direct solve (sinternet check-solve {out})"
        )
    elif check["resolved"] is False:
        summary["warnings"].append(_unresolved_message(check, r.od_tol, out))
    else:
        summary["warnings"].append(
            f"the final state's solve could not be checked: {check['error']}"
        )


def _solve_check(state: dict, cfg: Config, comm) -> dict[str, Any]:
    """The final ``state``'s solve checked as ``sinternet check-solve`` checks it (on rank 0):
    :meth:`~sinternet.soft_modes.check.SolveCheck.as_dict`, or ``resolved`` None and the
    ``error`` that stopped the check."""

    def check() -> dict[str, Any]:
        from .soft_modes.check import check_state

        try:
            c = check_state(
                state["x"][:, :2],
                state["radius"],
                cfg.run.od_tol,
                cfg.material.material(),
                cfg.run.resolved_amin(),
                masses=state["mass"],
                precond=cfg.run.od_precond,
            )
        except UserError as exc:  # (no necks, a limit of the check): the run itself is fine
            return {"resolved": None, "error": str(exc)}
        out = c.as_dict()
        out["worst"] = [(int(state["ids"][k]), e, sh) for k, e, sh in c.worst]
        return out

    return root_call(comm, check)


def _unresolved_message(check: dict[str, Any], tol: float, out: Path) -> str:
    """The warning of a final state that the run's CG does not resolve."""
    see = f"see sinternet check-solve {out}"
    if check["flagged"] == 0:  # ordinary slow modes: the tol is loose for this layer
        return (
            f"at the final state CG at od_tol {tol:g} misses {100 * check['missed']:.3g} % of the "
            f"velocities' mass norm (more than 1 %; no disc off by more than the RMS speed): a "
            f"tighter run.od_tol resolves it; {see}"
        )
    return (
        f"at the final state CG at od_tol {tol:g} leaves near-mechanisms unresolved: it misses "
        f"{100 * check['missed']:.3g} % of the velocities' mass norm, {check['flagged']} discs are "
        f"off by more than the RMS speed (worst: atom {check['worst'][0][0]}); those discs' paths "
        "are not converged: run.od_tol = 1e-8 (sinternet pipeline --od-tol 1e-8, make run "
        "OD_TOL=1e-8) resolves them, measured up to 8 000 discs, and "
        'run.od_precond = "factor" (--od-precond factor, OD_PRECOND=factor) makes that '
        f"about as cheap as od_tol 1e-5; {see}"
    )


def _stopped(exc: Exception, r: RunConfig) -> str:
    """Why LAMMPS stopped a chunk (the blow-up guard of in.sinter explained, per integrator)."""
    msg = lammps_message(exc)
    if "Fix halt condition for fix-id guard" not in msg:
        return msg
    if r.integrator == "overdamped":
        return (
            "the blow-up guard of in.sinter fired (a particle moved more than the neighbor "
            "skin in one step, the layer flew apart or particles were lost): the overdamped "
            "steps lost their accuracy; lower run.od_adaptive (e.g. 0.05) or run.od_tol"
        )
    return (
        "the blow-up guard of in.sinter fired (a particle moved more than 0.1 R "
        "in one step, the layer flew apart or particles were lost): explicit "
        "integration is unstable; use a larger run.mass or a smaller dt"
    )


def _announce(r, comm, say, start_step: int) -> None:
    """The first line of a run: what runs, on how many ranks, with which dumps."""
    nsteps = r.nsteps
    if r.adaptive:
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


def _flies_apart(
    step: int, v: np.ndarray, rg: float, dt_now: float, rmin: float, rg0: float, limit: float
):
    """The blow-up of the layer (a particle moving more than ``limit`` in a step: 0.1 R
    explicit, the skin overdamped; the radius of gyration doubled) as the error message, or
    None."""
    vmax = float(np.sqrt((v[:, :2] ** 2).sum(axis=1)).max())
    if vmax * dt_now > limit or rg > 2.0 * rg0:
        return (
            f"the layer flies apart at step {step} (max |v| dt = "
            f"{vmax * dt_now / rmin:.3g} R, limit {limit / rmin:.3g} R; Rg/Rg0 = "
            f"{rg / rg0:.3g}, limit 2)"
        )
    return None


def _finish(summary: dict, out: Path, status: str, error, warnings: list, say, comm) -> None:
    """Write the summary of a run and print its last lines (or raise its error)."""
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


@dataclass(frozen=True)
class _RunContext:
    """What a run's summary describes: the run, its directory and its start."""

    cfg: Config
    out: Path
    info: dict
    sim: Simulation
    comm: Any
    stab_start: Stiffness
    pred: Stiffness


@dataclass(frozen=True)
class _Outcome:
    """How the chunk loop ended: status, error, the last checks and the wall time."""

    status: str
    error: str | None
    last: dict
    inertia_series: list
    warnings: list
    wall: float
    wall_before: float
    start_step: int


def _summary_head(ctx: _RunContext, res: _Outcome) -> dict[str, Any]:
    """The fields of every summary, also of a run whose end state is lost."""
    r = ctx.cfg.run
    return {
        "status": res.status,
        "error": res.error,
        "steps": ctx.sim.step,
        "nsteps": r.nsteps,
        "simulated_time": ctx.sim.time,
        "tend": r.tend,
        "dt": r.dt,
        "integrator": r.integrator,
        "wall_time": res.wall,
        "wall_time_total": res.wall_before + res.wall,
    }


def _summary(ctx: _RunContext, res: _Outcome) -> dict[str, Any]:
    """The summary of a run (``summary.json``)."""
    cfg, sim, info, comm = ctx.cfg, ctx.sim, ctx.info, ctx.comm
    r = cfg.run
    step = sim.step
    state = res.last.get("state")
    if state is None:
        try:
            state = sim.state()
        except Exception:  # atoms lost in a blow-up: no end state to describe
            state = None
    pairs0 = {tuple(p) for p in info["initial_pairs"]}
    if state is None or not np.isfinite(state["x"]).all():
        return _summary_lost(ctx, res)
    x, radii = state["x"], state["radius"]
    pairs_end = _pairs_set(x, radii)
    rg = _radius_of_gyration(x)
    st_end = res.last.get("stiffness") or state_stiffness(state, cfg.material.material(), r.amin)
    inertia_end = res.last.get("inertia")
    series = res.inertia_series
    qs_after, warnings = _inertia_warnings(series, inertia_end, sim.time, res.warnings)
    if r.adaptive:  # the dumps go by simulated time: one every tend / frames, from t = 0
        frames = min(r.frames, int(sim.time / r.tend * r.frames * (1 + 1e-9))) + 1
    else:
        frames = r.dump_every and (step // r.dump_every + 1)
    return {
        **_summary_head(ctx, res),
        "steps_per_second": (step - res.start_step) / res.wall if res.wall > 0 else None,
        "ranks": comm.size,
        "atoms": info["n_atoms"],
        "mass": float(state["mass"][0]),
        "mass_mode": info.get("mass_mode", "given"),
        "real_mass": _real_mass(radii),
        "stability": {
            "start": ctx.stab_start.as_dict(),
            "predicted_end": ctx.pred.as_dict(),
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
            "max": max((v for _, v in series), default=None),
            "quasi_static_after": qs_after,
            "series": [[t, v] for t, v in series],
        },
        "kinetic_energy": res.last.get("ke"),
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
            "restarts": [p.name for _, p in restart_files(ctx.out)] if comm.rank == 0 else [],
        },
        "sinternet": __version__,
    }


def _summary_lost(ctx: _RunContext, res: _Outcome) -> dict[str, Any]:
    """The summary of a run whose end state is lost (atoms lost or non-finite in a blow-up)."""
    info = ctx.info
    return {
        **_summary_head(ctx, res),
        "ranks": ctx.comm.size,
        "atoms": info["n_atoms"],
        "mass_mode": info.get("mass_mode", "given"),
        "stability": {"start": ctx.stab_start.as_dict(), "predicted_end": ctx.pred.as_dict()},
        "contacts": {"start": len({tuple(p) for p in info["initial_pairs"]})},
        "warnings": list(res.warnings),
        "resumed_from": info.get("resumed_from", []),
        "sinternet": __version__,
    }


def _inertia_warnings(
    inertia_series: list, inertia_end: float | None, sim_time: float, warnings: list
) -> tuple[float | None, list[str]]:
    """The last time the inertia indicator was above :data:`INERTIA_WARN` (None if never) and
    the warnings with those about inertia added."""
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
        elif qs_after > 0.1 * sim_time:
            warnings.append(
                f"inertia was not negligible until t = {qs_after:.3g} s "
                f"({100 * qs_after / max(sim_time, 1e-300):.0f} % of the run): max "
                "net force above 0.1 F_s; a smaller mass (or dt) shortens it"
            )
    return qs_after, warnings


def _real_mass(radii: np.ndarray) -> float:
    """Mass of a real copper sphere of the mean radius (for comparison with the scaling)."""
    r = float(np.mean(radii))
    return 4.0 / 3.0 * math.pi * r**3 * physics.COPPER_DENSITY
