"""Robustness of the paper's claims over packings: "holds in k of n seeds", per neck state.

The paper sintered one layer.  This study sinters many: the ``paper500`` preset (or a smaller
layer in fast mode) for several seeds, with two initial neck states,

* ``default``: the packer's necks (every contact within a few % of h0 = 1e-3 R),
* ``spread``: necks spread log-uniformly over a ratio S of overlaps around a smaller h0
  (``h0 3.16e-4, spread 10``: 1e-4 to 1e-3 R; ``packing.random_packing(h0_spread=S)``),

and with both integrators (explicit DEM at the pipeline's settings, the inertia-free
overdamped integrator).  Every run is analysed (:func:`sinternet.analyze.analyze_run`) and its
claims are evaluated by :mod:`sinternet.report.claims` through :func:`claim_rows`, a thin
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
import subprocess
import sys
import time
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from sinternet.errors import UserError
from sinternet.report import claims as claims_mod
from sinternet.report.common import fmt, write_json

#: The integrators, in the order of the table's columns.
INTEGRATORS = ("explicit", "overdamped")
#: Name of the per-run result file in a case folder.
MEASURES_NAME = "measures.json"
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
    seeds: Mapping[str, tuple[int, ...]] = field(default_factory=lambda: {
        "explicit": (0, 1, 2), "overdamped": tuple(range(10))})
    necks: tuple[NeckState, ...] = (DEFAULT_NECKS, SPREAD_NECKS)
    force_times: tuple[float, ...] = (1.0e4, 1.0e5)
    np: int = 1

    def check(self) -> "Settings":
        """Validate; raises :class:`UserError` naming the setting to change."""
        if not self.tend > 0 or not self.frame_dt > 0 or self.frame_dt > self.tend:
            raise UserError(f"robustness: need 0 < frame interval ({self.frame_dt:g} s) <= "
                            f"tend ({self.tend:g} s)")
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
    return Settings(n=60, tend=3.0e4, frame_dt=2.5e3,
                    seeds={"explicit": (0, 1), "overdamped": (0, 1)},
                    force_times=(1.0e4, 3.0e4))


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
        return {"preset": st.preset, "n": st.n, "tend": st.tend, "frames": st.frames,
                "seed": self.seed, "integrator": self.integrator,
                "h0_over_R": self.necks.h0_over_R, "h0_spread": self.necks.h0_spread}


def cases(st: Settings) -> list[Case]:
    """Every case of the study, cheapest first (overdamped before explicit)."""
    order = sorted(st.seeds, key=lambda i: INTEGRATORS.index(i), reverse=True)
    return [Case(seed, necks, integ) for integ in order for necks in st.necks
            for seed in st.seeds[integ]]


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


def _prepare(case: Case, st: Settings, folder: Path) -> tuple[dict[str, Any], str, Any]:
    """The run key of a case (its packing and config, hashed), its config text and packing."""
    from sinternet import cli, packing

    folder.mkdir(parents=True, exist_ok=True)
    pk = packing.make_preset(st.preset, seed=case.seed, **_packing_overrides(case, st))
    new = folder / "packing.new.data"
    packing.write_data(pk, new)
    text = cli.pipeline_config(st.tend, st.frames, st.preset, case.seed, case.integrator)
    key = {**case.key(st), "packing_sha": _sha(new.read_bytes()), "config_sha": _config_sha(text),
           "np": st.np}
    return key, text, pk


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
        k: v for k, v in key.items() if k != "config_sha"}
    return same and _config_sha((folder / "input.toml").read_text()) == key["config_sha"]


def _simulate(folder: Path, text: str, pk: Any, np_: int) -> tuple[dict[str, Any], float]:
    """Run and analyse a prepared case in ``folder``: the run's summary, the analysis time."""
    from sinternet import config, driver, packing
    from sinternet.analyze import analyze_run

    (folder / "packing.new.data").replace(folder / "packing.data")
    packing.write_metadata(pk, folder / "packing.json")
    (folder / "input.toml").write_text(text)
    if np_ == 1:
        cfg = config.load_config(folder / "input.toml")
        summary = driver.run(cfg, folder, quiet=True, force=True, input_text=text)
    else:
        from sinternet.lammps_env import mpiexec_command, subprocess_env

        exe = Path(sys.executable).parent / "sinternet"
        cmd = mpiexec_command(np_) + [str(exe) if exe.exists() else "sinternet", "run",
                                      str(folder / "input.toml"), "--output", str(folder),
                                      "--force", "--quiet"]
        proc = subprocess.run(cmd, env=subprocess_env(), capture_output=True, text=True)
        if proc.returncode != 0:
            tail = (proc.stderr.strip().splitlines() or ["(no message)"])[-1]
            raise UserError(f"the run in {folder} failed: {tail}")
        summary = json.loads((folder / "summary.json").read_text())
    t0 = time.perf_counter()
    analyze_run(folder, folder / "network.h5", progress=False)
    return summary, time.perf_counter() - t0


