"""The ``sinternet`` command: argument parsing only (the work is in the modules it calls).

Subcommands::

    sinternet pack [--preset paper500|random50|regular50] [--n N] [--radius R]
                   [--diameter D | --area-fraction PHI] [--seed S] [--h0 H] [--polydispersity P]
                   [--h0-spread S] --output FILE.data
    sinternet run CONFIG.toml --output DIR [--quiet] [--force]
    sinternet run --resume DIR [--tend T] [--quiet]
    sinternet analyze RUN_DIR --output FILE.h5 [--high-factor F] [--every N] [--quiet]
    sinternet pipeline --output DIR [--np 2] [--tend T] [--seed S] [--fresh] [--quiet]
    sinternet refine RUN_DIR [--top K] [--frames N] [--np N] [--kinds ...] [--quiet]
    sinternet report ...           (the studies, sinternet_studies, when installed)

Every :class:`~sinternet.errors.UserError` is printed as one line ``sinternet: error: ...``
and the command exits with status 2, without a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import json
import os
import subprocess
import sys
import time
import warnings
from collections.abc import Sequence
from pathlib import Path

from . import __version__
from .errors import UserError

#: Default simulated time of ``sinternet pipeline`` (and ``make run``), s: the paper's Fig. 3b
#: is at 5e6 steps of dt = 1 s.
PIPELINE_TEND = 5.0e6
#: Dump frames of the pipeline run (5000 s apart at the default time: frames at 5000 and
#: 25000 s for Fig. 4).
PIPELINE_FRAMES = 1000
#: Restart files of an explicit pipeline run (shorter lead-ins for ``sinternet refine``).
PIPELINE_RESTARTS = 50


def _rank() -> int:
    """MPI rank from the launcher's environment (no MPI import needed to print errors once)."""
    for key in ("PMI_RANK", "OMPI_COMM_WORLD_RANK", "PMIX_RANK"):
        if key in os.environ:
            try:
                return int(os.environ[key])
            except ValueError:
                pass
    return 0


class _Formatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    pass


