"""The run configuration of ``sinternet run``: a TOML file, validated with one-line errors.

A config has three tables, ``[packing]``, ``[material]`` and ``[run]``; every key is optional and
defaults to the paper's case (Wang & Chen: the 500-disc copper layer at T = 1300 K, Table 1 data,
eta = 0.001, dt = 1 s).  The defaults are the field defaults of :class:`PackingConfig`,
:class:`MaterialConfig` (from :data:`sinternet.physics.COPPER`) and :class:`RunConfig`; the
reference page ``doc/config.md`` lists them key by key (a test keeps the two in agreement).

:func:`load_config` reads and validates a file, :func:`config_from_dict` a dict (the same
checks), :func:`to_toml` writes a config back (the run directory keeps the resolved copy).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # Python 3.10: the same parser, as a package
    import tomli as tomllib

from .errors import UserError
from .physics import COPPER, Material

PRESET_NAMES = ("paper500", "random50", "regular50")
INTEGRATORS = ("explicit", "overdamped")
STABILITY_MODES = ("refuse", "warn", "off")
#: The step regrowth of fix sinter/overdamped (its default, used by in.sinter), and the one limit
#: on ``adaptive`` that the fix enforces with it (order 2): adaptive < 1 / (1 + growth).
OD_GROWTH = 1.2
OD_ADAPTIVE_LIMIT = 1.0 / (1.0 + OD_GROWTH)
#: the values of run.od_check
OD_CHECKS = ("warn", "off")
#: the values of run.od_events (the fix keywords each adds are in in.sinter's od_events)
OD_EVENTS = ("step", "implicit")
#: the values of run.od_precond (fix sinter/overdamped's precond; factor: 2d, any ranks)
OD_PRECONDS = ("globalmass", "factor")
#: the [packing] keys that override a preset (make_preset's keyword arguments)
PRESET_OVERRIDES = (
    "n",
    "radius",
    "circle_diameter",
    "area_fraction",
    "h0_over_R",
    "polydispersity",
    "h0_spread",
)


@dataclass
class PackingConfig:
    """What to sinter.

    Attributes
    ----------
    preset : str
        Packing preset of :mod:`sinternet.packing` (``paper500``, ``random50``, ``regular50``).
    seed : int
        Seed of the random packing.
    data : str
        Path of an existing LAMMPS data file (atom_style sphere, SI); replaces the preset when
        given.  A relative path is taken from the config file's folder.
    n, radius, circle_diameter, area_fraction, h0_over_R, polydispersity, h0_spread : optional
        Overrides of the preset (None = the preset's value).
    """

    preset: str = "paper500"
    seed: int = 0
    data: str = ""
    n: int | None = None
    radius: float | None = None
    circle_diameter: float | None = None
    area_fraction: float | None = None
    h0_over_R: float | None = None
    polydispersity: float | None = None
    h0_spread: float | None = None

    def overrides(self) -> dict[str, Any]:
        """The preset overrides that are set, as keyword arguments of ``make_preset``."""
        return {k: getattr(self, k) for k in PRESET_OVERRIDES if getattr(self, k) is not None}


@dataclass
class MaterialConfig:
    """Material of Eq. (1): Table 1 copper at 1300 K by default (see :class:`physics.Material`)."""

    temperature: float = COPPER.temperature
    dDb0: float = COPPER.dDb0
    Qb: float = COPPER.Qb
    gamma: float = COPPER.gamma
    omega: float = COPPER.omega
    eta: float = COPPER.eta

    def material(self) -> Material:
        """The :class:`physics.Material` of these values."""
        return Material(**dataclasses.asdict(self))


@dataclass
class RunConfig:
    """Time integration, output and the stability guard.

    Attributes
    ----------
    integrator : str
        ``explicit`` (velocity Verlet, ``fix nve/sphere``) or ``overdamped``
        (``fix sinter/overdamped``).
    dt : float
        Time step in s.
    tend : float
        Simulated time at the end of the run in s (``round(tend/dt)`` steps).
    mass : float or "auto"
        Mass of every particle in kg (the mass scaling), or ``"auto"``: the driver picks the
        mass that makes ``dt`` equal ``safety`` times the explicit stability bound predicted at
        ``tend``.
    safety : float
        Safety factor of the automatic mass, in (0, 1].
    stability : str
        ``refuse`` (default): a dt above the stability bound is an error; ``warn``: only warn;
        ``off``: no check.
    frames : int
        Number of dump frames over the run when ``dump_every`` is 0.
    dump_every : int
        Steps between frames of atoms.dump and contacts.dump (0 = from ``frames``).
    restart_every : int
        Steps between restart files (0 = about 10 per run).
    progress_every : int
        Steps between progress reports and stability/blow-up checks (0 = about 100 per run).
    amin : float
        Minimum neck radius in units of R_p in the viscous coefficients.  0 (default): the
        exact law with the explicit integrator, 0.01 with the overdamped one (a new contact's
        vanishing neck would offer no resistance at all).
    od_tol : float
        Overdamped integrator: relative residual of the CG force balance (the fix's default,
        1e-5: on 26 random layers of 500-4 000 discs to 1e4 s, tol 1e-4 left 11 beyond 1 %
        RMS or 0.01 R of a converged run, tol 1e-5 2, for 1.4-2.7x the CG iterations).
    od_adaptive : float
        Overdamped integrator: largest relative change of an overlap per step (the step adapts,
        starting from ``dt``, and the run ends exactly at ``tend``; dump frames are spread evenly
        in simulated time).  0 = a fixed step ``dt``.
    od_hfloor : float
        Overdamped integrator: overlaps and gaps below ``od_hfloor`` R_p count as that much in
        the step rule.  1e-3 resolves contact events (measured on the paper's layer at 1e5 s:
        0.19 % RMS error against a converged reference); 1e-2 is about 4x faster but lets a few
        contact events go the other way (3 % RMS).
    od_events : {"step", "implicit"}
        Overdamped integrator: how contact events set the step.  "step": every growing new
        neck and closing gap anywhere limits the global step (the fix's defaults).
        "implicit": every growing contact is solved implicitly in the step, and a gap that
        closes within a step inside it, from its closing time on (``young 0.5 gaps implicit
        resume yes``): on random layers the steps no longer grow with the number of discs (23
        / 23 / 23 / 25 steps to 1e4 s at 500 / 2000 / 8000 / 32000 discs, against 131 / 1196 /
        7887 for "step") at 0.1-0.8 % RMS error; needs ``newton off`` (in.sinter's).
    od_precond : {"globalmass", "factor"}
        Overdamped integrator: the CG preconditioner.  "globalmass" (default): the inverse
        mass matrix, any number of ranks.  "factor": an exact factorisation of C + beta M
        (2d; on several ranks each factorises its part, rank 0 the interface between them),
        whose solves need a few CG iterations each, so that ``od_tol = 1e-8`` (which
        resolves the rim's near-mechanisms) costs less than 1e-5 with "globalmass" up to
        8 000 discs (doc/fix_sinter_overdamped.md has the figures); at 32 000 discs it takes
        about 4x the steps of "globalmass" (doc/findings.md).
    od_check : {"warn", "off"}
        Overdamped integrator: at the end of a complete run, check the final state's solve as
        ``sinternet check-solve`` does (a direct solve in Python, 2 s at 8 000 discs) and warn
        when CG at ``od_tol`` leaves near-mechanisms of the rim unresolved; the figures go to
        ``summary.json`` (``solve_check``). "off" skips it.
    skin : float
        Neighbor skin in m (0 = a quarter of the radius of particle 1; with the overdamped
        integrator and ``od_events = "implicit"`` one radius, so that the fix's skin rule does
        not limit the steps of large layers: 38 instead of 52 steps for 128 000 discs to 1e5 s).
    """

    integrator: str = "explicit"
    dt: float = 1.0
    tend: float = 2.0e6
    mass: float | str = "auto"
    safety: float = 0.5
    stability: str = "refuse"
    frames: int = 200
    dump_every: int = 0
    restart_every: int = 0
    progress_every: int = 0
    amin: float = 0.0
    skin: float = 0.0
    od_tol: float = 1.0e-5
    od_adaptive: float = 0.1
    od_hfloor: float = 3.0e-4
    od_events: str = "step"
    od_precond: str = "globalmass"
    od_check: str = "warn"

    @property
    def adaptive(self) -> bool:
        """Whether the steps adapt (overdamped integrator with ``od_adaptive > 0``)."""
        return self.integrator == "overdamped" and self.od_adaptive > 0

    @property
    def nsteps(self) -> int:
        """Number of steps of the whole run (with adaptive steps: of a run at fixed ``dt``)."""
        return max(1, int(round(self.tend / self.dt)))

    def resolved_amin(self) -> float:
        """The minimum neck radius used: ``amin``, or 0.01 for the overdamped integrator."""
        if self.amin > 0 or self.integrator == "explicit":
            return self.amin
        return 0.01

    def resolved_dump_every(self) -> int:
        """Steps between dump frames (adaptive steps: frames go by simulated time instead)."""
        if self.dump_every > 0:
            return self.dump_every
        if self.adaptive:
            return 50  # thermo lines only; the dumps are spread in time
        return max(1, self.nsteps // max(1, self.frames))

    def resolved_progress_every(self) -> int:
        """Steps between progress reports (a multiple of nothing in particular, >= 1)."""
        if self.progress_every > 0:
            return self.progress_every
        if self.adaptive:
            return 50
        return max(1, self.nsteps // 100)

    def resolved_restart_every(self) -> int:
        """Steps between restart files: about 10 per run, on progress boundaries."""
        if self.restart_every > 0:
            return self.restart_every
        chunk = self.resolved_progress_every()
        if self.adaptive:
            return 10 * chunk  # the number of adaptive steps is not known in advance
        return max(chunk, (self.nsteps // 10) // chunk * chunk)


@dataclass
class Config:
    """A whole run configuration (see the module docstring for the TOML layout).

    Attributes
    ----------
    packing, material, run
        The three tables.
    source : Path or None
        The file it was read from (relative data paths are taken from its folder).
    """

    packing: PackingConfig = field(default_factory=PackingConfig)
    material: MaterialConfig = field(default_factory=MaterialConfig)
    run: RunConfig = field(default_factory=RunConfig)
    source: Path | None = None

    def data_path(self) -> Path | None:
        """Absolute path of ``packing.data`` (None when a preset is used)."""
        if not self.packing.data:
            return None
        p = Path(self.packing.data).expanduser()
        if not p.is_absolute() and self.source is not None:
            p = self.source.parent / p
        return p.resolve()

    def as_dict(self) -> dict[str, dict[str, Any]]:
        """Plain nested dict of the three tables (None values dropped)."""
        out: dict[str, dict[str, Any]] = {}
        for name in ("packing", "material", "run"):
            table = dataclasses.asdict(getattr(self, name))
            out[name] = {k: v for k, v in table.items() if v is not None}
        return out


_TABLES = {"packing": PackingConfig, "material": MaterialConfig, "run": RunConfig}


def _nearest(word: str, choices) -> str:
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.5)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _type_name(value: Any) -> str:
    return {
        bool: "a boolean",
        int: "an integer",
        float: "a number",
        str: "a string",
        dict: "a table",
        list: "an array",
    }.get(type(value), type(value).__name__)


def _check_value(where: str, key: str, value: Any, default: Any, annotation: str) -> Any:
    """Coerce/check one value against its field's type; raises UserError."""
    name = f"{where}.{key}"
    if value is None:
        raise UserError(f"config: {name} has no value")
    if key == "mass":
        if isinstance(value, str):
            if value != "auto":
                raise UserError(f'config: {name} must be a number (kg) or "auto", not {value!r}')
            return value
        kind = "float"
    elif "int" in annotation and "float" not in annotation:
        kind = "int"
    elif "float" in annotation:
        kind = "float"
    elif "str" in annotation:
        kind = "str"
    else:  # pragma: no cover - every field is one of the above
        kind = type(default).__name__
    if isinstance(value, bool):
        wanted = {"int": "an integer", "float": "a number", "str": "a string"}[kind]
        raise UserError(f"config: {name} must be {wanted}, not a boolean")
    if kind == "int":
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if not isinstance(value, int):
            raise UserError(
                f"config: {name} must be an integer, not {_type_name(value)} ({value!r})"
            )
    elif kind == "float":
        if isinstance(value, int):
            value = float(value)
        if not isinstance(value, float):
            raise UserError(f"config: {name} must be a number, not {_type_name(value)} ({value!r})")
        if not math.isfinite(value):
            raise UserError(f"config: {name} must be finite, not {value!r}")
    elif kind == "str":
        if not isinstance(value, str):
            raise UserError(f"config: {name} must be a string, not {_type_name(value)} ({value!r})")
    return value


def _positive(name: str, value: float | int) -> None:
    if not value > 0:
        raise UserError(f"config: {name} must be positive, not {value!r}")


def _non_negative(name: str, value: float | int) -> None:
    if value < 0:
        raise UserError(f"config: {name} must be >= 0, not {value!r}")


def validate(cfg: Config, check_files: bool = True) -> Config:
    """Check the values of a config (ranges, choices, files); raises a one-line UserError."""
    p, m, r = cfg.packing, cfg.material, cfg.run
    if not p.data and p.preset not in PRESET_NAMES:
        raise UserError(
            f"config: packing.preset {p.preset!r} is not one of {', '.join(PRESET_NAMES)}"
            + _nearest(p.preset, PRESET_NAMES)
        )
    if p.data and p.overrides():
        raise UserError(
            "config: packing.data is given together with preset overrides "
            f"({', '.join(p.overrides())}); use one or the other"
        )
    for key in ("radius", "circle_diameter", "area_fraction", "n"):
        value = getattr(p, key)
        if value is not None:
            _positive(f"packing.{key}", value)
    if p.h0_over_R is not None:
        _positive("packing.h0_over_R", p.h0_over_R)
    if p.polydispersity is not None:
        _non_negative("packing.polydispersity", p.polydispersity)
    if p.h0_spread is not None and not p.h0_spread >= 1.0:
        raise UserError(
            f"config: packing.h0_spread must be >= 1 (the ratio of the largest to the "
            f"smallest initial overlap), not {p.h0_spread!r}"
        )
    if check_files and p.data:
        path = cfg.data_path()
        if path is None or not path.is_file():
            raise UserError(f"config: packing.data file not found: {path}")
    for key in ("temperature", "dDb0", "Qb", "gamma", "omega"):
        _positive(f"material.{key}", getattr(m, key))
    _non_negative("material.eta", m.eta)
    if r.integrator not in INTEGRATORS:
        raise UserError(
            f"config: run.integrator {r.integrator!r} is not one of {', '.join(INTEGRATORS)}"
            + _nearest(r.integrator, INTEGRATORS)
        )
    if r.stability not in STABILITY_MODES:
        raise UserError(
            f"config: run.stability {r.stability!r} is not one of {', '.join(STABILITY_MODES)}"
            + _nearest(r.stability, STABILITY_MODES)
        )
    _positive("run.dt", r.dt)
    _positive("run.tend", r.tend)
    if r.tend < r.dt:
        raise UserError(
            f"config: run.tend ({r.tend:g} s) is shorter than one time step ({r.dt:g} s)"
        )
    if r.mass != "auto":
        _positive("run.mass", r.mass)
    if not 0 < r.safety <= 1:
        raise UserError(f"config: run.safety must be in (0, 1], not {r.safety!r}")
    _positive("run.frames", r.frames)
    for key in ("dump_every", "restart_every", "progress_every"):
        _non_negative(f"run.{key}", getattr(r, key))
    if not 0 <= r.amin < 1:
        raise UserError(f"config: run.amin must be in [0, 1), not {r.amin!r}")
    _non_negative("run.skin", r.skin)
    _positive("run.od_tol", r.od_tol)
    _non_negative("run.od_adaptive", r.od_adaptive)
    _positive("run.od_hfloor", r.od_hfloor)
    if r.od_check not in OD_CHECKS:
        raise UserError(
            f"config: run.od_check must be one of {', '.join(OD_CHECKS)} (whether the end of "
            f"an overdamped run checks its solve), not {r.od_check!r}"
        )
    if r.od_events not in OD_EVENTS:
        raise UserError(
            f"config: run.od_events must be one of {', '.join(OD_EVENTS)} (how contact events "
            f"set the overdamped step), not {r.od_events!r}"
        )
    if r.od_precond not in OD_PRECONDS:
        raise UserError(
            f"config: run.od_precond must be one of {', '.join(OD_PRECONDS)} (the CG "
            f"preconditioner of the overdamped integrator), not {r.od_precond!r}"
        )
    if r.od_adaptive >= OD_ADAPTIVE_LIMIT:
        raise UserError(
            f"config: run.od_adaptive must be below 1/(1 + growth) = "
            f"{OD_ADAPTIVE_LIMIT:.4g} (the fix's rule: Adams-Bashforth 2 is stable on "
            f"the Coble growth below it, with in.sinter's growth {OD_GROWTH:g}), not "
            f"{r.od_adaptive!r}"
        )
    return cfg


def config_from_dict(
    raw: dict[str, Any], source: Path | None = None, check_files: bool = True
) -> Config:
    """Build and validate a :class:`Config` from the nested dict of a TOML file.

    Raises
    ------
    UserError
        Unknown table or key (with the nearest valid name), wrong type, bad value, missing file.
    """
    if not isinstance(raw, dict):
        raise UserError("config: the top level must be a table")
    tables: dict[str, Any] = {}
    for tname, tvalue in raw.items():
        if tname not in _TABLES:
            flat = {f.name: t for t, cls in _TABLES.items() for f in fields(cls)}
            hint = (
                f" (did you mean [{flat[tname]}] {tname} = ...?)"
                if tname in flat
                else _nearest(tname, _TABLES)
            )
            raise UserError(
                f"config: unknown table or key '{tname}'{hint}; "
                f"the tables are {', '.join(f'[{t}]' for t in _TABLES)}"
            )
        if not isinstance(tvalue, dict):
            raise UserError(
                f"config: '{tname}' must be a table ([{tname}]), not {_type_name(tvalue)}"
            )
        cls = _TABLES[tname]
        known = {f.name: f for f in fields(cls)}
        kwargs = {}
        for key, value in tvalue.items():
            if key not in known:
                raise UserError(f"config: unknown key '{key}' in [{tname}]" + _nearest(key, known))
            f = known[key]
            kwargs[key] = _check_value(tname, key, value, f.default, str(f.type))
        tables[tname] = cls(**kwargs)
    cfg = Config(**tables, source=source)
    return validate(cfg, check_files=check_files)


def load_config(path: str | Path, check_files: bool = True) -> Config:
    """Read and validate a TOML run config.

    Raises
    ------
    UserError
        Missing file, TOML syntax error, or any problem of :func:`config_from_dict`.
    """
    path = Path(path)
    if not path.is_file():
        raise UserError(f"config file not found: {path}")
    try:
        with path.open("rb") as fh:
            raw = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise UserError(f"config: {path}: not valid TOML: {exc}") from None
    return config_from_dict(raw, source=path.resolve(), check_files=check_files)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        text = repr(value)
        return (
            text if ("." in text or "e" in text or "inf" in text or "nan" in text) else text + ".0"
        )
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    raise TypeError(f"cannot write {value!r} to TOML")


def to_toml(cfg: Config, header: str = "") -> str:
    """The config as TOML text (every value explicit), readable by :func:`load_config`."""
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    for tname, table in cfg.as_dict().items():
        if lines:
            lines.append("")
        lines.append(f"[{tname}]")
        for key, value in table.items():
            lines.append(f"{key} = {_toml_value(value)}")
    return "\n".join(lines) + "\n"