def force_measures(h5: str | Path, times: Sequence[float], gamma: float
                   ) -> dict[str, float]:
    """The size of the force network at given times, in units of the sintering force.

    Parameters
    ----------
    h5 : path
        An analysis file of :func:`sinternet.analyze.analyze_run`.
    times : sequence of float
        Times in s; each is read from the analysed frame nearest to it (NaN when that frame is
        further from it than half the frame interval, e.g. after the end of the run).
    gamma : float
        Surface energy (J/m^2) of the run: F_s = 9/8 pi R_p gamma per contact.

    Returns
    -------
    dict
        ``mean_absN_Fs@T`` (<|N_s|/F_s> over the contacts), ``max_absN_Fs@T`` and
        ``frac_attractive@T`` (N_s < 0) for each time T (formatted with ``%g``).
    """
    from sinternet import store

    t = np.asarray(store.read_series(h5)["time"], dtype=float)
    half = 0.5 * float(np.median(np.diff(t))) if len(t) > 1 else math.inf
    out: dict[str, float] = {}
    for T in times:
        k = int(np.argmin(np.abs(t - T)))
        vals = (math.nan, math.nan, math.nan)
        if abs(t[k] - T) <= half * (1 + 1e-9):
            fr = store.read_frame(h5, k)
            row = {int(v): q for q, v in enumerate(np.asarray(fr["ids"]))}
            c, rad = fr["contacts"], np.asarray(fr["radius"], dtype=float)
            ri = rad[[row[int(v)] for v in c["id1"]]]
            rj = rad[[row[int(v)] for v in c["id2"]]]
            f_s = 9.0 / 8.0 * math.pi * gamma * 2 * ri * rj / (ri + rj)
            n = np.asarray(c["N_s"], dtype=float)
            if len(n):
                vals = (float(np.mean(np.abs(n) / f_s)), float(np.max(np.abs(n) / f_s)),
                        float(np.mean(n < 0)))
        for name, v in zip(("mean_absN_Fs", "max_absN_Fs", "frac_attractive"), vals):
            out[f"{name}@{T:g}"] = v
    return out


# ------------------------------------------------------------- the claims of one run


def _div(a: Any, b: Any) -> float:
    try:
        a, b = float(a), float(b)
    except (TypeError, ValueError):
        return math.nan
    return a / b if (math.isfinite(a) and math.isfinite(b) and b > 0) else math.nan


def _get(m: Mapping[str, Any], *path: str) -> float:
    for p in path:
        if not isinstance(m, Mapping) or p not in m:
            return math.nan
        m = m[p]
    try:
        return float(m)
    except (TypeError, ValueError):
        return math.nan


def _share(t: Mapping[str, Any], a: str, b: str) -> float:
    """t[a] / (t[a] + t[b])."""
    return _div(_get(t, a), _get(t, a) + _get(t, b))


