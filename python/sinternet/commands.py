"""The work of the ``sinternet`` subcommands (:mod:`sinternet.cli` parses the arguments).

One function ``cmd_NAME(args)`` per subcommand, given the parsed arguments and returning the
exit status; ``sinternet pipeline`` (pack, run, analyse, refine, draw) is here step by step.
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import os
import subprocess
import time
from pathlib import Path

from .errors import UserError
from .physics import COPPER

#: Default simulated time of ``sinternet pipeline`` (and ``make run``), s: the paper's Fig. 3b
#: is at 5e6 steps of dt = 1 s.
PIPELINE_TEND = 5.0e6
#: Dump frames of the pipeline run (5000 s apart at the default time: frames at 5000 and
#: 25000 s for Fig. 4).
PIPELINE_FRAMES = 1000
#: Restart files of an explicit pipeline run (shorter lead-ins for ``sinternet refine``).
PIPELINE_RESTARTS = 50


def cmd_pack(args) -> int:
    from . import packing

    t0 = time.perf_counter()
    area_fraction = args.area_fraction
    if args.n is not None and args.diameter is None and area_fraction is None:
        # N discs at the preset's own area fraction (its circle grows with sqrt(N)), as
        # sinternet pipeline --n does; --diameter keeps the circle instead
        area_fraction = pipeline_packing(args.preset, args.n)["area_fraction"]
    pk = packing.pack_from_options(
        args.preset,
        n=args.n,
        radius=args.radius,
        diameter=args.diameter,
        area_fraction=area_fraction,
        seed=args.seed,
        h0=args.h0,
        polydispersity=args.polydispersity,
        h0_spread=args.h0_spread,
    )
    out = Path(args.output)
    if out.parent and not out.parent.exists():
        out.parent.mkdir(parents=True, exist_ok=True)
    packing.write_data(pk, out)
    meta = out.with_suffix(".json")
    packing.write_metadata(pk, meta)
    for line in packing.summary_lines(pk):
        print(line)
    print(f"wrote {out} and {meta} ({time.perf_counter() - t0:.2f} s)")
    return 0


def cmd_run(args) -> int:
    from . import driver

    if args.resume:
        if args.config or args.output or args.force:
            raise UserError("sinternet run --resume DIR takes no config, --output or --force")
        driver.resume(args.resume, quiet=args.quiet, tend=args.tend)
        return 0
    if not args.config or not args.output:
        raise UserError("sinternet run: give CONFIG.toml and --output DIR (or --resume DIR)")
    if args.tend is not None:
        raise UserError("sinternet run: --tend goes with --resume; set run.tend in the config")
    driver.run_file(args.config, args.output, quiet=args.quiet, force=args.force)
    return 0


def cmd_analyze(args) -> int:
    try:
        from .analyze import analyze_run
    except ImportError as exc:
        raise UserError(f"the post-processor is not available: {exc}") from None
    if not Path(args.run_dir).is_dir():
        raise UserError(f"run directory not found: {args.run_dir}")
    analyze_run(
        args.run_dir,
        args.output,
        high_factor=args.high_factor,
        every=args.every,
        progress=not args.quiet,
    )
    return 0


def pipeline_packing(preset: str = "paper500", n: int | None = None) -> dict:
    """The overrides of ``packing.make_preset`` for ``sinternet pipeline --n N``: N discs at the
    preset's own area fraction (its circle scaled by sqrt(N / N_preset)); {} for the preset."""
    from .packing import PRESETS

    if n is None:
        return {}
    p = PRESETS[preset]
    fraction = p["n"] * p["radius"] ** 2 / (0.5 * p["circle_diameter"]) ** 2
    return {"n": int(n), "area_fraction": fraction}


#: Layers above this many discs get the note on --od-events implicit.
LARGE_LAYER = 2000