class _Parser(argparse.ArgumentParser):
    """argparse whose usage errors are UserErrors (one line, exit 2)."""

    def error(self, message):  # noqa: D401 - argparse API
        raise UserError(f"{self.prog}: {message}")


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be positive: {text!r}")
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1: {text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``sinternet`` (exposed for the docs and the tests)."""
    p = _Parser(
        prog="sinternet",
        formatter_class=_Formatter,
        description="DEM of solid-state sintering of copper discs (LAMMPS pair style "
        "sinter/coble), read as contact and force networks (Wang & Chen).",
    )
    p.add_argument("--version", action="version", version=f"sinternet {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    pk = sub.add_parser(
        "pack",
        formatter_class=_Formatter,
        help="make a packing (data file)",
        description="Make a packing of discs and write it as a LAMMPS data file "
        "(atom_style sphere, SI) plus FILE.json metadata. Unset options take the "
        "preset's values (paper500: 500 discs, R = 127 um, circle 6.35 mm; "
        "random50/regular50: 50 discs, R = 40 um, circle 640 um).",
    )
    pk.add_argument(
        "--preset",
        choices=("paper500", "random50", "regular50"),
        default="paper500",
        help="packing preset",
    )
    pk.add_argument("--n", type=_positive_int, default=None, help="number of discs")
    pk.add_argument("--radius", type=_positive_float, default=None, help="disc radius, m")
    g = pk.add_mutually_exclusive_group()
    g.add_argument(
        "--diameter",
        type=_positive_float,
        default=None,
        help="diameter of the circle that bounds the discs, m",
    )
    g.add_argument(
        "--area-fraction",
        type=_positive_float,
        default=None,
        help="area fraction (replaces the circle diameter)",
    )
    pk.add_argument("--seed", type=int, default=0, help="seed of the random packing")
    pk.add_argument(
        "--h0",
        type=_positive_float,
        default=None,
        help="initial overlap h0/R of a contact (preset default 1e-3)",
    )
    pk.add_argument(
        "--polydispersity",
        type=float,
        default=None,
        help="relative standard deviation of the radii (0 = equal discs)",
    )
    pk.add_argument(
        "--h0-spread",
        type=float,
        default=None,
        metavar="S",
        help="spread of the initial necks (random presets): S >= 1 is the ratio of "
        "the largest to the smallest initial overlap, drawn log-uniformly in "
        "[h0/sqrt(S), h0 sqrt(S)] (default: every neck h0)",
    )
    pk.add_argument("--output", "-o", required=True, help="data file to write (FILE.data)")

    rn = sub.add_parser(
        "run",
        formatter_class=_Formatter,
        help="run a config (or resume)",
        description="Run a TOML config (see sinternet.config; inputs/paper500.toml "
        "is a commented example) into a run directory, through LAMMPS. Under "
        "'mpiexec -n N sinternet run ...' the work is split over N ranks. "
        "'--resume DIR' continues a killed run from its last restart file.",
    )
    rn.add_argument("config", nargs="?", help="TOML run config")
    rn.add_argument("--output", "-o", help="run directory to write")
    rn.add_argument("--resume", metavar="DIR", help="continue the run in DIR from its last restart")
    rn.add_argument(
        "--tend",
        type=_positive_float,
        default=None,
        help="with --resume: a later end time, s (extends the run)",
    )
    rn.add_argument("--force", action="store_true", help="replace a run already in --output")
    rn.add_argument("--quiet", "-q", action="store_true", help="no progress lines")

    an = sub.add_parser(
        "analyze",
        formatter_class=_Formatter,
        help="contact and force networks of a run -> HDF5",
        description="Read a run directory's dumps and write the contact/force "
        "networks (polygons, pores, force chains, events) to HDF5.",
    )
    an.add_argument("run_dir", help="run directory (atoms.dump, contacts.dump)")
    an.add_argument("--output", "-o", required=True, help="HDF5 file to write")
    an.add_argument(
        "--high-factor",
        type=_positive_float,
        default=1.0,
        help="a high force is above this factor times the mean |N_s| of the frame",
    )
    an.add_argument("--every", type=_positive_int, default=1, help="analyse every N-th frame")
    an.add_argument("--quiet", "-q", action="store_true", help="no progress bar")

    pl = sub.add_parser(
        "pipeline",
        formatter_class=_Formatter,
        help="pack, run and analyse the paper's 500-disc layer (make run)",
        description="The main job: pack the paper's 500-particle layer, sinter "
        "it on --np MPI ranks (explicit DEM, dt = 1 s, automatic mass scaling), "
        "analyse it to DIR/network.h5 and draw the figures if sinternet_studies "
        "can. Everything goes to DIR.",
    )
    pl.add_argument("--output", "-o", required=True, help="output folder")
    pl.add_argument("--np", type=_positive_int, default=2, help="MPI ranks of the run")
    pl.add_argument(
        "--tend", type=_positive_float, default=PIPELINE_TEND, help="simulated time, s (dt = 1 s)"
    )
    pl.add_argument("--frames", type=_positive_int, default=PIPELINE_FRAMES, help="dump frames")
    pl.add_argument(
        "--preset",
        choices=("paper500", "random50", "regular50"),
        default="paper500",
        help="packing preset",
    )
    pl.add_argument("--seed", type=int, default=0, help="seed of the packing")
    pl.add_argument(
        "--n",
        type=_positive_int,
        default=None,
        help="number of discs: a layer of N discs at the preset's area fraction "
        "(paper500: 0.80; the circle grows with sqrt(N)); default the preset's",
    )
    pl.add_argument(
        "--integrator",
        choices=("explicit", "overdamped"),
        default="explicit",
        help="explicit DEM with mass scaling (the paper's method) or the "
        "inertia-free fix sinter/overdamped (adaptive steps)",
    )
    pl.add_argument(
        "--fresh",
        action="store_true",
        help="start over even if DIR holds this very run, finished or resumable",
    )
    pl.add_argument(
        "--no-refine",
        action="store_true",
        help="skip the dense re-runs around force-network events (Fig. 7/8)",
    )
    pl.add_argument("--quiet", "-q", action="store_true", help="less output")

    rf = sub.add_parser(
        "refine",
        formatter_class=_Formatter,
        help="dense re-runs around force-network events (Fig. 7/8)",
        description="Find the new high forces (Fig. 7) and the decaying "
        "high-force chains (Fig. 8) of a finished, analysed run, re-run a window "
        "of two coarse frame intervals around each from the last restart file "
        "before it with dense dumps (the run's own in.sinter and settings), "
        "analyse each window and draw the figures, all into RUN_DIR/events/ "
        "(see sinternet.refine).",
    )
    rf.add_argument(
        "run_dir",
        help="run directory of sinternet run (config.toml, dumps, restart files, network.h5)",
    )
    rf.add_argument("--top", type=_positive_int, default=3, help="events of each kind")
    rf.add_argument(
        "--frames", type=_positive_int, default=30, help="dense frame intervals per window"
    )
    rf.add_argument("--np", type=_positive_int, default=1, help="MPI ranks of each re-run")
    rf.add_argument(
        "--kinds",
        default="new_high,chain_decay",
        help="event kinds, comma-separated (new_high, chain_decay)",
    )
    rf.add_argument(
        "--analysis", default=None, help="analysis HDF5 of the run (default RUN_DIR/network.h5)"
    )
    rf.add_argument(
        "--from-start",
        action="store_true",
        help="re-run from packing.data when the run has no restart file",
    )
    rf.add_argument("--no-figures", action="store_true", help="no figures")
    rf.add_argument("--quiet", "-q", action="store_true", help="only the final lines")

    rp = sub.add_parser("report", help="studies and figures (sinternet_studies)", add_help=False)
    rp.add_argument("args", nargs=argparse.REMAINDER)
    return p


# ---------------------------------------------------------------------------------------------
def cmd_pack(args) -> int:
    from . import packing

    t0 = time.perf_counter()
    pk = packing.pack_from_options(
        args.preset,
        n=args.n,
        radius=args.radius,
        diameter=args.diameter,
        area_fraction=args.area_fraction,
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


def pipeline_config(
    tend: float,
    frames: int,
    preset: str = "paper500",
    seed: int = 0,
    integrator: str = "explicit",
    n: int | None = None,
) -> str:
    """The TOML config that ``sinternet pipeline`` runs (the paper's case otherwise; ``n``: a
    layer of n discs at the preset's area fraction)."""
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
        "temperature = 1300.0\n"
        "eta = 0.001\n"
        "\n[run]\n"
        f'integrator = "{integrator}"\n'
        "dt = 1.0\n"
        f"tend = {float(tend)!r}\n"
        'mass = "auto"\n'
        f"frames = {int(frames)}\n"
        + (
            f"restart_every = {max(int(tend) // PIPELINE_RESTARTS, 1)}\n"
            if integrator == "explicit"
            else ""
        )
        + f"# packing: preset {preset}, seed {seed}{size} (written by the pipeline's pack step)\n"
    )


def cmd_pipeline(args) -> int:
    from . import packing
    from .lammps_env import executable, mpiexec_command, subprocess_env

    out = Path(args.output).resolve()
    out.mkdir(parents=True, exist_ok=True)
    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, flush=True))
    t_start = time.perf_counter()
    input_path = out / "input.toml"
    text = pipeline_config(args.tend, args.frames, args.preset, args.seed, args.integrator, args.n)
    pack_key = {"preset": args.preset, "seed": args.seed}
    if args.n is not None:
        pack_key["n"] = args.n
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

    # 1. pack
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
        input_path.write_text(text)
        del meta
    else:
        say(f"[1/4] pack: reusing {out / 'packing.data'}")

    # 2. run on --np ranks
    sinternet = executable("sinternet")
    if action == "reuse":
        say(f"[2/4] run: reusing the finished run in {out} (--fresh to redo it)")
    else:
        if action == "resume":
            cmd = mpiexec_command(args.np) + [sinternet, "run", "--resume", str(out)]
            say(f"[2/4] run: resuming the interrupted run in {out}")
        else:
            cmd = mpiexec_command(args.np) + [
                sinternet,
                "run",
                str(input_path),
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

    # 3. analyse, reused when newer than the finished run
    h5 = out / "network.h5"
    if action == "reuse" and _newer(h5, summary_path):
        say(f"[3/4] analyze: reusing {h5}")
    else:
        say(f"[3/4] analyze: {h5}")
        try:
            from .analyze import analyze_run
        except ImportError as exc:
            raise UserError(f"the post-processor is not available: {exc}") from None
        a = analyze_run(out, h5, progress=not args.quiet)
        say(f"  {a['frames']} frames in {a['seconds']:.0f} s")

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


_PACKAGE_DIR = Path(__file__).resolve().parent


def _warning_printer(fallback):
    """A ``warnings.showwarning`` for the command: a warning of sinternet's own code (a category
    defined in sinternet, or raised from a file of the package) is one line ``sinternet:
    warning: ...`` on stderr (rank 0), like the driver's; any other goes to ``fallback``."""

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        try:
            ours = category.__module__.startswith("sinternet") or Path(
                filename
            ).resolve().is_relative_to(_PACKAGE_DIR)
        except (OSError, ValueError, TypeError):
            ours = False
        if not ours:
            fallback(message, category, filename, lineno, file, line)
        elif _rank() == 0:
            print(
                f"sinternet: warning: {message}",
                file=sys.stderr if file is None else file,
                flush=True,
            )

    return show


COMMANDS = {
    "pack": cmd_pack,
    "run": cmd_run,
    "analyze": cmd_analyze,
    "pipeline": cmd_pipeline,
    "refine": cmd_refine,
    "report": cmd_report,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``sinternet``; returns the exit status (2 for a UserError)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    with warnings.catch_warnings():
        warnings.showwarning = _warning_printer(warnings.showwarning)
        return _main(argv)


def _main(argv: list[str]) -> int:
    try:
        parser = build_parser()
        if argv[:1] == ["report"]:  # everything after 'report' belongs to sinternet_studies
            ns = argparse.Namespace(command="report", args=argv[1:])
        else:
            ns = parser.parse_args(argv)
        if ns.command is None:
            parser.print_help()
            return 2
        return COMMANDS[ns.command](ns)
    except UserError as exc:
        if _rank() == 0:
            print(f"sinternet: error: {exc}", file=sys.stderr, flush=True)
        return 2
    except KeyboardInterrupt:
        if _rank() == 0:
            print("sinternet: interrupted", file=sys.stderr, flush=True)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
