"""Robustness of the paper's claims over packings: "holds in k of n seeds", per neck state.

The paper sintered one layer.  This study sinters many: the ``paper500`` preset (or a smaller
layer in fast mode) for several seeds, with two initial neck states,

* ``default``: the packer's necks (every contact within a few % of h0 = 1e-3 R),
* ``spread``: necks spread log-uniformly over a ratio S of overlaps around a smaller h0
  (``h0 3.16e-4, spread 10``: 1e-4 to 1e-3 R; ``packing.random_packing(h0_spread=S)``),

and with both integrators (explicit DEM at the pipeline's settings, the inertia-free
overdamped integrator).  Every run is analysed (:func:`sinternet.analyze.analyze_run`) and its
claims are evaluated by :mod:`sinternet_studies.claims` through :func:`claim_rows`, a thin
adapter that gives each claim one number (its measure) and the verdict.  The study then counts,
per claim, neck state and integrator, in how many seeds the claim holds, with the median,
quartiles and range of the measure over the seeds (:func:`aggregate`).

Runs are cached under ``<output>/runs/<necks>/<integrator>/seed<k>/``; a finished run whose
``measures.json`` was made with the same settings is reused.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import subprocess
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import tomllib

from sinternet.errors import UserError
from sinternet_studies import claims as claims_mod
from sinternet_studies.robustness_claims import (
    EXCLUDED,  # noqa: F401  (re-exported)
    claim_rows,
    force_measures,
    force_row,
)
from sinternet_studies.robustness_seeds import (
    INTEGRATORS,
    across_necks,
    aggregate,
    spread,  # noqa: F401  (re-exported)
)

#: The per-seed record of a case, in its folder.
MEASURES_NAME = "measures.json"
#: The claim measures of a case's run (cached), in its folder.
RUN_MEASURES_NAME = "run_measures.json"
#: Marks a case folder whose run is in progress (holds the process id).
LOCK_NAME = ".running"
#: Verdict classes, as counted.
HOLDS, FAILS, NOT_TESTED = claims_mod.HOLDS, claims_mod.FAILS, claims_mod.NOT_TESTED


@dataclass(frozen=True)
class NeckState:
    """The initial necks of a packing.

    Attributes
    ----------
    name : str
        Label in the tables and the cache folder name.
    h0_over_R : float or None
        Initial overlap h0/R (None: the preset's, 1e-3).
    h0_spread : float or None
        Ratio of the largest to the smallest initial overlap, log-uniform in
        [h0/sqrt(S), h0 sqrt(S)] (None: the packer's equal necks).
    """

    name: str
    h0_over_R: float | None = None
    h0_spread: float | None = None

    def label(self) -> str:
        """A short description for tables and figures."""
        if self.h0_spread is None:
            h0 = 1e-3 if self.h0_over_R is None else self.h0_over_R
            return f"{self.name} (h0 {h0:g} R, equal)"
        h0 = 1e-3 if self.h0_over_R is None else self.h0_over_R
        lo, hi = h0 / math.sqrt(self.h0_spread), h0 * math.sqrt(self.h0_spread)
        return f"{self.name} (h0 {lo:.2g}-{hi:.2g} R)"


DEFAULT_NECKS = NeckState("default")
SPREAD_NECKS = NeckState("spread", 3.16e-4, 10.0)


@dataclass(frozen=True)
class Settings:
    """What the study runs.

    Attributes
    ----------
    preset : str
        Packing preset (``paper500``).
    n : int or None
        Number of discs (None: the preset's 500); a smaller layer keeps the area fraction.
    tend : float
        Simulated time of every run in s.
    frame_dt : float
        Simulated time between analysed frames in s (Fig. 4 needs frames near 5000 and
        25000 s).
    seeds : dict
        Integrator -> the seeds run with it.
    necks : tuple of NeckState
        The neck states.
    force_times : tuple of float
        Times (s) at which <|N_s|>/F_s and max |N_s|/F_s are reported.
    np : int
        MPI ranks per run (> 1: ``mpiexec -n np sinternet run``).
    """

    preset: str = "paper500"
    n: int | None = None
    tend: float = 2.0e5
    frame_dt: float = 2.5e3
    seeds: Mapping[str, tuple[int, ...]] = field(
        default_factory=lambda: {"explicit": (0, 1, 2), "overdamped": tuple(range(10))}
    )
    necks: tuple[NeckState, ...] = (DEFAULT_NECKS, SPREAD_NECKS)
    force_times: tuple[float, ...] = (1.0e4, 1.0e5)
    np: int = 1

    def check(self) -> Settings:
        """Validate; raises :class:`UserError` naming the setting to change."""
        if not self.tend > 0 or not self.frame_dt > 0 or self.frame_dt > self.tend:
            raise UserError(
                f"robustness: need 0 < frame interval ({self.frame_dt:g} s) <= "
                f"tend ({self.tend:g} s)"
            )
        if self.np < 1:
            raise UserError(f"robustness: --np must be >= 1 (got {self.np})")
        if self.n is not None and self.n < 3:
            raise UserError(f"robustness: --n must be >= 3 discs (got {self.n})")
        for integ, seeds in self.seeds.items():
            if integ not in INTEGRATORS:
                raise UserError(f"robustness: unknown integrator {integ!r}")
            if len(set(seeds)) != len(seeds) or any(s < 0 for s in seeds):
                raise UserError(f"robustness: the {integ} seeds must be distinct and >= 0")
        names = [s.name for s in self.necks]
        if not names or len(set(names)) != len(names):
            raise UserError("robustness: give at least one neck state, each name once")
        for s in self.necks:
            if s.h0_spread is not None and s.h0_spread < 1:
                raise UserError(f"robustness: the neck spread must be >= 1 (got {s.h0_spread:g})")
        return self

    @property
    def frames(self) -> int:
        """Dump frames of a run."""
        return max(1, int(round(self.tend / self.frame_dt)))


def fast_settings() -> Settings:
    """The settings of ``--fast``: a 60-disc layer to 3e4 s, two seeds per integrator."""
    return Settings(
        n=60,
        tend=3.0e4,
        frame_dt=2.5e3,
        seeds={"explicit": (0, 1), "overdamped": (0, 1)},
        force_times=(1.0e4, 3.0e4),
    )


@dataclass(frozen=True)
class Case:
    """One run of the study: a seed, a neck state and an integrator."""

    seed: int
    necks: NeckState
    integrator: str

    def folder(self, root: str | Path) -> Path:
        """The cache folder of the run under ``root``."""
        return Path(root) / self.necks.name / self.integrator / f"seed{self.seed}"

    def key(self, st: Settings) -> dict[str, Any]:
        """Everything the run's result depends on (the cache key)."""
        return {
            "preset": st.preset,
            "n": st.n,
            "tend": st.tend,
            "frames": st.frames,
            "seed": self.seed,
            "integrator": self.integrator,
            "h0_over_R": self.necks.h0_over_R,
            "h0_spread": self.necks.h0_spread,
        }


def cases(st: Settings) -> list[Case]:
    """Every case of the study, cheapest first (overdamped before explicit)."""
    order = sorted(st.seeds, key=lambda i: INTEGRATORS.index(i), reverse=True)
    return [
        Case(seed, necks, integ)
        for integ in order
        for necks in st.necks
        for seed in st.seeds[integ]
    ]


# ----------------------------------------------------------------------------- one run


def _packing_overrides(case: Case, st: Settings) -> dict[str, Any]:
    """Keyword arguments of ``packing.make_preset`` for a case."""
    from sinternet import packing

    kw: dict[str, Any] = {}
    if st.n is not None:
        pre = packing.PRESETS[st.preset]
        kw["n"] = st.n
        kw["area_fraction"] = pre["n"] * pre["radius"] ** 2 / (pre["circle_diameter"] / 2) ** 2
    if case.necks.h0_over_R is not None:
        kw["h0_over_R"] = case.necks.h0_over_R
    if case.necks.h0_spread is not None:
        kw["h0_spread"] = case.necks.h0_spread
    return kw


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]


def _prepare(case: Case, st: Settings) -> tuple[dict[str, Any], str]:
    """The run key of a case and its config text.

    The key holds the case's settings, a hash of the packer's code (the packing is a
    function of the settings and that code; packing takes a minute, a hash none), a hash of
    the config without its :data:`OUTPUT_ONLY` settings, and the ranks.
    """
    from sinternet import cli, packing

    text = cli.pipeline_config(st.tend, st.frames, st.preset, case.seed, case.integrator)
    src = Path(packing.__file__)
    files = sorted(src.parent.glob("*.py")) if src.name == "__init__.py" else [src]
    key = {
        **case.key(st),
        "packing_code": _sha(b"".join(f.read_bytes() for f in files)),
        "config_sha": _config_sha(text),
        "np": st.np,
    }
    return key, text


#: Run settings that change only the output files, not the trajectory.
OUTPUT_ONLY = ("restart_every", "progress_every")


def _config_sha(text: str) -> str:
    """A hash of a run config (TOML text) without its :data:`OUTPUT_ONLY` settings."""
    from sinternet import config

    d = config.config_from_dict(tomllib.loads(text), source=None, check_files=False).as_dict()
    d["run"] = {k: v for k, v in d["run"].items() if k not in OUTPUT_ONLY}
    return _sha(json.dumps(d, sort_keys=True).encode())


def _reusable(run: Mapping[str, Any], key: Mapping[str, Any], folder: Path) -> bool:
    """Whether the finished run in ``folder`` (its ``run.json``) is the run of ``key``: the same
    settings and packing, and a config that differs at most in :data:`OUTPUT_ONLY`."""
    old = run.get("key") or {}
    if not (folder / "network.h5").is_file() or not (folder / "input.toml").is_file():
        return False
    same = {k: v for k, v in old.items() if k != "config_sha"} == {
        k: v for k, v in key.items() if k != "config_sha"
    }
    return same and _config_sha((folder / "input.toml").read_text()) == key["config_sha"]


def _simulate(case: Case, st: Settings, folder: Path, text: str) -> tuple[dict[str, Any], float]:
    """Pack, run and analyse a case in ``folder``: the run's summary, the analysis time."""
    from sinternet import config, driver, packing
    from sinternet.analyze import analyze_run

    folder.mkdir(parents=True, exist_ok=True)
    pk = packing.make_preset(st.preset, seed=case.seed, **_packing_overrides(case, st))
    packing.write_data(pk, folder / "packing.data")
    packing.write_metadata(pk, folder / "packing.json")
    (folder / "input.toml").write_text(text)
    if st.np == 1:
        cfg = config.load_config(folder / "input.toml")
        summary = driver.run(cfg, folder, quiet=True, force=True, input_text=text)
    else:
        from sinternet.lammps_env import mpiexec_command, subprocess_env

        exe = Path(sys.executable).parent / "sinternet"
        cmd = mpiexec_command(st.np) + [
            str(exe) if exe.exists() else "sinternet",
            "run",
            str(folder / "input.toml"),
            "--output",
            str(folder),
            "--force",
            "--quiet",
        ]
        proc = subprocess.run(cmd, env=subprocess_env(), capture_output=True, text=True)
        if proc.returncode != 0:
            tail = (proc.stderr.strip().splitlines() or ["(no message)"])[-1]
            raise UserError(f"the run in {folder} failed: {tail}")
        summary = json.loads((folder / "summary.json").read_text())
    t0 = time.perf_counter()
    analyze_run(folder, folder / "network.h5", progress=False)
    return summary, time.perf_counter() - t0


def _lock(folder: Path) -> bool:
    """Take the case folder for this process (False: a live process has it)."""
    folder.mkdir(parents=True, exist_ok=True)
    lock = folder / LOCK_NAME
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            try:
                os.kill(int(lock.read_text() or 0), 0)
                return False
            except (ProcessLookupError, ValueError):
                lock.unlink(missing_ok=True)  # its process is gone
                continue
            except PermissionError:
                return False
        os.write(fd, str(os.getpid()).encode())
        os.close(fd)
        return True
    return False


def _claims_code_version() -> Any:
    """The version of the claim measures (a new one redoes the cached measures; the verdicts
    are made again from the measures on every call)."""
    from sinternet_studies import claim_measures

    return getattr(claim_measures, "MEASURES_VERSION", None)


def _run_measures(folder: Path, key: Mapping[str, Any]) -> tuple[dict[str, Any], float]:
    """:func:`~sinternet_studies.claim_measures.run_measures` of a run, cached in
    :data:`RUN_MEASURES_NAME` for the run's key and the measures' version; and the seconds it
    took."""
    from sinternet_studies.claim_measures import run_measures

    path = folder / RUN_MEASURES_NAME
    mkey = {**key, "measures_version": _claims_code_version()}
    if path.is_file():
        old = json.loads(path.read_text())
        if old.get("key") == mkey:
            return old["measures"], 0.0
    t0 = time.perf_counter()
    m = run_measures(folder / "network.h5")
    claims_mod.dump_json(path, {"key": mkey, "measures": m})
    return json.loads(path.read_text())["measures"], time.perf_counter() - t0


def run_case(
    case: Case,
    st: Settings,
    root: str | Path,
    log: Callable[[str], None] = print,
    measure: bool = True,
    ready_only: bool = False,
) -> dict[str, Any]:
    """Run (or reuse) one case and measure its claims; the per-seed record of the study.

    The run and its analysis are reused when the packing and the physics config are the same
    (``run.json``, :func:`_reusable`); the claim measures when also the claims code is
    (:func:`_run_measures`).

    Parameters
    ----------
    case : Case
        Seed, neck state and integrator.
    st : Settings
        The study's settings (layer, end time, frames, ranks).
    root : path
        Cache folder; the run goes to :meth:`Case.folder`.
    log : callable
        Progress messages.
    measure : bool
        False: only run and analyse (the record then has no ``claims``).
    ready_only : bool
        Do not run: a case without a finished run gets the status ``pending``.

    Returns
    -------
    dict
        ``seed``, ``necks``, ``integrator``, ``key``, ``status`` (``complete``, ``ran``,
        ``pending`` or ``failed``), ``error``, ``wall_run``, ``wall_analysis`` and
        ``wall_measures`` (s, 0 when reused), ``steps``, ``mass``, ``contacts``, ``shrinkage``, ``packing``, ``force``
        (:func:`force_measures`) and ``claims`` (:func:`claim_rows` and a :func:`force_row`
        per force time); also written to ``measures.json``.
    """
    from sinternet import config

    folder = case.folder(root)
    key, text = _prepare(case, st)
    path, run_path = folder / MEASURES_NAME, folder / "run.json"
    run = json.loads(run_path.read_text()) if run_path.is_file() else {}
    rec: dict[str, Any] = {
        "seed": case.seed,
        "necks": case.necks.name,
        "integrator": case.integrator,
        "key": key,
        "error": None,
    }
    if not _reusable(run, key, folder):
        if ready_only:
            return {**rec, "status": "pending", "claims": []}
        if not _lock(folder):
            log(f"robustness: {folder} is being run by another process; left pending")
            return {**rec, "status": "pending", "claims": []}
        log(f"robustness: {case.necks.name} necks, {case.integrator}, seed {case.seed} ...")
        run_path.unlink(missing_ok=True)
        try:
            summary, t_an = _simulate(case, st, folder, text)
        except UserError as exc:
            rec.update(status="failed", error=str(exc), claims=[])
            claims_mod.dump_json(path, rec)
            log(f"  failed: {exc}")
            return rec
        finally:
            (folder / LOCK_NAME).unlink(missing_ok=True)
        run = {
            "key": key,
            "wall_run": summary.get("wall_time_total"),
            "wall_analysis": t_an,
            **{k: summary.get(k) for k in ("steps", "mass", "contacts", "shrinkage")},
        }
        claims_mod.dump_json(run_path, run)
    rec.update({k: v for k, v in run.items() if k != "key"})
    if not measure:
        return {**rec, "status": "ran"}
    gamma = config.load_config(folder / "input.toml").material.gamma
    rec["force"] = force_measures(folder / "network.h5", st.force_times, gamma)
    m, rec["wall_measures"] = _run_measures(folder, key)
    rec["claims"] = claim_rows(m, case.integrator) + [
        force_row(rec["force"], t) for t in st.force_times
    ]
    meta = json.loads((folder / "packing.json").read_text())
    rec.update(
        status="complete",
        packing={
            k: meta.get(k) for k in ("N", "seed", "area_fraction", "contacts", "overlap_over_Rp")
        },
    )
    claims_mod.dump_json(path, rec)
    if rec["wall_measures"]:
        log(
            f"  {case.necks.name}/{case.integrator}/seed {case.seed}: run {rec['wall_run']:.1f} "
            f"s, analysis {rec['wall_analysis']:.1f} s, measures {rec['wall_measures']:.1f} s"
        )
    return rec


def study_robustness(
    output: str | Path = "report",
    fast: bool = False,
    settings: Settings | None = None,
    results: str | Path | None = None,
    runs: str | Path | None = None,
    log: Callable[[str], None] = print,
    runs_only: bool = False,
    ready_only: bool = False,
) -> dict[str, Any]:
    """The robustness study: every claim's verdict over seeds and neck states.

    Parameters
    ----------
    output : path
        Report folder: writes ``<output>/robustness/section.md`` (and rewrites ``index.md``).
    fast : bool
        :func:`fast_settings` (what the tests run) unless ``settings`` is given.
    settings : Settings, optional
        What to run (default: 10 overdamped and 3 explicit seeds of ``paper500`` to 2e5 s,
        default and spread necks).
    results : path, optional
        Folder of ``robustness.json``, ``robustness.md`` and ``robustness.png`` (default
        ``<output>/robustness``).
    runs : path, optional
        Cache folder of the runs (default ``<output>/robustness/runs``).
    log : callable
        Progress messages.
    runs_only : bool
        Only run and analyse the cases (no claims, no output files): to fill the cache from
        several processes side by side.
    ready_only : bool
        Run nothing: state the claims over the finished runs only (the others are listed as
        pending), e.g. while other processes fill the cache.

    Returns
    -------
    dict
        ``settings``, ``records`` (per seed, :func:`run_case`), ``table`` (:func:`aggregate`),
        ``across_necks``, ``seconds`` and the paths written.
    """
    from sinternet_studies.index import write_index
    from sinternet_studies.robustness_output import robustness_figure, robustness_markdown, section

    st = (settings or (fast_settings() if fast else Settings())).check()
    folder = Path(output) / "robustness"
    res_dir = Path(results) if results is not None else folder
    root = Path(runs) if runs is not None else folder / "runs"
    res_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    records = [
        run_case(c, st, root, log, measure=not runs_only, ready_only=ready_only) for c in cases(st)
    ]
    if runs_only:
        return {"settings": st, "records": records, "seconds": time.perf_counter() - t0}
    pending = [r for r in records if r["status"] == "pending"]
    records = [r for r in records if r["status"] != "pending"]
    table = aggregate(records, st)
    dep = across_necks(table)
    md = robustness_markdown(table, st)
    png = robustness_figure(records, st, res_dir / "robustness.png")
    out = {
        "settings": {
            **asdict(st),
            "necks": [asdict(s) for s in st.necks],
            "seeds": {k: list(v) for k, v in st.seeds.items()},
        },
        "records": records,
        "table": table,
        "pending": [{k: r[k] for k in ("necks", "integrator", "seed")} for r in pending],
        "across_necks": [{"key": k, "integrator": i, "verdict": v} for (k, i), v in dep.items()],
        "seconds": time.perf_counter() - t0,
        "fast": fast,
        "run_wall_total": float(sum(r.get("wall_run") or 0 for r in records)),
        "analysis_wall_total": float(sum(r.get("wall_analysis") or 0 for r in records)),
    }
    claims_mod.dump_json(res_dir / "robustness.json", out)
    (res_dir / "robustness.md").write_text(section(md, st, out, png, folder) + "\n")
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "section.md").write_text(section(md, st, out, png, folder) + "\n")
    write_index(output)
    out["paths"] = {
        "json": str(res_dir / "robustness.json"),
        "md": str(res_dir / "robustness.md"),
        "png": str(png),
    }
    return out