def pipeline_config(
    tend: float,
    frames: int,
    preset: str = "paper500",
    seed: int = 0,
    integrator: str = "explicit",
    n: int | None = None,
    od_events: str = "step",
    od_tol: float | None = None,
    od_precond: str = "globalmass",
) -> str:
    """The TOML config that ``sinternet pipeline`` runs (the paper's case otherwise; ``n``: a
    layer of n discs at the preset's area fraction; ``od_events``, ``od_tol``,
    ``od_precond``: run.od_events, run.od_tol and run.od_precond of the overdamped
    integrator, "step", the config's default and "globalmass" unless given)."""
    layer = "the paper's layer" if n is None else f"a layer of {int(n)} discs"
    size = (
        ""
        if n is None
        else f", n {int(n)} (area fraction {pipeline_packing(preset, n)['area_fraction']:.4g})"
    )
    return (
        f"# sinternet pipeline: {layer} (Wang & Chen), {integrator}, dt = 1 s\n"
        "[packing]\n"
        'data = "packing.data"\n'
        "\n[material]\n"
        f"temperature = {COPPER.temperature!r}\n"
        f"eta = {COPPER.eta!r}\n"
        "\n[run]\n"
        f'integrator = "{integrator}"\n'
        "dt = 1.0\n"
        f"tend = {float(tend)!r}\n"
        'mass = "auto"\n'
        f"frames = {int(frames)}\n"
        + (f'od_events = "{od_events}"\n' if integrator == "overdamped" else "")
        + (f"od_tol = {float(od_tol)!r}\n" if integrator == "overdamped" and od_tol else "")
        + (
            f'od_precond = "{od_precond}"\n'
            if integrator == "overdamped" and od_precond != "globalmass"
            else ""
        )
        + (
            f"restart_every = {max(int(tend) // PIPELINE_RESTARTS, 1)}\n"
            if integrator == "explicit"
            else ""
        )
        + f"# packing: preset {preset}, seed {seed}{size} (written by the pipeline's pack step)\n"
    )


def cmd_pipeline(args) -> int:
    if args.od_tol is not None and args.integrator != "overdamped":
        raise UserError("sinternet pipeline: --od-tol goes with --integrator overdamped")
    if args.od_precond != "globalmass" and args.integrator != "overdamped":
        raise UserError("sinternet pipeline: --od-precond goes with --integrator overdamped")
    out = Path(args.output).resolve()
    out.mkdir(parents=True, exist_ok=True)
    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, flush=True))
    t_start = time.perf_counter()
    text = pipeline_config(
        args.tend,
        args.frames,
        args.preset,
        args.seed,
        args.integrator,
        args.n,
        args.od_events,
        args.od_tol,
        args.od_precond,
    )
    if (
        args.integrator == "overdamped"
        and args.n is not None
        and args.n > LARGE_LAYER
        and args.od_events != "implicit"
    ):
        say(
            f"sinternet: note: on {args.n} discs every new neck and closing gap limits the "
            "global step; --od-events implicit solves them inside the step, in far fewer steps "
            "(doc/fix_sinter_overdamped.md)"
        )
    pack_key = {"preset": args.preset, "seed": args.seed}
    if args.n is not None:
        pack_key["n"] = args.n
    summary_path = out / "summary.json"
    action = _pipeline_action(args, out, text, pack_key)
    _pipeline_pack(args, out, action, text, pack_key, say)  # 1. pack
    _pipeline_run(args, out, action, say)  # 2. run on --np ranks
    h5 = _pipeline_analyze(args, out, action, say)  # 3. analyse

    # 4. dense re-runs around events (Fig. 7/8), from the run's restart files
    events = None
    index = out / "events" / "index.json"
    if args.no_refine:
        say("[4/4] refine: skipped (--no-refine)")
    elif _newer(index, h5) and "wall_time" in json.loads(index.read_text()):
        events = out / "events"
        say(f"[4/4] refine: reusing {index}")
    else:
        from .refine import refine_events

        say(f"[4/4] refine: dense re-runs around force-network events on {args.np} rank(s)")
        res = refine_events(out, top=2, np=args.np, quiet=args.quiet)
        events = out / "events"
        say(f"  {len(res.get('events', []))} events refined in {res['wall_time']:.0f} s")

    # then the claim measures and figures (they read the refined windows too)
    t5 = time.perf_counter()
    done = out / "figures" / "run_summary.json"
    if (
        _newer(done, h5)
        and (events is None or _newer(done, index))
        and '"measures"' in done.read_text()
    ):
        figures = done.parent
        say(f"  figures: reusing {figures}")
    else:
        say("  figures and claim measures (Fig. 3-9)")
        figures = _pipeline_figures(out, h5, say)
        say(f"  done in {time.perf_counter() - t5:.0f} s")

    summary = json.loads(summary_path.read_text())
    print(
        f"pipeline done in {time.perf_counter() - t_start:.0f} s: {summary['steps']} steps "
        f"(t = {summary['simulated_time']:.3g} s, mass {summary['mass']:.3g} kg) on "
        f"{summary['ranks']} ranks at {summary['steps_per_second'] or 0:,.0f} steps/s"
    )
    print(
        f"  run directory  {out}  (atoms.dump, contacts.dump, thermo.dat, log.lammps, summary.json)"
    )
    print(f"  networks       {h5}")
    if figures:
        print(f"  figures        {figures}")
    if events is not None:
        print(f"  events         {events}  (Fig. 7/8: fig7_*.png, fig8_*.png)")
    return 0


