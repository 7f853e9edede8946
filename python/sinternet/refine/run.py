"""The whole ``sinternet refine`` pass: find the events, re-run, analyse, compare, draw."""

from __future__ import annotations

import json
import math
import os
import time as _time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from sinternet import driver
from sinternet.errors import UserError
from sinternet.refine.common import (
    DEFAULT_FRAMES,
    DEFAULT_TOP,
    EVENTS_DIR,
    INDEX_NAME,
    KINDS,
    WINDOW_NAME,
    find_analysis,
    json_ready,
)
from sinternet.refine.compare import compare_with_coarse
from sinternet.refine.events import CoarseAnalysis, Event, check_kinds, find_events
from sinternet.refine.figures import event_figures
from sinternet.refine.reruns import choose_start, rerun_window, run_config


def _say(quiet: bool) -> Callable[[str], None]:
    return (lambda msg: None) if quiet else (lambda msg: print(msg, flush=True))


def _event_line(ev: Event) -> str:
    d = ev.details
    w = f"window t = {ev.window_times[0]:.4g}..{ev.window_times[1]:.4g} s"
    if ev.kind == "new_high":
        a, b = ev.contacts[0]
        what = "new contact" if d.get("new_contact") else "crossing"
        return (
            f"{ev.name:14s} frame {ev.frame} (t = {ev.time:.4g} s): contact {a}-{b} "
            f"({what}), N_s/<|N_s|> = {d['N_norm']:.3g}, {d['distance_to_earlier_high_R']:.1f}"
            f" R from the earlier high forces; {w}"
        )
    return (
        f"{ev.name:14s} frame {ev.frame} (t = {ev.time:.4g} s): chain track {d['track']}, "
        f"{d['size']} particles (peak {d['peak_size']}), {d['lifetime_frames']} frames, "
        f"forces -{100 * d['drop']:.0f} %, {100 * d['still_high_after']:.0f} % still high "
        f"after; {w}"
    )


def _say_events(say, kinds: Sequence[str], events: dict[str, list[Event]]) -> None:
    """One line per event found, by kind ("none found" for a kind without one)."""
    for kind in kinds:
        if not events[kind]:
            say(f"  {kind}: none found")
        for ev in events[kind]:
            say("  " + _event_line(ev))


def _check_sizes(frames: int, ranks: int) -> None:
    """UserError for a bad ``--frames`` (an integer >= 3) or ``--np`` (>= 1)."""
    if int(frames) != frames or frames < 3:
        raise UserError(
            f"--frames must be an integer >= 3 (denser than the 2 coarse intervals "
            f"of a window), not {frames}"
        )
    if ranks < 1:
        raise UserError(f"--np must be >= 1, not {ranks}")


def refine_events(
    run_dir: str | os.PathLike,
    kinds: Sequence[str] = KINDS,
    top: int = DEFAULT_TOP,
    frames: int = DEFAULT_FRAMES,
    np: int = 1,
    *,
    analysis: str | os.PathLike | None = None,
    from_start: bool = False,
    figures: bool = True,
    quiet: bool = True,
    min_lifetime: int = 2,
    decay_fraction: float = 0.5,
) -> dict[str, Any]:
    """Find the events of an analysed run, re-run a dense window around each, analyse and draw.

    Parameters
    ----------
    run_dir : path
        A finished run of ``sinternet run`` (config.toml, dumps, restart files) with its
        analysis HDF5 (``network.h5``).
    kinds : sequence of str
        Event kinds (:data:`KINDS`).
    top : int
        Events per kind.
    frames : int
        Dense frame intervals per window (the window spans two coarse intervals).
    np : int
        MPI ranks of each re-run.
    analysis : path, optional
        The analysis HDF5 (default ``RUN_DIR/network.h5`` or ``analysis.h5``).
    from_start : bool
        Re-run from ``packing.data`` when the run has no restart file.
    figures : bool
        Draw the figures (:func:`event_figures`).
    quiet : bool
        No progress lines.
    min_lifetime, decay_fraction
        See :func:`find_events`.

    Returns
    -------
    dict
        ``run_dir``, ``analysis``, ``events_dir``, ``index`` (the JSON file), ``events`` (one
        dict per event: the :class:`Event` fields, ``dir``, ``h5``, ``rerun`` (see
        :func:`rerun_window`), ``dense_frames``, ``agreement`` (see :func:`compare_with_coarse`)),
        ``agreement`` (maxima over the events), ``figures`` (see :func:`event_figures`),
        ``wall_time``.

    Raises
    ------
    UserError
        No config, analysis or restart files (naming the fix), bad arguments, a failed re-run.
    """
    ranks = int(np)  # ``np`` is the rank count here (numpy is not used in this function)
    t_wall = _time.perf_counter()
    say = _say(quiet)
    run_dir = Path(run_dir).resolve()
    if not run_dir.is_dir():
        raise UserError(f"run directory not found: {run_dir}")
    kinds = check_kinds(kinds)
    _check_sizes(frames, ranks)
    cfg = run_config(run_dir)
    h5 = find_analysis(run_dir, analysis)
    if not driver.restart_files(run_dir) and not from_start:
        choose_start(run_dir, 0, False)  # raises the one-line error naming the fix
    events = find_events(h5, kinds, top, min_lifetime=min_lifetime, decay_fraction=decay_fraction)
    with CoarseAnalysis(h5) as a:
        coarse_steps, coarse_times = a.step.tolist(), a.time.tolist()
        n_frames, high_factor = a.n, a.high_factor
    say(
        f"events in {h5} ({n_frames} frames, high force > {high_factor:g} <|N_s|>, "
        f"{cfg.run.integrator} run):"
    )
    _say_events(say, kinds, events)
    edir = run_dir / EVENTS_DIR
    edir.mkdir(exist_ok=True)
    out_events: list[dict[str, Any]] = []
    n_all = sum(len(v) for v in events.values())
    if n_all:
        say(f"re-running {n_all} window(s), {frames} dense intervals each, on {ranks} rank(s):")
    for kind in kinds:
        for ev in events[kind]:
            out_events.append(
                _refine_window(
                    ev,
                    run_dir,
                    edir,
                    h5,
                    frames,
                    ranks,
                    from_start,
                    coarse_steps,
                    coarse_times,
                    high_factor,
                    say,
                )
            )
    result: dict[str, Any] = {
        "run_dir": str(run_dir),
        "analysis": str(h5),
        "events_dir": str(edir),
        "index": str(edir / INDEX_NAME),
        "integrator": cfg.run.integrator,
        "high_factor": high_factor,
        "frames": int(frames),
        "ranks": ranks,
        "kinds": list(kinds),
        "top": int(top),
        "events": out_events,
        "agreement": {
            name: _nanmax([e["agreement"][name] for e in out_events])
            for name in ("dx_R", "dx_window", "dN", "df", "dt")
        },
    }
    _write_index(result, run_dir, h5, edir, figures, t_wall, say)
    return result