#: Rows of the claims table not stated per run here: the 50-particle benchmarks (Fig. 1, 2 and
#: the threshold match) and those of the refined windows (``sinternet refine``: Fig. 6 dense,
#: 7 and 8), which the study does not run.
EXCLUDED = ("fig1", "fig2", "threshold", "fig6dense", "fig7", "fig8")


def _measure(key: str, m: Mapping[str, Any]) -> tuple[str, float, float, bool]:
    """The number a claim row's verdict compares with its threshold: (what, threshold, value,
    log scale); NaN for rows without one."""
    from sinternet.report import claim_rows as cr

    base, _, f = key.partition("@")
    t = (m.get("thresholds") or {}).get(f, {}) if f else {}
    f4, rg = m.get("fig4") or {}, m.get("rings") or {}
    t1 = (m.get("thresholds") or {}).get("1", {})
    table: dict[str, tuple[str, float, Callable[[], float], bool]] = {
        "fig3": ("Mann-Whitney p (kept pores larger)", cr.ALPHA,
                 lambda: _get(m, "fig3", "p"), True),
        "fig4": ("attractive fraction near 5000 s minus near 25000 s", cr.SHIFT_DROP,
                 lambda: _get(f4, "frac_attractive_5000") - _get(f4, "frac_attractive_25000"),
                 False),
        "fig4cv": ("CV of |N_s| late / early", cr.CV_RATIO,
                   lambda: _div(f4.get("cv_late"), f4.get("cv_early")), False),
        "fig5": ("median of a frame's largest ring (particles)", cr.LARGEST_RING[0],
                 lambda: _get(rg, "largest_per_frame_median"), False),
        "fig6": ("median F_in/F_on", 1.0, lambda: _get(rg, "ratio_median"), False),
        "fig6small": ("Mann-Whitney p (7-particle rings closer to 1)", cr.ALPHA,
                      lambda: _get(rg, "dev_p"), True),
        "fig6life": ("log-rank p (rings outlive chains)", cr.ALPHA,
                     lambda: _get(t, "lifetimes", "p"), True),
        "fig7far": ("Mann-Whitney p (new high forces farther)", cr.ALPHA,
                    lambda: _get(t, "distance_p"), True),
        "fig8opp": ("fraction of decayed chains with an opposite-sign high force", cr.MOST,
                    lambda: _div(t.get("decayed_opposite"), t.get("decayed_chains")), False),
        "fig9": ("fraction of the new contacts with a high force", cr.NEW_HIGH,
                 lambda: _div(t.get("new_high"), t.get("new_contacts")), False),
        "fig9split": ("repulsive share of the new high forces", cr.REPULSIVE_MAJORITY,
                      lambda: _share(t, "new_high_repulsive", "new_high_attractive"), False),
        "fig9age": ("change of the repulsive share one frame later", cr.AGE_SHIFT,
                    lambda: abs(_share(t1, "next_frame_repulsive", "next_frame_attractive")
                                - _share(t1, "new_high_repulsive", "new_high_attractive")), False),
    }
    if base not in table:
        return "-", math.nan, math.nan, False
    name, thr, fn, log = table[base]
    return name, float(thr), fn(), log


def claim_rows(measures: Mapping[str, Any], integrator: str) -> list[dict[str, Any]]:
    """The claims of Fig. 3-9 for one analysed run: verdict and the measure behind it.

    A thin adapter of :func:`sinternet.report.claims.evaluate_claims`: every row that one
    500-particle run can decide (not :data:`EXCLUDED`) for this run alone, with the number
    its verdict compares with a threshold (:func:`_measure`).

    Parameters
    ----------
    measures : mapping
        :func:`sinternet.report.claim_measures.run_measures` of the run.
    integrator : str
        ``explicit`` or ``overdamped``.

    Returns
    -------
    list of dict
        ``key``, ``claim``, ``figure``, ``measured`` (the measure and the criterion),
        ``measure_name``, ``threshold``, ``measure`` (float, NaN when undefined), ``log``,
        ``value`` (text), ``verdict`` (text) and ``class`` (:data:`HOLDS`, :data:`FAILS` or
        :data:`NOT_TESTED`).
    """
    out = []
    for row in claims_mod.evaluate_claims(**{integrator: measures}):
        if row["key"].partition("@")[0] in EXCLUDED:
            continue
        verdict = row[f"{integrator}_verdict"]
        name, thr, value, log = _measure(row["key"], measures)
        out.append({"key": row["key"], "claim": row["claim"], "figure": row["figure"],
                    "measured": f"{row['measured']} (holds: {row['criterion']})",
                    "measure_name": name, "threshold": thr, "measure": value, "log": log,
                    "value": row[f"{integrator}_value"], "verdict": verdict,
                    "class": claims_mod.verdict_class(verdict)})
    return out