def _pipeline_action(args, out: Path, text: str, pack_key: dict) -> str:
    """What the pipeline does with the run in ``out``: "fresh" (pack and run), "reuse" (this
    very run is finished) or "resume" (this very run was interrupted after a restart file)."""
    input_path = out / "input.toml"
    summary_path = out / "summary.json"
    same = (
        input_path.exists()
        and input_path.read_text() == text
        and (out / "packing.data").exists()
        and _pack_key(out) == pack_key
    )
    status = None
    if same and summary_path.exists():
        status = json.loads(summary_path.read_text()).get("status")
    action = "fresh"
    if same and not args.fresh:
        if status == "complete":
            action = "reuse"
        elif (out / "progress.json").exists() and any(
            p.name.startswith("restart.") for p in out.iterdir()
        ):
            action = "resume"
    return action


def _pipeline_pack(args, out: Path, action: str, text: str, pack_key: dict, say) -> None:
    """Step 1 of the pipeline: the packing and the run's config (kept unless fresh)."""
    from . import packing

    if action == "fresh":
        say(f"[1/4] pack: preset {args.preset}, seed {args.seed}")
        pk = packing.make_preset(
            args.preset, seed=args.seed, **pipeline_packing(args.preset, args.n)
        )
        packing.write_data(pk, out / "packing.data")
        meta = packing.write_metadata(pk, out / "packing.json")
        (out / "pack.json").write_text(json.dumps(pack_key) + "\n")
        for line in packing.summary_lines(pk):
            say("  " + line)
        (out / "input.toml").write_text(text)
        del meta
    else:
        say(f"[1/4] pack: reusing {out / 'packing.data'}")


def _pipeline_run(args, out: Path, action: str, say) -> None:
    """Step 2 of the pipeline: the run on --np ranks (a subprocess under mpiexec)."""
    from .lammps_env import executable, mpiexec_command, subprocess_env

    sinternet = executable("sinternet")
    if action == "reuse":
        say(f"[2/4] run: reusing the finished run in {out} (--fresh to redo it)")
        return
    if action == "resume":
        cmd = mpiexec_command(args.np) + [sinternet, "run", "--resume", str(out)]
        say(f"[2/4] run: resuming the interrupted run in {out}")
    else:
        cmd = mpiexec_command(args.np) + [
            sinternet,
            "run",
            str(out / "input.toml"),
            "--output",
            str(out),
            "--force",
        ]
        say(f"[2/4] run: {' '.join(cmd)}")
    if args.quiet:
        cmd.append("--quiet")
    rc = subprocess.call(cmd, env=subprocess_env())
    if rc != 0:
        raise UserError(f"the run failed (exit status {rc}); its files are in {out}")


