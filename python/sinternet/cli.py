"""The ``sinternet`` command: argument parsing only (the work is in the modules it calls).

Subcommands::

    sinternet pack [--preset paper500|random50|regular50] [--n N] [--radius R]
                   [--diameter D | --area-fraction PHI] [--seed S] [--h0 H] [--polydispersity P]
                   [--h0-spread S] --output FILE.data
    sinternet run CONFIG.toml --output DIR [--quiet] [--force]
    sinternet run --resume DIR [--tend T] [--quiet]
    sinternet analyze RUN_DIR --output FILE.h5 [--high-factor F] [--every N] [--quiet]
    sinternet pipeline --output DIR [--np 2] [--tend T] [--seed S] [--n N] [--integrator I]
                   [--od-events E] [--od-tol T] [--od-precond P] [--fresh] [--quiet]
    sinternet refine RUN_DIR [--top K] [--frames N] [--np N] [--kinds ...] [--quiet]
    sinternet check-solve RUN_DIR|FILE.data [--frame K | --every N] [--tol T] [--amin A]
                   [--json FILE] [--maxiter N] [--scan] [--strict]
    sinternet report ...           (the studies, sinternet_studies, when installed)

Every :class:`~sinternet.errors.UserError` is printed as one line ``sinternet: error: ...``
and the command exits with status 2, without a traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

from . import __version__
from .commands import (
    PIPELINE_FRAMES,
    PIPELINE_RESTARTS,
    PIPELINE_TEND,
    STUDIES_MISSING,
    cmd_analyze,
    cmd_pack,
    cmd_pipeline,
    cmd_refine,
    cmd_report,
    cmd_run,
    pipeline_config,
    pipeline_packing,
)
from .config import OD_PRECONDS
from .errors import UserError
from .soft_modes.command import cmd_check_solve

#: The names of the module: the parser and the entry point, and the commands (in
#: :mod:`sinternet.commands`), re-exported here where they were first defined.
__all__ = [
    "COMMANDS",
    "PIPELINE_FRAMES",
    "PIPELINE_RESTARTS",
    "PIPELINE_TEND",
    "STUDIES_MISSING",
    "build_parser",
    "cmd_analyze",
    "cmd_pack",
    "cmd_pipeline",
    "cmd_refine",
    "cmd_report",
    "cmd_run",
    "main",
    "pipeline_config",
    "pipeline_packing",
]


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

    for add in (_add_pack, _add_run, _add_analyze, _add_pipeline, _add_refine, _add_check_solve):
        add(sub)
    rp = sub.add_parser("report", help="studies and figures (sinternet_studies)", add_help=False)
    rp.add_argument("args", nargs=argparse.REMAINDER)
    return p


def _add_pack(sub) -> None:
    """The arguments of ``sinternet pack``."""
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
    pk.add_argument(
        "--n",
        type=_positive_int,
        default=None,
        help="number of discs (without --diameter or --area-fraction: at the preset's area "
        "fraction, the circle growing with sqrt(N))",
    )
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


def _add_run(sub) -> None:
    """The arguments of ``sinternet run``."""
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


def _add_analyze(sub) -> None:
    """The arguments of ``sinternet analyze``."""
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


def _add_pipeline(sub) -> None:
    """The arguments of ``sinternet pipeline``."""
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
        "--od-events",
        choices=("step", "implicit"),
        default="step",
        help="overdamped: contact events limit the global step (step, the default) or are "
        "solved inside it (implicit: far fewer steps on large layers, 0.2-0.5 %% RMS there; "
        "make run N=... uses it)",
    )
    pl.add_argument(
        "--od-tol",
        type=_positive_float,
        default=None,
        help="overdamped: the CG tolerance (default the driver's 1e-5; 1e-8 resolves the rim's "
        "near-mechanisms of layers up to ~8 000 discs, at ~13x the CG cost with globalmass, "
        "less than 1e-5 costs with globalmass when --od-precond factor)",
    )
    pl.add_argument(
        "--od-precond",
        choices=OD_PRECONDS,
        default="globalmass",
        help="overdamped: the CG preconditioner (factor: an exact factorisation, on any number "
        "of ranks, a few CG iterations per solve, so that --od-tol 1e-8 is affordable)",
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


def _add_refine(sub) -> None:
    """The arguments of ``sinternet refine``."""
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


def _add_check_solve(sub) -> None:
    """The arguments of ``sinternet check-solve``."""
    cs = sub.add_parser(
        "check-solve",
        formatter_class=_Formatter,
        help="which discs the overdamped fix's CG leaves unresolved at a state",
        description="Solve the static problem of fix sinter/overdamped at one state twice, "
        "in Python: as the fix does (M^-1 CG to its tol, or with the factor of C + beta M) and resolved (a sparse direct solve of "
        "the m -> 0 limit, the mechanisms of the floppy rim held explicitly), and compare the "
        "velocities disc by disc. A run "
        "directory gives its last frame of atoms.dump and its own material, od_tol and amin; "
        "a data file gives the fix's defaults (tol 1e-5, amin 0.01, precond globalmass). See "
        "doc/check_solve.md.",
    )
    cs.add_argument("target", help="run directory of sinternet run, or a LAMMPS data file")
    cs.add_argument("--frame", type=int, default=-1, help="frame of atoms.dump (-1: the last)")
    cs.add_argument(
        "--every",
        type=_positive_int,
        default=None,
        help="check every N-th frame of atoms.dump and the last (one line each)",
    )
    cs.add_argument(
        "--tol",
        type=_positive_float,
        default=None,
        help="the fix's tol to check (None: the run's od_tol, or the fix's 1e-5 for a data file)",
    )
    cs.add_argument(
        "--amin",
        type=float,
        default=None,
        help="the pair style's neck floor (None: the run's, or 0.01 for a data file)",
    )
    cs.add_argument(
        "--precond",
        choices=OD_PRECONDS,
        default=None,
        help="the fix's preconditioner to check (None: the run's od_precond, or globalmass for "
        "a data file)",
    )
    cs.add_argument("--maxiter", type=_positive_int, default=200000, help="CG iteration limit")
    cs.add_argument("--json", default=None, help="also write the figures to this JSON file")
    cs.add_argument(
        "--scan",
        action="store_true",
        help="also check the (last) state at tol 1e-4 ... 1e-8 and name the loosest that "
        "resolves it",
    )
    cs.add_argument(
        "--strict", action="store_true", help="exit with status 3 when the state is not resolved"
    )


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
    "check-solve": cmd_check_solve,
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