def force_row(force: Mapping[str, float], t: float) -> dict[str, Any]:
    """The force-network premise of Fig. 2 and 4-9 as a claim row: <|N_s|>/F_s at time t.

    Holds when <|N_s|>/F_s >= :data:`sinternet.report.claims.FORCE_FLOOR` (below it the
    contacts are balanced to solver noise: no force network).
    """
    m = float(force.get(f"mean_absN_Fs@{t:g}", math.nan))
    floor = claims_mod.FORCE_FLOOR
    if not math.isfinite(m):
        cls, verdict = NOT_TESTED, f"{NOT_TESTED}: no frame at {t:g} s"
    else:
        cls = HOLDS if m >= floor else FAILS
        verdict = cls
    return {"key": f"force@{t:g}", "claim": f"A force network exists at t = {t:g} s",
            "figure": "Fig. 2, 4-9", "measured": f"<|N_s|>/F_s over the contacts at the frame "
            f"nearest {t:g} s (holds: >= {floor:g})", "measure_name": f"<|N_s|>/F_s at {t:g} s",
            "threshold": floor, "measure": m, "log": True,
            "value": f"<|N_s|>/F_s = {fmt(m)}, max "
            f"{fmt(force.get(f'max_absN_Fs@{t:g}'))}, attractive "
            f"{fmt(force.get(f'frac_attractive@{t:g}'))}", "verdict": verdict, "class": cls}


def _code_sha() -> str:
    """A hash of the code that turns an analysed run into claim verdicts."""
    from sinternet.network import events, fates, forces
    from sinternet.report import claim_measures, claim_rows, verdicts

    mods = (claims_mod, claim_rows, claim_measures, verdicts, events, fates, forces,
            sys.modules[__name__])
    return _sha(b"".join(Path(m.__file__).read_bytes() for m in mods))