def _write_index(
    result: dict, run_dir: Path, h5: Path, edir: Path, figures: bool, t_wall: float, say
) -> None:
    """Write the events index, then draw the figures (if asked) and write it again with them
    and the wall time."""
    out_events = result["events"]
    (edir / INDEX_NAME).write_text(json.dumps(json_ready(result), indent=1) + "\n")
    if figures and out_events:
        result["figures"] = event_figures(
            result["run_dir"], out_events, analysis=result["analysis"]
        )
        for fig in result["figures"]["figures"].values():
            say(f"  figure {fig}")
    result["wall_time"] = _time.perf_counter() - t_wall
    (edir / INDEX_NAME).write_text(json.dumps(json_ready(result), indent=1) + "\n")
    say(f"index: {edir / INDEX_NAME}")


def _refine_window(
    ev: Event,
    run_dir: Path,
    edir: Path,
    h5: Path,
    frames: int,
    ranks: int,
    from_start: bool,
    coarse_steps: list,
    coarse_times: list,
    high_factor: float,
    say,
) -> dict[str, Any]:
    """Re-run, analyse and compare the dense window of one event; its record (also written to
    the window's folder)."""
    from sinternet.analyze import analyze_run

    wdir = edir / ev.name
    info = rerun_window(
        run_dir,
        wdir,
        ev.window_steps,
        ev.window_times,
        frames,
        ranks,
        from_start=from_start,
        coarse_steps=coarse_steps,
        coarse_times=coarse_times,
    )
    summ = analyze_run(wdir, wdir / "network.h5", high_factor=high_factor, progress=False)
    agree = compare_with_coarse(run_dir, wdir, ev.window_steps, info["start_step"], info["mode"])
    rec = ev.as_dict()
    rec.update(
        {
            "dir": str(wdir),
            "h5": str(wdir / "network.h5"),
            "rerun": info,
            "analysis": str(h5),
            "dense_frames": int(summ["frames"]),
            "coarse_frames": int(ev.window_frames[1] - ev.window_frames[0] + 1),
            "agreement": agree,
        }
    )
    (wdir / WINDOW_NAME).write_text(json.dumps(json_ready(rec), indent=1) + "\n")
    say(
        f"  {ev.name}: {info['start']} (lead-in {info['lead_in_steps']} steps) -> "
        f"{summ['frames']} frames in t = {ev.window_times[0]:.4g}..{ev.window_times[1]:.4g}"
        f" s ({info['wall_time']:.2f} s); vs the coarse frames: positions "
        f"{agree['dx_R']:.2g} R, N_s {agree['dN']:.2g} <|N_s|>"
    )
    return rec


def _nanmax(values: Sequence[float]) -> float:
    vals = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    return max(vals) if vals else math.nan
