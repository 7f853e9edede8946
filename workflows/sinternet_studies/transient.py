"""Study ``transient``: how a new contact forms under explicit DEM with mass scaling.

When a gap closes, the new neck starts with a -> 0: its viscous coefficient c_n = pi a^4 /
(8 Delta_b) is tiny (at most the ``amin`` floor, amin^4 of a sintered neck's), so the full
sintering force F_s = 9/8 pi R_p gamma_s acts on an almost undamped pair.  The inertia-free
(overdamped) neck jumps open at once (h^3 ∝ t); a mass-scaled explicit neck has to be
accelerated first.  The stability bound dt < 2 m / (z c) of explicit DEM is not what limits
accuracy here: every step is stable, but the neck's history is inertial for a while.

The case
--------
Three discs (R = 40 um, the 50-particle benchmark's): 1-2 and 2-3 sinter from h0 = 1e-3 R,
discs 1 and 3 start a gap of 5e-3 R apart (the geometry of ``test_new_contact_forms`` in
``tests/test_overdamped.py``) and touch as the necks grow.  Disc 2 is anchored (not
integrated, at rest) in every run, so that the transient is that of the new neck alone: with
disc 2 free the chain 1-2-3 is also a three-particle hinge (a mechanism: it costs no
dissipation), whose motion would shift the contact time by an amount unrelated to the
transient.  The study measures that hinge too (``free_chain`` in the summary): explicit DEM
converges as m -> 0 to a definite hinge motion, and the overdamped fix with its default
preconditioner (precond globalmass) reproduces it; with 'precond mass' it did not.

Scales
------
With c_n = kappa h^2 (kappa = pi R_p^2 / (2 Delta_b), the Coble neck a^2 = 2 h R_p) and mu the
effective mass of the closing mode, the new contact obeys mu h'' + kappa h^2 h' = F_s from
h = h' = 0.  It has one time and one length scale,

    T = (mu^3 / (kappa F_s^2))^(1/5),    H = F_s T^2 / mu,

and in y = h/H, tau = t/T it is y'' + y^2 y' = 1, i.e. y' + y^3/3 = tau: N_s / F_s = -y''.
The inertia-free solution is y = (3 tau)^(1/3) (the closed form h^3 = 27 gamma Delta_b t /
(4 R_p)).  So the force swings from -F_s through zero to a repulsive peak and decays on T ∝
m^(3/5), and the overlap lags the inertia-free one by ~H ∝ m^(1/5), whatever dt (as long as
dt is stable and << T).  :func:`universal_transient` solves the dimensionless problem;
:func:`inertial_scales` computes T and H for a mass (mu: discs 1 and 3 roll on disc 2,
``mu = (1 + I/(m R^2)) m / (2 cos^2 theta)``, theta the angle between the rolling direction
and the line 1-3), together with the floor time m / (2 c_n(amin)) that the naive estimate
would give.

The study lives in four modules: :mod:`~sinternet_studies.transient_scales` (the case and its
inertial scales), :mod:`~sinternet_studies.transient_runs` (the three-disc simulation and its
measures), :mod:`~sinternet_studies.transient_report` (CSV, figures, section) and this one (the
study's runs and summary).  Every public name of the four is importable from here.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from sinternet import physics
from sinternet_studies.common import AMIN, fit_slope, rule_mass, simulate, write_csv, write_json
from sinternet_studies.index import write_index
from sinternet_studies.transient_report import (
    figure_curves,
    figure_scaled,
    section_transient,
    write_traces,
)
from sinternet_studies.transient_runs import Trace, run_three_discs, transient_metrics
from sinternet_studies.transient_scales import (
    INERTIA,
    TRANSIENT_GAP_OVER_R,
    TRANSIENT_H0_OVER_R,
    TRANSIENT_RADIUS,
    closing_mode_mass,
    inertial_scales,
    three_discs,
    universal_transient,
)

__all__ = [
    "AMIN",
    "INERTIA",
    "MASS_DIVISORS",
    "OD_FIXED_DTS",
    "REFERENCE_OD",
    "TRANSIENT_GAP_OVER_R",
    "TRANSIENT_H0_OVER_R",
    "TRANSIENT_RADIUS",
    "Trace",
    "closing_mode_mass",
    "inertial_scales",
    "run_three_discs",
    "study_transient",
    "three_discs",
    "transient_metrics",
    "universal_transient",
]

#: Reference settings of ``fix sinter/overdamped`` (full, fast): tol, adaptive, hfloor; its
#: check halves adaptive.  hfloor is small because 'gaps land' puts a new contact down with the
#: overlap 0.1 x adaptive x hfloor x R_p, reached at the closing speed: the new neck starts that much
#: late (measured in this study for coarser settings).
REFERENCE_OD = {
    False: {"tol": 1e-12, "adaptive": 1e-3, "hfloor": 1e-7},
    True: {"tol": 1e-12, "adaptive": 3e-3, "hfloor": 1e-7},
}
#: Fixed steps (s) of the overdamped integrator compared.
OD_FIXED_DTS = (0.1, 1.0)
#: Mass divisors of the explicit series: m = rule mass (dt = 1 s) / k, run at dt = 1 s / k.
MASS_DIVISORS = {False: (1, 4, 16, 64, 256), True: (1, 16, 256)}


def study_transient(
    output: str | Path = "report", fast: bool = False, log: Callable[[str], None] = print
) -> dict[str, Any]:
    """Study: the new-contact transient of explicit DEM with mass scaling (three discs).

    Explicit DEM (``fix nve/sphere``) with masses m = m_1 / k (m_1: the stability-rule mass of
    dt = 1 s for the necks at contact, safety 0.5) at dt = 1 s / k, and one run at m_1 with
    dt = 1/16 s (the mass, not the step, sets the transient), against the overdamped
    integrator at tight settings (the reference) and tighter still (its own check).

    Parameters
    ----------
    output : path
        Report folder (writes ``<output>/transient/``).
    fast : bool
        k = 1, 16, 256; a looser reference; the free-chain check with three masses.
    log : callable
        Progress messages.

    Returns
    -------
    dict
        ``runs`` (per run: settings, status, dt over the stability bound at contact,
        :func:`transient_metrics`, the derived scales), ``universal``
        (:func:`universal_transient` measures), ``reference_check`` (the reference against
        the tighter run), ``slopes`` (log-log slopes of the deviation and of the release time
        against the mass), ``free_chain``, ``fast``, ``seconds``.
    """
    out = Path(output) / "transient"
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    x, r = three_discs()
    od_ref = dict(REFERENCE_OD[fast])
    od_tight = {**od_ref, "adaptive": od_ref["adaptive"] / 2}
    uni = universal_transient()
    probe = _probe(x, r)
    window = probe["window"]
    ref, tight, runs = _reference_runs(x, r, od_ref, od_tight, window, log)
    traces = [ref, tight]
    for tr, row in _overdamped_series(x, r, window, ref, log):
        traces.append(tr)
        runs.append(row)
    for tr, row in _explicit_series(x, r, probe, window, ref, fast, log):
        traces.append(tr)
        runs.append(row)
    summary = _summary(fast, probe, od_ref, od_tight, ref, uni, runs)
    summary["free_chain"] = _free_chain(fast, log)
    write_csv(out / "transient_runs.csv", runs)
    write_traces(out / "transient_traces.csv", traces)
    figs = [
        figure_curves(traces, ref, runs, window, out / "transient_curves.png").name,
        figure_scaled(traces, ref, runs, uni, window, x, out / "transient_scaled.png").name,
    ]
    summary["figures"] = figs
    summary["seconds"] = time.perf_counter() - t0
    write_json(out / "summary.json", summary)
    (out / "section.md").write_text(section_transient(summary))
    write_index(output)
    return summary


def _probe(x: np.ndarray, r: np.ndarray) -> dict[str, float]:
    """The necks at contact from a quick overdamped run, the rule mass m1 and the window.

    The window is many T of the heaviest explicit run (T from the necks' scales at contact).
    """
    R = TRANSIENT_RADIUS
    probe = run_three_discs(
        x,
        r,
        integrator="overdamped",
        dt=1e-3,
        window=1.0,
        od={"tol": 1e-8, "adaptive": 0.03, "hfloor": 1e-3},
        label="probe",
    )
    if not probe.ok:
        raise RuntimeError(f"transient: the three discs did not touch: {probe.message}")
    tc = probe.contact_time()
    h12_c = float(np.interp(tc, probe.t, probe.h12))
    c12 = physics.normal_viscosity(h12_c, R)
    m1 = rule_mass(1.0, c12, 2.0)
    mu1 = closing_mode_mass(x, m1)
    return {"h12_c": h12_c, "c12": c12, "m1": m1, "window": 15.0 * inertial_scales(mu1, R)["T"]}


def _od_label(od: Mapping[str, Any]) -> str:
    """``overdamped tol 1e-12, adaptive 0.001, ...``: a run's label from its fix keywords."""
    return "overdamped " + ", ".join(f"{k} {v:g}" for k, v in od.items())


def _reference_runs(
    x: np.ndarray,
    r: np.ndarray,
    od_ref: Mapping[str, Any],
    od_tight: Mapping[str, Any],
    window: float,
    log: Callable[[str], None],
) -> tuple[Trace, Trace, list[dict[str, Any]]]:
    """The overdamped reference, its tighter check, and their rows (each against the other)."""
    ref = run_three_discs(
        x,
        r,
        integrator="overdamped",
        dt=1e-3,
        window=window,
        od=od_ref,
        label=_od_label(od_ref) + " (reference)",
    )
    tight = run_three_discs(
        x,
        r,
        integrator="overdamped",
        dt=1e-3,
        window=window,
        od=od_tight,
        label=_od_label(od_tight) + " (check)",
    )
    if not (ref.ok and tight.ok):
        raise RuntimeError(
            f"transient: overdamped reference failed: {ref.message or tight.message}"
        )
    log(f"transient: reference done (contact at {ref.contact_time():.4g} s)")
    runs: list[dict[str, Any]] = []
    for od_tr, od, other in ((ref, od_ref, tight), (tight, od_tight, ref)):
        runs.append(
            {
                "label": od_tr.label,
                "integrator": "overdamped",
                "series": "reference",
                **od,
                "dt": float("nan"),
                "status": od_tr.status,
                "steps": od_tr.steps,
                "wall": od_tr.wall,
                **transient_metrics(od_tr, other, window, None),
            }
        )
    return ref, tight, runs


def _overdamped_series(
    x: np.ndarray, r: np.ndarray, window: float, ref: Trace, log: Callable[[str], None]
) -> list[tuple[Trace, dict[str, Any]]]:
    """The overdamped integrator as it is used, against the reference.

    The driver's defaults (sinternet run, in.sinter), adaptive 0.03 with the fix's own defaults
    otherwise, and fixed steps.
    """
    from sinternet.config import RunConfig

    R = TRANSIENT_RADIUS
    rc = RunConfig()
    others = [
        (
            "driver default",
            {"tol": rc.od_tol, "adaptive": rc.od_adaptive, "hfloor": rc.od_hfloor},
            1e-3,
        ),
        ("adaptive 0.03, the fix's defaults otherwise", {"adaptive": 0.03}, 1e-3),
    ]
    others += [(f"fixed dt {dt:g} s", {"tol": 1e-8}, dt) for dt in OD_FIXED_DTS]
    done = []
    for series, od, dt in others:
        tr = run_three_discs(
            x,
            r,
            integrator="overdamped",
            dt=dt,
            window=window,
            od=od,
            label=f"{_od_label(od)} ({series})",
        )
        row = {
            "label": tr.label,
            "integrator": "overdamped",
            "series": series,
            **od,
            "dt": dt if "adaptive" not in od else float("nan"),
            "status": tr.status,
            "message": tr.message,
            "steps": tr.steps,
            "wall": tr.wall,
        }
        if tr.ok:
            row.update(transient_metrics(tr, ref, window, None))
            k = np.flatnonzero(tr.h13 > 0)
            row["landing_overlap_over_R"] = float(tr.h13[k[0]] / R) if len(k) else float("nan")
            row["landing_delay"] = (
                float(tr.t[k[0]] - ref.contact_time()) if len(k) else float("nan")
            )
        done.append((tr, row))
        log(f"transient: {tr.label}: {tr.status}")
    return done


def _explicit_series(
    x: np.ndarray,
    r: np.ndarray,
    probe: Mapping[str, float],
    window: float,
    ref: Trace,
    fast: bool,
    log: Callable[[str], None],
) -> list[tuple[Trace, dict[str, Any]]]:
    """Explicit DEM at m1 / k with dt = 1/k s, and at m1 with dt = 1/16 s, against the reference."""
    R = TRANSIENT_RADIUS
    m1, c12 = probe["m1"], probe["c12"]
    plan = [(f"explicit m1/{k}, dt 1/{k} s", m1 / k, 1.0 / k) for k in MASS_DIVISORS[fast]]
    plan.append(("explicit m1, dt 1/16 s", m1, 1.0 / 16))
    done = []
    for label, mass, dt in plan:
        tr = run_three_discs(
            x, r, integrator="explicit", mass=mass, dt=dt, window=window, label=label
        )
        sc = inertial_scales(closing_mode_mass(x, mass), R)
        row = {
            "label": label,
            "integrator": "explicit",
            "series": "rule mass" if "m1/" in label else "fixed mass",
            "mass": mass,
            "dt": dt,
            "status": tr.status,
            "message": tr.message,
            "steps": tr.steps,
            "wall": tr.wall,
            "T": sc["T"],
            "H": sc["H"],
            "mu": sc["mu"],
            "tau_floor": sc["tau_floor"],
            "dt_over_T": dt / sc["T"],
            "dt_over_bound_contact": dt / physics.explicit_stable_dt(mass, c12, 2.0),
        }
        if tr.ok:
            row.update(transient_metrics(tr, ref, window, sc))
        done.append((tr, row))
        log(f"transient: {label}: {tr.status}")
    return done


def _summary(
    fast: bool,
    probe: Mapping[str, float],
    od_ref: Mapping[str, Any],
    od_tight: Mapping[str, Any],
    ref: Trace,
    uni: Mapping[str, Any],
    runs: list[dict[str, Any]],
) -> dict[str, Any]:
    """The study's summary (without ``free_chain``, ``figures`` and ``seconds``)."""
    R = TRANSIENT_RADIUS
    rule = sorted(
        [q for q in runs if q.get("series") == "rule mass" and q["status"] == "ok"],
        key=lambda q: q["mass"],
    )
    slopes = {
        key: fit_slope([q["mass"] for q in rule], [q[key] for q in rule])
        for key in ("dev_max", "s_release", "s_peak", "decay")
    }
    chk = runs[0]
    return {
        "fast": fast,
        "geometry": {
            "R": R,
            "h0_over_R": TRANSIENT_H0_OVER_R,
            "gap_over_R": TRANSIENT_GAP_OVER_R,
            "anchor_middle": True,
            "amin": AMIN,
        },
        "m1": probe["m1"],
        "c12_contact": probe["c12"],
        "h12_contact_over_R": probe["h12_c"] / R,
        "window": probe["window"],
        "reference": od_ref,
        "check": od_tight,
        "t_contact_reference": ref.contact_time(),
        "reference_check": {
            k: chk.get(k) for k in ("dev_max", "lead_max", "N_abs_max", "t_contact_shift")
        },
        "universal": {k: v for k, v in uni.items() if not isinstance(v, np.ndarray)},
        "slopes": slopes,
        "runs": runs,
        # the derived scales' own exponents, H ∝ m^(1/5) and T ∝ m^(3/5)
        "predicted_slopes": {
            "dev_max": fit_slope([q["mass"] for q in rule], [q["H"] for q in rule]),
            "time": fit_slope([q["mass"] for q in rule], [q["T"] for q in rule]),
        },
    }


def _free_chain(fast: bool, log: Callable[[str], None]) -> dict[str, Any]:
    """Discs 1-2-3 with disc 2 free, to 100 s: explicit DEM as m -> 0 against the overdamped
    fix, on the hinge of the chain (the gap 1-3 and the angle at disc 2)."""
    x, r = three_discs()
    R = TRANSIENT_RADIUS
    T = 100.0
    h_end = float(physics.two_particle_overlap(T, TRANSIENT_H0_OVER_R * R, R))
    m1 = rule_mass(1.0, physics.normal_viscosity(h_end, R), 2.0)

    def geometry(pos: np.ndarray) -> tuple[float, float]:
        gap = (float(np.linalg.norm(pos[0] - pos[2])) - 2 * R) / R
        u, v = pos[0] - pos[1], pos[2] - pos[1]
        ang = math.degrees(math.acos(float(u @ v) / float(np.linalg.norm(u) * np.linalg.norm(v))))
        return gap, ang

    rows = []
    for k in (1, 16, 256) if fast else (1, 4, 16, 64, 256, 1024):
        res = simulate(x, r, mass=m1 / k, dt=0.5 / k, times=[T], amin=AMIN, checks=2)
        if res.ok:
            g, a = geometry(res.snapshots[-1].pos)
            rows.append(
                {
                    "integrator": "explicit",
                    "mass": m1 / k,
                    "dt": 0.5 / k,
                    "gap13_over_R": g,
                    "angle_deg": a,
                    "status": res.status,
                }
            )
        else:
            rows.append(
                {
                    "integrator": "explicit",
                    "mass": m1 / k,
                    "dt": 0.5 / k,
                    "status": res.status,
                    "message": res.message,
                }
            )
    for A in (1e-2, 3e-3):
        res = simulate(
            x,
            r,
            mass=1.0,
            dt=1e-3,
            times=[T],
            integrator="overdamped",
            od={"tol": 1e-12, "adaptive": A, "hfloor": 1e-3},
            amin=AMIN,
            checks=1,
        )
        g, a = geometry(res.snapshots[-1].pos) if res.ok else (float("nan"), float("nan"))
        rows.append(
            {
                "integrator": "overdamped",
                "adaptive": A,
                "gap13_over_R": g,
                "angle_deg": a,
                "status": res.status,
            }
        )
    ex = [q for q in rows if q["integrator"] == "explicit" and q["status"] == "ok"]
    od = [q for q in rows if q["integrator"] == "overdamped" and q["status"] == "ok"]
    # Richardson-style estimate of the m -> 0 limit from the two lightest runs (error ~ m^p,
    # p from the three lightest)
    lim = float("nan")
    if len(ex) >= 3:
        g = [q["gap13_over_R"] for q in ex[-3:]]
        d1, d2 = g[1] - g[0], g[2] - g[1]
        lim = g[2] + d2 * (d2 / d1) / (1 - d2 / d1) if d1 != 0 and 0 < d2 / d1 < 1 else g[2]
    log("transient: free chain done")
    return {
        "T": T,
        "rows": rows,
        "explicit_limit_gap13_over_R": lim,
        "overdamped_gap13_over_R": od[-1]["gap13_over_R"] if od else float("nan"),
        "overdamped_change_with_A": abs(od[0]["gap13_over_R"] - od[-1]["gap13_over_R"])
        if len(od) == 2
        else float("nan"),
    }
