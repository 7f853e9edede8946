"""The outputs of study ``transient``: the traces CSV, the two figures and the Markdown section."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sinternet import physics
from sinternet_studies.common import fmt, md_table, write_csv
from sinternet_studies.transient_runs import Trace
from sinternet_studies.transient_scales import TRANSIENT_RADIUS, closing_mode_mass, inertial_scales


def write_traces(path: Path, traces: Sequence[Trace]) -> Path:
    """Every sample of every trace, one row each (``s`` is t minus the trace's contact time)."""
    rows = []
    for tr in traces:
        tc = tr.contact_time()
        for k in range(len(tr.t)):
            rows.append(
                {
                    "label": tr.label,
                    "integrator": tr.integrator,
                    "mass": tr.mass,
                    "dt": tr.dt,
                    "t": tr.t[k],
                    "s": tr.t[k] - tc,
                    "h13": tr.h13[k],
                    "h12": tr.h12[k],
                    "N13": tr.N13[k],
                }
            )
    return write_csv(path, rows)


def figure_curves(
    traces: Sequence[Trace],
    ref: Trace,
    runs: Sequence[Mapping[str, Any]],
    window: float,
    path: Path,
) -> Path:
    """Overlap and force of the new contact for every run, and the explicit trends with mass."""
    from sinternet import plots

    R = TRANSIENT_RADIUS
    fs = physics.sintering_force(R)
    tc_ref = ref.contact_time()
    fig, axes = plots.plt.subplots(2, 2, figsize=(10, 7.5))
    explicit = [tr for tr in traces if tr.integrator == "explicit"]
    colours = plots.plt.cm.viridis(np.linspace(0, 0.9, max(1, len(explicit))))
    od_colours = iter(
        ["tab:red", "tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:cyan", "tab:olive"]
    )
    styles = {}
    for tr in traces:
        if tr is ref:
            styles[tr.label] = dict(color="k", ls="-", lw=2.2)
        elif tr.integrator == "overdamped":
            styles[tr.label] = dict(color=next(od_colours), ls="-.", lw=1.1)
        else:
            styles[tr.label] = dict(
                color=colours[explicit.index(tr)], ls="-" if "m1/" in tr.label else "--", lw=1.1
            )
    ax = axes[0, 0]
    for tr in traces:
        sel = (tr.t > tc_ref - 0.2 * window) & (tr.t < tc_ref + window)
        ax.plot(tr.t[sel] - tc_ref, tr.h13[sel] / R, label=tr.label, **styles[tr.label])
    ax.axhline(0, color="grey", lw=0.5)
    # the scale of the reference (runs that jump far past it are clipped: see the log panel)
    top = float(np.max(ref.h13[ref.t < tc_ref + window])) / R
    bottom = float(np.min(ref.h13[ref.t > tc_ref - 0.2 * window])) / R
    ax.set_ylim(bottom - 0.1 * (top - bottom), 1.6 * top)
    ax.set_xlabel("t - t_contact of the reference (s)")
    ax.set_ylabel("h13 / R (negative: gap)")
    ax.set_title("overlap of the new contact 1-3 (runs past the top: see right)", fontsize=9)
    ax.legend(fontsize=5.5, loc="lower right")
    ax = axes[0, 1]
    for tr in traces:
        s, h, _ = tr.after_contact()
        ax.loglog(s, h / R, **styles[tr.label])
    ax.set_xlabel("s = t - t_contact of each run (s)")
    ax.set_ylabel("h13 / R")
    ax.set_title("aligned on each run's contact time", fontsize=9)
    ax = axes[1, 0]
    for tr in traces:
        s, _, N = tr.after_contact()
        ax.semilogx(s, N / fs, **styles[tr.label])
    ax.axhline(0, color="grey", lw=0.5)
    ax.set_xlabel("s (s)")
    ax.set_ylabel("N_s / F_s on the new contact (> 0 repulsive)")
    ax.set_title("force on the new contact", fontsize=9)
    ax = axes[1, 1]
    rule = sorted(
        [q for q in runs if q.get("series") == "rule mass" and q["status"] == "ok"],
        key=lambda q: q["mass"],
    )
    if rule:
        ms = np.array([q["mass"] for q in rule])
        ax.loglog(ms, [q["dev_max"] for q in rule], "o-", label="max |dh13| / h13_ref(window)")
        ax.loglog(ms, [q["s_release"] for q in rule], "s-", label="release time s_release (s)")
        ax.loglog(ms, [q["decay"] for q in rule], "^-", label="decay time of N_s (s)")
        ax.loglog(
            ms,
            [q["T"] for q in rule],
            "k--",
            lw=0.8,
            label="derived T = (mu^3/(kappa F_s^2))^(1/5)",
        )
        chk = next(q for q in runs if q["integrator"] == "overdamped")
        if chk.get("dev_max", 0) > 0:
            ax.axhline(
                chk["dev_max"],
                color="tab:red",
                ls=":",
                lw=1,
                label="overdamped reference vs its check",
            )
    ax.set_xlabel("disc mass m (kg)")
    ax.set_title("explicit DEM, rule mass m1/k at dt = 1/k s", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=6)
    return plots.save(fig, path)


def figure_scaled(
    traces: Sequence[Trace],
    ref: Trace,
    runs: Sequence[Mapping[str, Any]],
    uni: Mapping[str, Any],
    window: float,
    x: np.ndarray,
    path: Path,
) -> Path:
    """The explicit runs in units of their derived scales T and H, with the universal curve."""
    from sinternet import plots

    R = TRANSIENT_RADIUS
    fs = physics.sintering_force(R)
    fig, axes = plots.plt.subplots(1, 2, figsize=(10, 4))
    for tr in traces:
        if tr.integrator != "explicit" or not tr.ok:
            continue
        sc = inertial_scales(closing_mode_mass(x, tr.mass), R)
        s, h, N = tr.after_contact()
        sr, hr, _ = ref.after_contact()
        axes[0].semilogx(s / sc["T"], N / fs, lw=1, label=tr.label)
        axes[1].semilogx(s / sc["T"], (np.interp(s, sr, hr) - h) / sc["H"], lw=1, label=tr.label)
    tau = uni["tau"]
    sel = tau > 1e-3
    axes[0].semilogx(tau[sel], uni["N"][sel], "k--", lw=1.5, label="y'' + y^2 y' = 1 (derived)")
    axes[1].semilogx(
        tau[sel], (uni["y_qs"] - uni["y"])[sel], "k--", lw=1.5, label="(3 tau)^(1/3) - y (derived)"
    )
    axes[0].set_xlabel("s / T")
    axes[0].set_ylabel("N_s / F_s")
    axes[0].set_title("force on the new contact in units of the derived scales", fontsize=9)
    axes[1].set_xlabel("s / T")
    axes[1].set_ylabel("(h13_ref - h13) / H  (lag of the new neck)")
    axes[1].set_title("lag of the new neck behind the overdamped reference", fontsize=9)
    for ax in axes:
        ax.axhline(0, color="grey", lw=0.5)
        ax.set_xlim(1e-2, float(tau[-1]))
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6)
    return plots.save(fig, path)