def run_case(case: Case, st: Settings, root: str | Path,
             log: Callable[[str], None] = print, measure: bool = True) -> dict[str, Any]:
    """Run (or reuse) one case and measure its claims; the per-seed record of the study.

    The run and its analysis are reused when the packing and the config are the same (their
    hashes, ``run.json``); the claims are re-evaluated when their code changed.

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

    Returns
    -------
    dict
        ``seed``, ``necks``, ``integrator``, ``key``, ``status`` (``complete`` or ``failed``),
        ``error``, ``wall_run`` and ``wall_analysis`` (s), ``steps``, ``mass``, ``contacts``,
        ``shrinkage``, ``packing``, ``force`` (:func:`force_measures`) and ``claims``
        (:func:`claim_rows` and a :func:`force_row` per force time); also in ``measures.json``.
    """
    from sinternet import config
    from sinternet.report.claim_measures import run_measures

    folder = case.folder(root)
    key, text, pk = _prepare(case, st, folder)
    mkey = {**key, "force_times": list(st.force_times), "code": _code_sha()}
    path, run_path = folder / MEASURES_NAME, folder / "run.json"
    old = json.loads(path.read_text()) if path.is_file() else {}
    if old.get("key") == mkey and old.get("status") == "complete":
        return old
    run = json.loads(run_path.read_text()) if run_path.is_file() else {}
    rec: dict[str, Any] = {"seed": case.seed, "necks": case.necks.name,
                           "integrator": case.integrator, "key": mkey, "error": None}
    if not _reusable(run, key, folder):
        log(f"robustness: {case.necks.name} necks, {case.integrator}, seed {case.seed} ...")
        run_path.unlink(missing_ok=True)
        try:
            summary, t_an = _simulate(folder, text, pk, st.np)
        except UserError as exc:
            rec.update(status="failed", error=str(exc), claims=[])
            write_json(path, rec)
            log(f"  failed: {exc}")
            return rec
        run = {"key": key, "wall_run": summary.get("wall_time_total"), "wall_analysis": t_an,
               **{k: summary.get(k) for k in ("steps", "mass", "contacts", "shrinkage")}}
        write_json(run_path, run)
    (folder / "packing.new.data").unlink(missing_ok=True)
    if not measure:
        return {**rec, "status": "ran", **{k: v for k, v in run.items() if k != "key"}}
    gamma = config.load_config(folder / "input.toml").material.gamma
    rec["force"] = force_measures(folder / "network.h5", st.force_times, gamma)
    t1 = time.perf_counter()
    m = run_measures(folder / "network.h5")
    rec["claims"] = claim_rows(m, case.integrator) + [force_row(rec["force"], t)
                                                      for t in st.force_times]
    rec["wall_measures"] = time.perf_counter() - t1
    meta = json.loads((folder / "packing.json").read_text())
    rec.update(status="complete", packing={k: meta.get(k) for k in (
        "N", "seed", "area_fraction", "contacts", "overlap_over_Rp")},
        **{k: v for k, v in run.items() if k != "key"})
    write_json(path, rec)
    log(f"  {case.necks.name}/{case.integrator}/seed {case.seed}: run {rec['wall_run']:.1f} s, "
        "analysis {:.1f} s; ".format(rec["wall_analysis"]) +
        ", ".join(f"{c['key']} {c['class']}" for c in rec["claims"]))
    return rec


# ------------------------------------------------------------------ over the seeds


def spread(values: Sequence[float]) -> dict[str, float]:
    """Median, quartiles and range of the finite values (NaN when there is none).

    Returns
    -------
    dict
        ``n_finite``, ``median``, ``q25``, ``q75``, ``min``, ``max``.
    """
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if not len(v):
        return {"n_finite": 0, **{k: math.nan for k in ("median", "q25", "q75", "min", "max")}}
    q25, med, q75 = np.percentile(v, [25, 50, 75])
    return {"n_finite": int(len(v)), "median": float(med), "q25": float(q25),
            "q75": float(q75), "min": float(v.min()), "max": float(v.max())}


def aggregate(records: Sequence[Mapping[str, Any]], st: Settings) -> list[dict[str, Any]]:
    """Per claim, neck state and integrator: in how many seeds the claim holds, and the spread.

    Parameters
    ----------
    records : sequence of dict
        The per-seed records of :func:`run_case`.
    st : Settings
        The study's settings (which seeds belong to which integrator, the neck states).

    Returns
    -------
    list of dict
        ``key``, ``claim``, ``figure``, ``measure_name``, ``threshold``, ``necks``,
        ``integrator``, ``n`` (seeds run), ``holds``, ``fails``, ``not_tested`` (counts,
        failed runs count as not tested), ``seeds_holding``, ``verdict`` ("holds in k of n
        seeds") and the :func:`spread` of the measure.
    """
    keys: dict[str, Mapping[str, Any]] = {}
    for r in records:
        for c in r.get("claims", []):
            keys.setdefault(c["key"], c)
    rows = []
    for key, proto in keys.items():
        for necks in st.necks:
            for integ in INTEGRATORS:
                sel = [r for r in records if r["necks"] == necks.name
                       and r["integrator"] == integ and r["seed"] in st.seeds.get(integ, ())]
                if not sel:
                    continue
                got = [(r["seed"], next((c for c in r.get("claims", []) if c["key"] == key),
                                        None)) for r in sel]
                cls = [c["class"] if c else NOT_TESTED for _, c in got]
                k = cls.count(HOLDS)
                rows.append({
                    "key": key, "claim": proto["claim"], "figure": proto["figure"],
                    "measure_name": proto["measure_name"], "threshold": proto["threshold"],
                    "necks": necks.name, "integrator": integ, "n": len(sel), "holds": k,
                    "fails": cls.count(FAILS), "not_tested": cls.count(NOT_TESTED),
                    "seeds_holding": [s for (s, _), q in zip(got, cls) if q == HOLDS],
                    "verdict": f"holds in {k} of {len(sel)} seeds",
                    **spread([c["measure"] for _, c in got if c])})
    return rows