def _pipeline_analyze(args, out: Path, action: str, say) -> Path:
    """Step 3 of the pipeline: the networks, reused when newer than the finished run."""
    h5 = out / "network.h5"
    if action == "reuse" and _newer(h5, out / "summary.json"):
        say(f"[3/4] analyze: reusing {h5}")
    else:
        say(f"[3/4] analyze: {h5}")
        try:
            from .analyze import analyze_run
        except ImportError as exc:
            raise UserError(f"the post-processor is not available: {exc}") from None
        a = analyze_run(out, h5, progress=not args.quiet)
        say(f"  {a['frames']} frames in {a['seconds']:.0f} s")
    return h5


def _newer(path: Path, than: Path) -> bool:
    """``path`` exists and was written after ``than`` (a finished part to reuse)."""
    return path.is_file() and than.is_file() and path.stat().st_mtime >= than.stat().st_mtime


def _pack_key(out: Path):
    try:
        return json.loads((out / "pack.json").read_text())
    except (OSError, ValueError):
        return None


#: The studies (paper figures, claims, benchmarks tables) are a package of their own, installed
#: beside the core package by ``make setup`` (``pip install ./workflows``).
STUDIES_MISSING = (
    "the studies package (sinternet_studies) is not installed: run "
    "'pip install --no-build-isolation ./workflows' in the repository (make setup does)"
)


def _studies():
    """The studies package, or None when it is not installed."""
    if importlib.util.find_spec("sinternet_studies") is None:
        return None
    return importlib.import_module("sinternet_studies")


def _pipeline_figures(out: Path, h5: Path, say) -> Path | None:
    """The paper's figures of a run, drawn by the studies package when it is installed."""
    studies = _studies()
    if studies is None:
        say(f"  (no figures: {STUDIES_MISSING})")
        return None
    folder = out / "figures"
    folder.mkdir(exist_ok=True)
    studies.pipeline_figures(h5, folder)
    return folder


def cmd_refine(args) -> int:
    size = next(
        (os.environ[k] for k in ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE") if k in os.environ), "1"
    )
    if size.isdigit() and int(size) > 1:
        raise UserError(
            "run 'sinternet refine' without mpiexec; --np N runs each window on N ranks"
        )
    from .refine import refine_events

    res = refine_events(
        args.run_dir,
        kinds=args.kinds,
        top=args.top,
        frames=args.frames,
        np=args.np,
        analysis=args.analysis,
        from_start=args.from_start,
        figures=not args.no_figures,
        quiet=args.quiet,
    )
    n = len(res["events"])
    print(f"refine done in {res['wall_time']:.0f} s: {n} event window(s) in {res['events_dir']}")
    for ev in res["events"]:
        print(
            f"  {ev['name']:14s} t = {ev['window_times'][0]:.6g}..{ev['window_times'][1]:.6g} s"
            f", {ev['dense_frames']} frames  {ev['dir']}"
        )
    if n:
        a = res["agreement"]
        print(
            f"  coarse frames reproduced to {a['dx_R']:.2g} R in positions and "
            f"{a['dN']:.2g} <|N_s|> in N_s ({res['integrator']} run)"
        )
    for path in res.get("figures", {}).get("figures", {}).values():
        print(f"  figure  {path}")
    print(f"  index   {res['index']}")
    return 0


def cmd_report(args) -> int:
    studies = _studies()
    if studies is None:
        raise UserError(f"sinternet report needs the studies: {STUDIES_MISSING}")
    return int(studies.main(args.args) or 0)