def section_transient(s: Mapping[str, Any]) -> str:
    """The Markdown section of study ``transient`` from its summary.

    Parameters
    ----------
    s : mapping
        The summary of :func:`sinternet_studies.transient.study_transient`.

    Returns
    -------
    str
        The section text (``## The new-contact transient`` ...), ending with a newline.
    """
    L = _intro(s) + _run_tables(s["runs"]) + _findings(s) + _free_chain_part(s)
    return "\n".join(L) + "\n"


def _intro(s: Mapping[str, Any]) -> list[str]:
    """The case, the settings and the derived scales (the section's first paragraphs)."""
    R = s["geometry"]["R"]
    uni = s["universal"]
    L = ["## The new-contact transient", ""]
    if s["fast"]:
        L += [
            "*Fast mode: three masses and a looser reference; rerun `sinternet report "
            "transient` for the full study.*",
            "",
        ]
    ref, check = s["reference"], s["check"]
    L += [
        f"Three copper discs of R = {R * 1e6:g} um: necks 1-2 and 2-3 sinter from h0 = "
        f"{fmt(s['geometry']['h0_over_R'])} R; discs 1 and 3 start "
        f"{fmt(s['geometry']['gap_over_R'])} R apart and touch at t = "
        f"{fmt(s['t_contact_reference'], 4)} s (overdamped reference), the necks then at "
        f"h12 = {fmt(s['h12_contact_over_R'])} R (from a quick overdamped probe run; the rule "
        "mass below is computed for these necks). Disc 2 is anchored (see the free chain "
        f"below); amin = {s['geometry']['amin']} in every run. Explicit DEM (`fix "
        f"nve/sphere`): the mass m1 = {fmt(s['m1'], 3)} kg (the stability rule for dt = 1 s "
        "with the necks at contact, safety 0.5) divided by k, at dt = 1/k s, and m1 at dt = "
        "1/16 s. Reference: `fix sinter/overdamped` tol "
        f"{ref['tol']:g}, adaptive {ref['adaptive']:g}, hfloor {ref['hfloor']:g}, checked "
        f"against adaptive {check['adaptive']:g}. Every run is aligned on its own contact "
        "time (s = t - t_c, t_c where h13 crosses zero); the comparison window is "
        f"{fmt(s['window'])} s after contact. Deviation: max over s of |h13 - h13_ref| over "
        "h13_ref at the end of the window; lead: the same for the run ahead of the reference "
        "only (an overshoot of the overlap proper).",
        "",
        "![curves](transient/transient_curves.png)",
        "",
        "![scaled](transient/transient_scaled.png)",
        "",
        "**Derived scales.** The new neck obeys mu h'' + kappa h^2 h' = F_s (c_n = kappa h^2, "
        "kappa = pi R_p^2/(2 Delta_b); mu the mass of the closing mode, discs 1 and 3 rolling "
        "on disc 2: mu = 1.4 m/(2 cos^2 theta)). It has one time and one length, "
        "T = (mu^3/(kappa F_s^2))^(1/5) and H = F_s T^2/mu: the transient lasts ∝ m^(3/5) and "
        "the neck lags by ∝ m^(1/5), whatever the step. In these units (y'' + y^2 y' = 1, "
        f"solved numerically) N_s/F_s starts at -1, turns repulsive at s = "
        f"{uni['tau_release']:.3g} T, peaks at +{uni['N_peak']:.3g} at {uni['tau_peak']:.3g} T "
        f"and falls to 1/e of that {uni['tau_decay']:.3g} T later, with "
        f"{uni['sign_changes']} sign change: one swing, no ringing (linearised about the "
        "quasi-static neck, the stiffness is k = 2 F_s/h and the damping ratio "
        f"zeta^2 = y^5/8, so the neck is underdamped only while h < {8**0.2:.3g} H, i.e. "
        "during the first swing); the overlap lags the inertia-free (3 tau)^(1/3) by at most "
        f"{uni['lag_max']:.3g} H. The naive scale m/c_n(amin) of the amin floor (tau_floor) is "
        "orders of magnitude longer than the transient: the neck leaves the floor long "
        "before it.",
        "",
    ]
    return L