def across_necks(rows: Sequence[Mapping[str, Any]]) -> dict[tuple[str, str], str]:
    """Whether each claim's verdict depends on the neck state or only on the seed.

    Returns
    -------
    dict
        (claim key, integrator) -> ``"holds in every seed and neck state"``, ``"not tested in
        any seed"``, ``"holds in no seed"``, ``"depends on the necks: holds with <names>
        only"`` (each neck state unanimous, but not the same), or ``"depends on the seed"``
        (some neck state split).
    """
    out: dict[tuple[str, str], str] = {}
    groups: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["key"], r["integrator"]), []).append(r)
    for g, rs in groups.items():
        if all(r["holds"] == r["n"] for r in rs):
            out[g] = "holds in every seed and neck state"
        elif all(r["not_tested"] == r["n"] for r in rs):
            out[g] = "not tested in any seed"
        elif all(r["holds"] == 0 for r in rs):
            out[g] = "holds in no seed"
        elif all(r["holds"] in (0, r["n"]) for r in rs):
            out[g] = "depends on the necks: holds with " + ", ".join(
                r["necks"] for r in rs if r["holds"] == r["n"]) + " only"
        else:
            out[g] = "depends on the seed"
    return out


def study_robustness(output: str | Path = "report", fast: bool = False,
                     settings: Settings | None = None, results: str | Path | None = None,
                     runs: str | Path | None = None, log: Callable[[str], None] = print,
                     runs_only: bool = False) -> dict[str, Any]:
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

    Returns
    -------
    dict
        ``settings``, ``records`` (per seed, :func:`run_case`), ``table`` (:func:`aggregate`),
        ``across_necks``, ``seconds`` and the paths written.
    """
    from sinternet.report.index import write_index
    from sinternet.report.robustness_output import robustness_figure, robustness_markdown, section

    st = (settings or (fast_settings() if fast else Settings())).check()
    folder = Path(output) / "robustness"
    res_dir = Path(results) if results is not None else folder
    root = Path(runs) if runs is not None else folder / "runs"
    res_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    records = [run_case(c, st, root, log, measure=not runs_only) for c in cases(st)]
    if runs_only:
        return {"settings": st, "records": records, "seconds": time.perf_counter() - t0}
    table = aggregate(records, st)
    dep = across_necks(table)
    md = robustness_markdown(table, st)
    png = robustness_figure(records, st, res_dir / "robustness.png")
    out = {"settings": {**asdict(st), "necks": [asdict(s) for s in st.necks],
                        "seeds": {k: list(v) for k, v in st.seeds.items()}},
           "records": records, "table": table,
           "across_necks": [{"key": k, "integrator": i, "verdict": v}
                            for (k, i), v in dep.items()],
           "seconds": time.perf_counter() - t0, "fast": fast,
           "run_wall_total": float(sum(r.get("wall_run") or 0 for r in records)),
           "analysis_wall_total": float(sum(r.get("wall_analysis") or 0 for r in records))}
    write_json(res_dir / "robustness.json", out)
    (res_dir / "robustness.md").write_text(section(md, st, out, png, folder) + "\n")
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "section.md").write_text(section(md, st, out, png, folder) + "\n")
    write_index(output)
    out["paths"] = {"json": str(res_dir / "robustness.json"), "md": str(res_dir / "robustness.md"),
                    "png": str(png)}
    return out