def _run_tables(runs: Sequence[Mapping[str, Any]]) -> list[str]:
    """The tables of the explicit and of the overdamped runs."""
    L: list[str] = []
    ex = [q for q in runs if q["integrator"] == "explicit"]
    L += [
        "**Explicit DEM** (N_s on the new contact; the reference's stays balanced):",
        "",
        md_table(
            [
                "run",
                "mass (kg)",
                "dt (s)",
                "dt / bound at contact",
                "T (s)",
                "status",
                "contact shift (s)",
                "deviation",
                "lead",
                "N_s min / F_s",
                "N_s peak / F_s",
                "sign changes",
                "release s (s)",
                "release / T",
                "peak / T",
                "decay (s)",
                "decay / T",
                "max \\|dh\\| / H",
                "tau_floor (s)",
                "wall (s)",
            ],
            [
                [
                    q["label"],
                    fmt(q.get("mass")),
                    fmt(q.get("dt")),
                    fmt(q.get("dt_over_bound_contact")),
                    fmt(q.get("T")),
                    q["status"],
                    fmt(q.get("t_contact_shift")),
                    fmt(q.get("dev_max")),
                    fmt(q.get("lead_max")),
                    fmt(q.get("N_min")),
                    fmt(q.get("N_peak")),
                    fmt(q.get("sign_changes")),
                    fmt(q.get("s_release")),
                    fmt(q.get("s_release_over_T")),
                    fmt(q.get("s_peak_over_T")),
                    fmt(q.get("decay")),
                    fmt(q.get("decay_over_T")),
                    fmt(q.get("dev_max_over_H")),
                    fmt(q.get("tau_floor")),
                    fmt(q.get("wall")),
                ]
                for q in ex
            ],
        ),
        "",
    ]
    od = [q for q in runs if q["integrator"] == "overdamped"]
    L += [
        "**Overdamped integrator** (the reference and its check against each other, every "
        "other run against the reference):",
        "",
        md_table(
            [
                "run",
                "steps",
                "status",
                "contact shift (s)",
                "first overlap / R",
                "landing - reference contact (s)",
                "deviation",
                "lead",
                "\\|N_s\\| max / F_s",
                "wall (s)",
            ],
            [
                [
                    q["label"],
                    fmt(q.get("steps")),
                    q["status"],
                    fmt(q.get("t_contact_shift")),
                    fmt(q.get("landing_overlap_over_R")),
                    fmt(q.get("landing_delay")),
                    fmt(q.get("dev_max")),
                    fmt(q.get("lead_max")),
                    fmt(q.get("N_abs_max")),
                    fmt(q.get("wall")),
                ]
                for q in od
            ],
        ),
        "",
    ]
    return L


def _findings(s: Mapping[str, Any]) -> list[str]:
    """What the runs show: the explicit trends, the bound, the reference, the
    overdamped integrator's own new-contact errors."""
    chk = s["reference_check"]
    ex = [q for q in s["runs"] if q["integrator"] == "explicit"]
    L: list[str] = []
    sl = s["slopes"]
    rule = sorted(
        [q for q in ex if q.get("series") == "rule mass" and q["status"] == "ok"],
        key=lambda q: q["mass"],
    )
    mono = all(b["dev_max"] > a["dev_max"] for a, b in zip(rule, rule[1:]))
    fixed = next((q for q in ex if q.get("series") == "fixed mass" and q["status"] == "ok"), None)
    same = next((q for q in rule if fixed and q["mass"] == fixed["mass"]), None)
    L += [
        f"- Explicit: the deviation of the new neck falls monotonically with the mass: "
        f"**{fmt(mono)}** (log-log slope {sl['dev_max']:.3g}; H gives "
        f"{s['predicted_slopes']['dev_max']:.3g}); the release time scales with slope "
        f"{sl['s_release']:.3g}, the peak time {sl['s_peak']:.3g}, the decay "
        f"{sl['decay']:.3g} (T gives {s['predicted_slopes']['time']:.3g}). Force overshoot: "
        "N_s peaks at " + ", ".join(f"{q['N_peak']:+.2g}" for q in rule) + " F_s (light to "
        "heavy), close to the universal value: it does not vanish with the mass, it only "
        "gets shorter.",
        "- The stability bound is not what bites: every explicit run is inside 2 m/(z c) of "
        "the old necks (column dt / bound) and dt << T"
        + (
            f"; at the same mass m1, dt = 1/16 s gives deviation {fmt(fixed['dev_max'])} and "
            f"N_s peak {fmt(fixed['N_peak'])} against {fmt(same['dev_max'])} and "
            f"{fmt(same['N_peak'])} at dt = 1 s: the mass, not the step, sets the transient."
            if fixed and same
            else "."
        ),
        f"- The overdamped reference against its check: deviation {fmt(chk['dev_max'])}, lead "
        f"{fmt(chk['lead_max'])}, |N_s|/F_s at most {fmt(chk['N_abs_max'])} (balanced at "
        f"every step: no force overshoot), contact times {fmt(chk['t_contact_shift'])} s "
        "apart.",
        "- The overdamped integrator at coarser settings has new-contact errors of its own: "
        "with fixed steps the first step of a new contact jumps it by F_s dt / c_n(amin) "
        "(the lead column: an overshoot of the overlap); with 'gaps land' the new contact is "
        "put down with the overlap 0.1 x adaptive x hfloor x R_p at the closing speed, so its "
        "neck starts late by about that overlap over the closing speed (the landing column).",
        "",
    ]
    return L


def _free_chain_part(s: Mapping[str, Any]) -> list[str]:
    """The free chain (disc 2 not anchored): explicit DEM as m -> 0 against the overdamped fix."""
    L: list[str] = []
    fc = s["free_chain"]
    L += [
        f"**Free chain (disc 2 not anchored), t = {fc['T']:g} s.** The gap 1-3 and the angle "
        "1-2-3:",
        "",
        md_table(
            ["integrator", "mass (kg)", "dt (s)", "adaptive", "gap13 / R", "angle (deg)", "status"],
            [
                [
                    q["integrator"],
                    fmt(q.get("mass")),
                    fmt(q.get("dt")),
                    fmt(q.get("adaptive")),
                    f"{q['gap13_over_R']:.6g}" if "gap13_over_R" in q else "-",
                    f"{q['angle_deg']:.6g}" if "angle_deg" in q else "-",
                    q["status"],
                ]
                for q in fc["rows"]
            ],
        ),
        "",
        f"Explicit DEM extrapolated to m -> 0: gap {fc['explicit_limit_gap13_over_R']:.6g} R; "
        f"overdamped: {fc['overdamped_gap13_over_R']:.6g} R (changing by "
        f"{fmt(fc['overdamped_change_with_A'])} R between its two step controls): "
        + (
            "they agree, i.e. the overdamped fix takes the hinge of the free chain (a "
            "three-particle mechanism, free of dissipation) as explicit DEM does in the limit."
            if abs(fc["overdamped_gap13_over_R"] - fc["explicit_limit_gap13_over_R"])
            <= 10 * max(fc["overdamped_change_with_A"], 1e-7)
            else "a difference that does not shrink with the mass: the hinge of the free chain (a "
            "three-particle mechanism, free of dissipation) is taken differently by the two "
            "integrators."
        ),
        "",
    ]
    return L
