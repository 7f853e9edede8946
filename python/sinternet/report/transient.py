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
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from sinternet import physics
from sinternet.physics import COPPER, Material
from sinternet.report.common import (AMIN, fit_slope, fmt, md_table, open_lammps, rule_mass,
                                     simulate, write_csv, write_json)
from sinternet.report.common import lammps_number as _f
from sinternet.report.index import write_index

#: The three-disc case: radius (m), initial overlap of the two necks and gap of discs 1-3 (/R).
TRANSIENT_RADIUS = 40e-6
TRANSIENT_H0_OVER_R = 1e-3
TRANSIENT_GAP_OVER_R = 5e-3
#: Moment of inertia factor of ``fix nve/sphere`` (I = 0.4 m R^2).
INERTIA = 0.4
#: Reference settings of ``fix sinter/overdamped`` (full, fast): tol, adaptive, hfloor; its
#: check halves adaptive.  hfloor is small because 'gaps land' puts a new contact down with the
#: overlap 0.1 x adaptive x hfloor x R_p, reached at the closing speed: the new neck starts that much
#: late (measured in this study for coarser settings).
REFERENCE_OD = {False: {"tol": 1e-12, "adaptive": 1e-3, "hfloor": 1e-7},
                True: {"tol": 1e-12, "adaptive": 3e-3, "hfloor": 1e-7}}
#: Fixed steps (s) of the overdamped integrator compared.
OD_FIXED_DTS = (0.1, 1.0)
#: Mass divisors of the explicit series: m = rule mass (dt = 1 s) / k, run at dt = 1 s / k.
MASS_DIVISORS = {False: (1, 4, 16, 64, 256), True: (1, 16, 256)}


def three_discs(radius: float = TRANSIENT_RADIUS, h0_over_R: float = TRANSIENT_H0_OVER_R,
                gap_over_R: float = TRANSIENT_GAP_OVER_R) -> tuple[np.ndarray, np.ndarray]:
    """Discs 1-2-3 with two necks of overlap ``h0`` and a gap between discs 1 and 3.

    Parameters
    ----------
    radius : float
        Disc radius R (m).
    h0_over_R, gap_over_R : float
        Overlap of the necks 1-2 and 2-3, and the gap of 1-3, in units of R.

    Returns
    -------
    x : numpy.ndarray
        (3, 2) centres (disc 2 at the origin, 1 and 3 below it, symmetric).
    radii : numpy.ndarray
        (3,) radii.
    """
    d = 2 * radius - h0_over_R * radius
    half = math.asin((2 * radius + gap_over_R * radius) / (2 * d))
    x = np.array([[-d * math.sin(half), -d * math.cos(half)], [0.0, 0.0],
                  [d * math.sin(half), -d * math.cos(half)]])
    return x, np.full(3, radius)


def closing_mode_mass(x: np.ndarray, mass: float, inertia: float = INERTIA) -> float:
    """Effective mass of the closing mode of h13 when discs 1 and 3 roll on an anchored disc 2.

    Disc 1 moves perpendicular to the line 1-2 (the old neck does not let it approach 2) with
    speed v and rolls (spin v/R); by symmetry dh13/dt = 2 v cos(theta), theta the angle between
    that direction and the line 1-3.  Kinetic energy 2 (1 + I/(m R^2)) m v^2 / 2 = mu h13'^2 / 2
    gives ``mu = (1 + inertia) m / (2 cos^2 theta)``.

    Parameters
    ----------
    x : numpy.ndarray
        (3, 2) centres.
    mass : float
        Disc mass (kg).
    inertia : float
        I / (m R^2).

    Returns
    -------
    float
        mu in kg.
    """
    n12 = (x[0] - x[1]) / np.linalg.norm(x[0] - x[1])
    e = np.array([-n12[1], n12[0]])
    n13 = (x[0] - x[2]) / np.linalg.norm(x[0] - x[2])
    cos = abs(float(e @ n13))
    return (1.0 + inertia) * mass / (2.0 * cos**2)


def inertial_scales(mu: float, radius: float = TRANSIENT_RADIUS, amin: float = AMIN,
                    m: Material = COPPER) -> dict[str, float]:
    """Time and length scales of a new contact of effective mass ``mu``.

    Parameters
    ----------
    mu : float
        Effective mass of the closing mode (kg).
    radius : float
        R_p of the new contact (m).
    amin : float
        Minimum neck radius / R_p of the viscous terms.
    m : Material

    Returns
    -------
    dict
        ``T`` = (mu^3 / (kappa F_s^2))^(1/5) (s) and ``H`` = F_s T^2 / mu (m) of the
        self-similar problem mu h'' + kappa h^2 h' = F_s; ``kappa`` = pi R_p^2 / (2 Delta_b);
        ``F_s``; ``tau_floor`` = mu / c_n(amin), the relaxation time of the neck at the amin
        floor (the naive estimate m / c(amin)).
    """
    fs = physics.sintering_force(radius, m)
    kappa = math.pi * radius**2 / (2.0 * physics.delta_b(m))
    T = (mu**3 / (kappa * fs**2)) ** 0.2
    c_floor = physics.normal_viscosity(0.5 * amin**2 * radius, radius, m)
    return {"mu": mu, "kappa": kappa, "F_s": fs, "T": T, "H": fs * T**2 / mu,
            "tau_floor": mu / c_floor, "c_floor": c_floor}


def universal_transient(tau_max: float = 40.0) -> dict[str, Any]:
    """The dimensionless new-contact problem y'' + y^2 y' = 1, y(0) = y'(0) = 0.

    Parameters
    ----------
    tau_max : float
        End of the solution (units of T).

    Returns
    -------
    dict
        ``tau``, ``y``, ``N`` (= N_s / F_s = -y'') and ``y_qs`` (= (3 tau)^(1/3), the
        inertia-free solution) on a grid; ``tau_release`` (N crosses zero: the neck stops
        accelerating), ``N_peak`` and ``tau_peak`` (the repulsive overshoot), ``tau_decay``
        (peak to peak/e), ``lag_max`` (max of y_qs - y) and ``sign_changes`` of N.
    """
    from scipy.integrate import solve_ivp

    sol = solve_ivp(lambda t, u: [u[1], 1.0 - u[0] ** 2 * u[1]], (0.0, tau_max), [0.0, 0.0],
                    rtol=1e-10, atol=1e-12, dense_output=True)
    tau = np.unique(np.concatenate([np.linspace(0.0, 10.0, 20001),
                                    np.geomspace(10.0, tau_max, 2000)]))
    y, yp = sol.sol(tau)
    N = y**2 * yp - 1.0
    y_qs = np.cbrt(3.0 * tau)
    k = int(np.argmax(N))
    release = tau[np.argmax(N >= 0.0)]
    after = np.flatnonzero((tau > tau[k]) & (N <= N[k] / math.e))
    return {"tau": tau, "y": y, "N": N, "y_qs": y_qs, "tau_release": float(release),
            "N_peak": float(N[k]), "tau_peak": float(tau[k]),
            "tau_decay": float(tau[after[0]] - tau[k]) if len(after) else float("nan"),
            "lag_max": float(np.max(y_qs - y)), "sign_changes": _sign_changes(N)}


def _sign_changes(N: np.ndarray, floor: float = 1e-6) -> int:
    """Sign changes of a sequence, ignoring values within ``floor`` of zero."""
    s = np.sign(np.where(np.abs(N) > floor, N, 0.0))
    s = s[s != 0]
    return int(np.sum(s[1:] != s[:-1]))


@dataclass
class Trace:
    """Samples of one three-disc run.

    Attributes
    ----------
    label : str
    integrator : str
        ``"explicit"`` or ``"overdamped"``.
    mass, dt : float
        Disc mass (kg; NaN for overdamped) and time step (s; the initial one when adaptive).
    t, h13, h12, N13 : numpy.ndarray
        Time (s), overlap of discs 1-3 (m; negative: the gap), of the neck 1-2 (m), and N_s of
        the contact 1-3 (N; NaN before contact).
    status : str
        ``"ok"``, ``"unstable"`` (NaN, a disc moving > 0.1 R in a step, the gap opening past
        R) or ``"no contact"``.
    steps : int
    wall : float
        Wall time of the ``run`` commands (s).
    message : str
    """

    label: str
    integrator: str
    mass: float
    dt: float
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    h13: np.ndarray = field(default_factory=lambda: np.zeros(0))
    h12: np.ndarray = field(default_factory=lambda: np.zeros(0))
    N13: np.ndarray = field(default_factory=lambda: np.zeros(0))
    status: str = "ok"
    steps: int = 0
    wall: float = 0.0
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def contact_time(self) -> float:
        """Time at which h13 crosses zero (linear between the bracketing samples)."""
        pos = np.flatnonzero(self.h13 > 0.0)
        if not len(pos) or pos[0] == 0:
            return float("nan")
        k = pos[0]
        ta, tb, ga, hb = self.t[k - 1], self.t[k], self.h13[k - 1], self.h13[k]
        return float(ta + (tb - ta) * (-ga) / (hb - ga))

    def after_contact(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(s, h13, N13) after contact, s = t - contact time."""
        tc = self.contact_time()
        sel = (self.t > tc) & (self.h13 > 0.0)
        return self.t[sel] - tc, self.h13[sel], self.N13[sel]


def _script(x: np.ndarray, radii: np.ndarray, integrator: str, mass: float, dt: float,
            od: Mapping[str, Any] | None, amin: float, anchor_middle: bool,
            m: Material) -> str:
    R = float(radii.max())
    half = 6.0 * R
    lines = ["units si", "dimension 2", "atom_style sphere", "comm_modify vel yes",
             "boundary f f p", "atom_modify map array",
             f"region box block {_f(-half)} {_f(half)} {_f(-half)} {_f(half)} {_f(-2 * R)} "
             f"{_f(2 * R)}", "create_box 1 box"]
    lines += [f"create_atoms 1 single {_f(p[0])} {_f(p[1])} 0.0 units box" for p in x]
    lines += [f"set atom {k + 1} diameter {_f(2 * radii[k])}" for k in range(len(radii))]
    lines += [f"set group all mass {_f(mass)}",
              f"pair_style sinter/coble amin {_f(amin)}", f"pair_coeff * * {m.pair_coeff_args()}",
              f"neighbor {_f(0.1 * R)} bin", "neigh_modify delay 0 every 1 check yes",
              "group mobile id 1 3" if anchor_middle else "group mobile id 1 2 3",
              f"timestep {_f(dt)}"]
    if integrator == "explicit":
        lines.append("fix integrate mobile nve/sphere")
    else:
        kw = " ".join(f"{k} {v}" for k, v in (od or {}).items())
        lines.append(f"fix integrate mobile sinter/overdamped {kw}")
    lines += ["fix twod all enforce2d",
              "compute ids all property/local patom1 patom2 cutoff radius",
              "compute pc all pair/local p1 p4 cutoff radius",
              "variable speed atom sqrt(vx*vx+vy*vy)", "compute vmax all reduce max v_speed",
              "thermo_style custom step time dt c_vmax", "thermo_modify norm no", "thermo 0"]
    return "\n".join(lines)


def run_three_discs(x: np.ndarray, radii: np.ndarray, *, integrator: str, mass: float = 1.0,
                    dt: float, window: float, od: Mapping[str, Any] | None = None,
                    amin: float = AMIN, anchor_middle: bool = True, label: str = "",
                    t_max: float = 5e3, s_first: float = 1e-3, growth: float = 1.04,
                    m: Material = COPPER) -> Trace:
    """Run the three discs until ``window`` s after 1-3 touch, sampling densely around it.

    Sampling: every ``t_max / 2000`` s while the gap is wider than 2 % of the initial one, then
    every max(dt, 0.02 s) until contact, then at s_first growth^k after the first contact
    sample (a geometric grid: the transient is multi-scale); the overdamped integrator is
    sampled at every one of its (adaptive) steps from the 2 % gap on, so that the step that
    lands on the contact is seen.

    Parameters
    ----------
    x, radii : numpy.ndarray
        Centres and radii (:func:`three_discs`).
    integrator : {"explicit", "overdamped"}
    mass : float
        Disc mass (kg; explicit only).
    dt : float
        Time step (s; the first one of an adaptive overdamped run).
    window : float
        Simulated seconds recorded after contact.
    od : mapping, optional
        ``fix sinter/overdamped`` keywords.
    amin : float
        Minimum neck radius / R_p of the viscous terms.
    anchor_middle : bool
        Keep disc 2 at rest (out of the integrator's group).
    label : str
    t_max : float
        Give up (status ``"no contact"``) when no contact has formed by then.
    s_first, growth : float
        First sample after contact and the ratio of the geometric sampling grid.
    m : Material

    Returns
    -------
    Trace
    """
    from lammps import LMP_SIZE_ROWS, LMP_STYLE_LOCAL, LMP_TYPE_ARRAY

    R = float(radii.max())
    tr = Trace(label=label, integrator=integrator,
               mass=mass if integrator == "explicit" else float("nan"), dt=dt)
    gap0 = -(2 * R - float(np.linalg.norm(x[0] - x[2])))
    lmp = open_lammps()
    rows: list[tuple[float, float, float, float]] = []

    def sample() -> tuple[float, float]:
        xs = np.array(lmp.numpy.extract_atom("x")[:3, :2], dtype=float)
        ids = np.array(lmp.numpy.extract_atom("id")[:3], dtype=int)
        xs = xs[np.argsort(ids)]
        h13 = 2 * R - float(np.linalg.norm(xs[0] - xs[2]))
        h12 = 2 * R - float(np.linalg.norm(xs[0] - xs[1]))
        n13 = float("nan")
        if lmp.extract_compute("pc", LMP_STYLE_LOCAL, LMP_SIZE_ROWS):
            pairs = np.array(lmp.numpy.extract_compute("ids", LMP_STYLE_LOCAL, LMP_TYPE_ARRAY),
                             dtype=float).reshape(-1, 2).astype(int)
            vals = np.array(lmp.numpy.extract_compute("pc", LMP_STYLE_LOCAL, LMP_TYPE_ARRAY),
                            dtype=float).reshape(-1, 2)
            hit = [k for k in range(len(pairs)) if sorted(pairs[k]) == [1, 3]]
            if hit:
                n13 = float(vals[hit[0], 0])
        t = float(lmp.get_thermo("time"))
        rows.append((t, h13, h12, n13))
        return t, h13

    def advance(target: float, every_step: bool) -> float:
        """Run to ``target`` (explicit: whole steps, the first one past it; overdamped: its own
        steps, each one sampled with ``every_step``).  Returns the time reached."""
        t = float(lmp.get_thermo("time"))
        w0 = time.perf_counter()
        if integrator == "explicit":
            n = max(1, int(math.ceil((target - t) / dt - 1e-9)))
            lmp.command(f"run {n} pre no post no")
        else:
            while t < target:
                lmp.command("run 1 pre no post no")
                t = float(lmp.get_thermo("time"))
                if every_step and t < target:
                    tr.wall += time.perf_counter() - w0
                    sample()
                    w0 = time.perf_counter()
        tr.wall += time.perf_counter() - w0
        return float(lmp.get_thermo("time"))

    contact_at: float | None = None
    try:
        lmp.commands_string(_script(x, radii, integrator, mass, dt, od, amin, anchor_middle, m))
        lmp.command("run 0 post no")
        sample()
        coarse, fine = t_max / 2000.0, max(dt, 0.02)
        t, h13 = 0.0, -gap0
        k = 0
        while True:
            near = contact_at is not None or h13 >= -0.02 * gap0
            if contact_at is None:
                target = t + (fine if near else coarse)
            else:
                target = contact_at + s_first * growth**k
                k += 1
            t = advance(target, every_step=near)
            t, h13 = sample()
            vmax = float(lmp.get_thermo("c_vmax"))
            cur_dt = float(lmp.get_thermo("dt"))
            if not (math.isfinite(h13) and math.isfinite(vmax)):
                tr.status, tr.message = "unstable", "NaN in positions or velocities"
                break
            if integrator == "explicit" and vmax * cur_dt > 0.1 * R:
                tr.status = "unstable"
                tr.message = f"a disc moves {vmax * cur_dt / R:.3g} R per step"
                break
            if h13 < -R:
                tr.status, tr.message = "unstable", f"discs 1 and 3 {-h13 / R:.3g} R apart"
                break
            if contact_at is None and h13 > 0.0:
                contact_at = t
            if contact_at is not None and t >= contact_at + window:
                break
            if contact_at is None and t > t_max:
                tr.status, tr.message = "no contact", f"no contact by t = {t_max:g} s"
                break
        tr.steps = int(lmp.get_thermo("step"))
    except Exception as exc:  # LAMMPS errors (lost atoms, a solve that fails) as exceptions
        tr.status = "unstable" if "lost" in str(exc).lower() else "error"
        text = [q for q in str(exc).strip().splitlines() if q.strip()]
        err = [q for q in text if "ERROR" in q or "rror" in q]
        tr.message = (err or text or [type(exc).__name__])[0][:300]
    finally:
        lmp.close()
    arr = np.array(sorted(set(rows)), dtype=float).reshape(-1, 4)
    tr.t, tr.h13, tr.h12, tr.N13 = arr[:, 0], arr[:, 1], arr[:, 2], arr[:, 3]
    return tr


def transient_metrics(tr: Trace, ref: Trace, window: float, scales: Mapping[str, float] | None,
                      radius: float = TRANSIENT_RADIUS, m: Material = COPPER
                      ) -> dict[str, float]:
    """Measures of a run's new-contact transient against a reference run.

    Both runs are aligned on their own contact times (s = t - t_c), so that the transient of
    the new neck is compared, not the (separately measured) shift of the contact time.

    Parameters
    ----------
    tr, ref : Trace
        The run and the reference (the overdamped integrator at tight settings).
    window : float
        Seconds after contact compared.
    scales : mapping, optional
        :func:`inertial_scales` of the run's mass (explicit), to express times in units of T.
    radius : float
    m : Material

    Returns
    -------
    dict
        ``t_contact``, ``t_contact_shift`` (vs the reference, s); ``dev_max``: max over s of
        |h13 - h13_ref| over h13_ref(window) (the largest deviation of the new neck, relative);
        ``lead_max``: the same for the positive part only (the run ahead of the reference: an
        overshoot proper); ``s_dev_max``; ``N_min``, ``N_peak`` (N_s / F_s extremes after
        contact; the reference stays balanced at ~0), ``s_release`` (N_s first >= 0: the end
        of the acceleration), ``s_peak``, ``decay`` (peak to peak/e, s), ``sign_changes`` of
        N_s (ringing: 1 = one swing from attractive to repulsive), ``N_abs_max``; with
        ``scales`` the times over T (``*_over_T``) and ``dev_max_over_H`` (|dh| max / H).
    """
    fs = physics.sintering_force(radius, m)
    s, h, N = tr.after_contact()
    sr, hr, _ = ref.after_contact()
    keep = s <= window
    s, h, N = s[keep], h[keep], N[keep]
    out: dict[str, float] = {"t_contact": tr.contact_time(),
                             "t_contact_shift": tr.contact_time() - ref.contact_time()}
    if len(s) < 3 or len(sr) < 3:
        return {**out, "dev_max": float("nan"), "lead_max": float("nan")}
    h_ref = np.interp(s, sr, hr)
    h_end = float(np.interp(window, sr, hr))
    dev = h - h_ref
    k = int(np.argmax(np.abs(dev)))
    n = N / fs
    good = np.isfinite(n)
    n, sn = n[good], s[good]
    kp = int(np.argmax(n)) if len(n) else 0
    release = sn[np.argmax(n >= 0.0)] if np.any(n >= 0.0) else float("nan")
    after = np.flatnonzero((sn > sn[kp]) & (n <= n[kp] / math.e)) if len(n) else []
    out.update({"dev_max": float(np.abs(dev[k]) / h_end), "s_dev_max": float(s[k]),
                "dev_sign": float(np.sign(dev[k])),
                "lead_max": float(max(0.0, dev.max()) / h_end),
                "h_ref_window": h_end, "h_window": float(np.interp(window, s, h)),
                "N_min": float(n.min()) if len(n) else float("nan"),
                "N_peak": float(n[kp]) if len(n) else float("nan"),
                "N_abs_max": float(np.abs(n).max()) if len(n) else float("nan"),
                "s_release": float(release), "s_peak": float(sn[kp]) if len(n) else float("nan"),
                "decay": float(sn[after[0]] - sn[kp]) if len(after) else float("nan"),
                "sign_changes": float(_sign_changes(n, 1e-3)) if len(n) else float("nan")})
    if scales:
        T = scales["T"]
        for key in ("s_release", "s_peak", "decay", "s_dev_max"):
            out[f"{key}_over_T"] = out[key] / T
        out["dev_max_over_H"] = float(np.abs(dev[k]) / scales["H"])
    return out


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
    for k in ((1, 16, 256) if fast else (1, 4, 16, 64, 256, 1024)):
        res = simulate(x, r, mass=m1 / k, dt=0.5 / k, times=[T], amin=AMIN, checks=2)
        if res.ok:
            g, a = geometry(res.snapshots[-1].pos)
            rows.append({"integrator": "explicit", "mass": m1 / k, "dt": 0.5 / k, "gap13_over_R": g,
                         "angle_deg": a, "status": res.status})
        else:
            rows.append({"integrator": "explicit", "mass": m1 / k, "dt": 0.5 / k,
                         "status": res.status, "message": res.message})
    for A in (1e-2, 3e-3):
        res = simulate(x, r, mass=1.0, dt=1e-3, times=[T], integrator="overdamped",
                       od={"tol": 1e-12, "adaptive": A, "hfloor": 1e-3}, amin=AMIN, checks=1)
        g, a = geometry(res.snapshots[-1].pos) if res.ok else (float("nan"), float("nan"))
        rows.append({"integrator": "overdamped", "adaptive": A, "gap13_over_R": g,
                     "angle_deg": a, "status": res.status})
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
    return {"T": T, "rows": rows, "explicit_limit_gap13_over_R": lim,
            "overdamped_gap13_over_R": od[-1]["gap13_over_R"] if od else float("nan"),
            "overdamped_change_with_A": abs(od[0]["gap13_over_R"] - od[-1]["gap13_over_R"])
            if len(od) == 2 else float("nan")}


def study_transient(output: str | Path = "report", fast: bool = False,
                    log: Callable[[str], None] = print) -> dict[str, Any]:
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
    R = TRANSIENT_RADIUS
    x, r = three_discs()
    h0 = TRANSIENT_H0_OVER_R * R
    od_ref = dict(REFERENCE_OD[fast])
    od_tight = {**od_ref, "adaptive": od_ref["adaptive"] / 2}
    uni = universal_transient()
    # the window: many T of the heaviest explicit run (T from the necks' scales at contact)
    probe = run_three_discs(x, r, integrator="overdamped", dt=1e-3, window=1.0,
                            od={"tol": 1e-8, "adaptive": 0.03, "hfloor": 1e-3}, label="probe")
    if not probe.ok:
        raise RuntimeError(f"transient: the three discs did not touch: {probe.message}")
    tc = probe.contact_time()
    h12_c = float(np.interp(tc, probe.t, probe.h12))
    c12 = physics.normal_viscosity(h12_c, R)
    m1 = rule_mass(1.0, c12, 2.0)
    mu1 = closing_mode_mass(x, m1)
    window = 15.0 * inertial_scales(mu1, R)["T"]

    def od_label(od: Mapping[str, Any]) -> str:
        return "overdamped " + ", ".join(f"{k} {v:g}" for k, v in od.items())

    ref = run_three_discs(x, r, integrator="overdamped", dt=1e-3, window=window, od=od_ref,
                          label=od_label(od_ref) + " (reference)")
    tight = run_three_discs(x, r, integrator="overdamped", dt=1e-3, window=window, od=od_tight,
                            label=od_label(od_tight) + " (check)")
    if not (ref.ok and tight.ok):
        raise RuntimeError("transient: overdamped reference failed: "
                           f"{ref.message or tight.message}")
    log(f"transient: reference done (contact at {ref.contact_time():.4g} s)")
    traces = [ref, tight]
    runs: list[dict[str, Any]] = []
    for od_tr, od, other in ((ref, od_ref, tight), (tight, od_tight, ref)):
        runs.append({"label": od_tr.label, "integrator": "overdamped", "series": "reference",
                     **od, "dt": float("nan"), "status": od_tr.status, "steps": od_tr.steps,
                     "wall": od_tr.wall, **transient_metrics(od_tr, other, window, None)})
    # the overdamped integrator as it is used: the driver's defaults (sinternet run, in.sinter),
    # adaptive 0.03 with the fix's own defaults otherwise, and fixed steps
    from sinternet.config import RunConfig

    rc = RunConfig()
    others = [("driver default", {"tol": rc.od_tol, "adaptive": rc.od_adaptive,
                                  "hfloor": rc.od_hfloor}, 1e-3),
              ("adaptive 0.03, the fix's defaults otherwise", {"adaptive": 0.03}, 1e-3)]
    others += [(f"fixed dt {dt:g} s", {"tol": 1e-8}, dt) for dt in OD_FIXED_DTS]
    for series, od, dt in others:
        tr = run_three_discs(x, r, integrator="overdamped", dt=dt, window=window, od=od,
                             label=f"{od_label(od)} ({series})")
        traces.append(tr)
        row = {"label": tr.label, "integrator": "overdamped", "series": series, **od,
               "dt": dt if "adaptive" not in od else float("nan"), "status": tr.status,
               "message": tr.message, "steps": tr.steps, "wall": tr.wall}
        if tr.ok:
            row.update(transient_metrics(tr, ref, window, None))
            k = np.flatnonzero(tr.h13 > 0)
            row["landing_overlap_over_R"] = float(tr.h13[k[0]] / R) if len(k) else float("nan")
            row["landing_delay"] = float(tr.t[k[0]] - ref.contact_time()) if len(k) else \
                float("nan")
        runs.append(row)
        log(f"transient: {tr.label}: {tr.status}")
    plan = [(f"explicit m1/{k}, dt 1/{k} s", m1 / k, 1.0 / k) for k in MASS_DIVISORS[fast]]
    plan.append(("explicit m1, dt 1/16 s", m1, 1.0 / 16))
    for label, mass, dt in plan:
        tr = run_three_discs(x, r, integrator="explicit", mass=mass, dt=dt, window=window,
                             label=label)
        traces.append(tr)
        sc = inertial_scales(closing_mode_mass(x, mass), R)
        row = {"label": label, "integrator": "explicit",
               "series": "rule mass" if "m1/" in label else "fixed mass", "mass": mass, "dt": dt,
               "status": tr.status, "message": tr.message, "steps": tr.steps, "wall": tr.wall,
               "T": sc["T"], "H": sc["H"], "mu": sc["mu"], "tau_floor": sc["tau_floor"],
               "dt_over_T": dt / sc["T"],
               "dt_over_bound_contact": dt / physics.explicit_stable_dt(mass, c12, 2.0)}
        if tr.ok:
            row.update(transient_metrics(tr, ref, window, sc))
        runs.append(row)
        log(f"transient: {label}: {tr.status}")
    rule = sorted([q for q in runs if q.get("series") == "rule mass" and q["status"] == "ok"],
                  key=lambda q: q["mass"])
    slopes = {key: fit_slope([q["mass"] for q in rule], [q[key] for q in rule])
              for key in ("dev_max", "s_release", "s_peak", "decay")}
    chk = runs[0]
    summary = {"fast": fast, "geometry": {"R": R, "h0_over_R": TRANSIENT_H0_OVER_R,
                                          "gap_over_R": TRANSIENT_GAP_OVER_R,
                                          "anchor_middle": True, "amin": AMIN},
               "m1": m1, "c12_contact": c12, "h12_contact_over_R": h12_c / R,
               "window": window, "reference": od_ref, "check": od_tight,
               "t_contact_reference": ref.contact_time(),
               "reference_check": {k: chk.get(k) for k in ("dev_max", "lead_max", "N_abs_max",
                                                           "t_contact_shift")},
               "universal": {k: v for k, v in uni.items() if not isinstance(v, np.ndarray)},
               "slopes": slopes, "runs": runs,
               # the derived scales' own exponents, H ∝ m^(1/5) and T ∝ m^(3/5)
               "predicted_slopes": {"dev_max": fit_slope([q["mass"] for q in rule],
                                                         [q["H"] for q in rule]),
                                    "time": fit_slope([q["mass"] for q in rule],
                                                      [q["T"] for q in rule])}}
    summary["free_chain"] = _free_chain(fast, log)
    write_csv(out / "transient_runs.csv", runs)
    _write_traces(out / "transient_traces.csv", traces)
    figs = [_figure_curves(traces, ref, runs, window, out / "transient_curves.png").name,
            _figure_scaled(traces, ref, runs, uni, window, x, out / "transient_scaled.png").name]
    summary["figures"] = figs
    summary["seconds"] = time.perf_counter() - t0
    write_json(out / "summary.json", summary)
    (out / "section.md").write_text(_section_transient(summary))
    write_index(output)
    return summary


def _write_traces(path: Path, traces: Sequence[Trace]) -> Path:
    rows = []
    for tr in traces:
        tc = tr.contact_time()
        for k in range(len(tr.t)):
            rows.append({"label": tr.label, "integrator": tr.integrator, "mass": tr.mass,
                         "dt": tr.dt, "t": tr.t[k], "s": tr.t[k] - tc, "h13": tr.h13[k],
                         "h12": tr.h12[k], "N13": tr.N13[k]})
    return write_csv(path, rows)


def _figure_curves(traces: Sequence[Trace], ref: Trace, runs: Sequence[Mapping[str, Any]],
                   window: float, path: Path) -> Path:
    from sinternet import plots

    R = TRANSIENT_RADIUS
    fs = physics.sintering_force(R)
    tc_ref = ref.contact_time()
    fig, axes = plots.plt.subplots(2, 2, figsize=(10, 7.5))
    explicit = [tr for tr in traces if tr.integrator == "explicit"]
    colours = plots.plt.cm.viridis(np.linspace(0, 0.9, max(1, len(explicit))))
    od_colours = iter(["tab:red", "tab:orange", "tab:purple", "tab:brown", "tab:pink",
                       "tab:cyan", "tab:olive"])
    styles = {}
    for tr in traces:
        if tr is ref:
            styles[tr.label] = dict(color="k", ls="-", lw=2.2)
        elif tr.integrator == "overdamped":
            styles[tr.label] = dict(color=next(od_colours), ls="-.", lw=1.1)
        else:
            styles[tr.label] = dict(color=colours[explicit.index(tr)],
                                    ls="-" if "m1/" in tr.label else "--", lw=1.1)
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
    rule = sorted([q for q in runs if q.get("series") == "rule mass" and q["status"] == "ok"],
                  key=lambda q: q["mass"])
    if rule:
        ms = np.array([q["mass"] for q in rule])
        ax.loglog(ms, [q["dev_max"] for q in rule], "o-", label="max |dh13| / h13_ref(window)")
        ax.loglog(ms, [q["s_release"] for q in rule], "s-", label="release time s_release (s)")
        ax.loglog(ms, [q["decay"] for q in rule], "^-", label="decay time of N_s (s)")
        ax.loglog(ms, [q["T"] for q in rule], "k--", lw=0.8,
                  label="derived T = (mu^3/(kappa F_s^2))^(1/5)")
        chk = next(q for q in runs if q["integrator"] == "overdamped")
        if chk.get("dev_max", 0) > 0:
            ax.axhline(chk["dev_max"], color="tab:red", ls=":", lw=1,
                       label="overdamped reference vs its check")
    ax.set_xlabel("disc mass m (kg)")
    ax.set_title("explicit DEM, rule mass m1/k at dt = 1/k s", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=6)
    return plots.save(fig, path)


def _figure_scaled(traces: Sequence[Trace], ref: Trace, runs: Sequence[Mapping[str, Any]],
                   uni: Mapping[str, Any], window: float, x: np.ndarray, path: Path) -> Path:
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
    axes[1].semilogx(tau[sel], (uni["y_qs"] - uni["y"])[sel], "k--", lw=1.5,
                     label="(3 tau)^(1/3) - y (derived)")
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


def _section_transient(s: Mapping[str, Any]) -> str:
    R = s["geometry"]["R"]
    uni = s["universal"]
    chk = s["reference_check"]
    runs = s["runs"]
    L = ["## The new-contact transient", ""]
    if s["fast"]:
        L += ["*Fast mode: three masses and a looser reference; rerun `sinternet report "
              "transient` for the full study.*", ""]
    ref, check = s["reference"], s["check"]
    L += [f"Three copper discs of R = {R * 1e6:g} um: necks 1-2 and 2-3 sinter from h0 = "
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
          "only (an overshoot of the overlap proper).", "",
          "![curves](transient/transient_curves.png)", "",
          "![scaled](transient/transient_scaled.png)", "",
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
          f"zeta^2 = y^5/8, so the neck is underdamped only while h < {8 ** 0.2:.3g} H, i.e. "
          "during the first swing); the overlap lags the inertia-free (3 tau)^(1/3) by at most "
          f"{uni['lag_max']:.3g} H. The naive scale m/c_n(amin) of the amin floor (tau_floor) is "
          "orders of magnitude longer than the transient: the neck leaves the floor long "
          "before it.", ""]
    ex = [q for q in runs if q["integrator"] == "explicit"]
    L += ["**Explicit DEM** (N_s on the new contact; the reference's stays balanced):", "",
          md_table(["run", "mass (kg)", "dt (s)", "dt / bound at contact", "T (s)", "status",
                    "contact shift (s)", "deviation", "lead", "N_s min / F_s",
                    "N_s peak / F_s", "sign changes", "release s (s)", "release / T",
                    "peak / T", "decay (s)", "decay / T", "max \\|dh\\| / H",
                    "tau_floor (s)", "wall (s)"],
                   [[q["label"], fmt(q.get("mass")), fmt(q.get("dt")),
                     fmt(q.get("dt_over_bound_contact")), fmt(q.get("T")), q["status"],
                     fmt(q.get("t_contact_shift")), fmt(q.get("dev_max")), fmt(q.get("lead_max")),
                     fmt(q.get("N_min")), fmt(q.get("N_peak")), fmt(q.get("sign_changes")),
                     fmt(q.get("s_release")), fmt(q.get("s_release_over_T")),
                     fmt(q.get("s_peak_over_T")), fmt(q.get("decay")), fmt(q.get("decay_over_T")),
                     fmt(q.get("dev_max_over_H")), fmt(q.get("tau_floor")), fmt(q.get("wall"))]
                    for q in ex]), ""]
    od = [q for q in runs if q["integrator"] == "overdamped"]
    L += ["**Overdamped integrator** (the reference and its check against each other, every "
          "other run against the reference):", "",
          md_table(["run", "steps", "status", "contact shift (s)", "first overlap / R",
                    "landing - reference contact (s)", "deviation", "lead",
                    "\\|N_s\\| max / F_s", "wall (s)"],
                   [[q["label"], fmt(q.get("steps")), q["status"], fmt(q.get("t_contact_shift")),
                     fmt(q.get("landing_overlap_over_R")), fmt(q.get("landing_delay")),
                     fmt(q.get("dev_max")),
                     fmt(q.get("lead_max")), fmt(q.get("N_abs_max")), fmt(q.get("wall"))]
                    for q in od]), ""]
    sl = s["slopes"]
    rule = sorted([q for q in ex if q.get("series") == "rule mass" and q["status"] == "ok"],
                  key=lambda q: q["mass"])
    mono = all(b["dev_max"] > a["dev_max"] for a, b in zip(rule, rule[1:]))
    fixed = next((q for q in ex if q.get("series") == "fixed mass" and q["status"] == "ok"), None)
    same = next((q for q in rule if fixed and q["mass"] == fixed["mass"]), None)
    L += [f"- Explicit: the deviation of the new neck falls monotonically with the mass: "
          f"**{fmt(mono)}** (log-log slope {sl['dev_max']:.3g}; H gives "
          f"{s['predicted_slopes']['dev_max']:.3g}); the release time scales with slope "
          f"{sl['s_release']:.3g}, the peak time {sl['s_peak']:.3g}, the decay "
          f"{sl['decay']:.3g} (T gives {s['predicted_slopes']['time']:.3g}). Force overshoot: "
          "N_s peaks at " + ", ".join(f"{q['N_peak']:+.2g}" for q in rule) + " F_s (light to "
          "heavy), close to the universal value: it does not vanish with the mass, it only "
          "gets shorter.",
          "- The stability bound is not what bites: every explicit run is inside 2 m/(z c) of "
          "the old necks (column dt / bound) and dt << T" +
          (f"; at the same mass m1, dt = 1/16 s gives deviation {fmt(fixed['dev_max'])} and "
           f"N_s peak {fmt(fixed['N_peak'])} against {fmt(same['dev_max'])} and "
           f"{fmt(same['N_peak'])} at dt = 1 s: the mass, not the step, sets the transient."
           if fixed and same else "."),
          f"- The overdamped reference against its check: deviation {fmt(chk['dev_max'])}, lead "
          f"{fmt(chk['lead_max'])}, |N_s|/F_s at most {fmt(chk['N_abs_max'])} (balanced at "
          f"every step: no force overshoot), contact times {fmt(chk['t_contact_shift'])} s "
          "apart.",
          "- The overdamped integrator at coarser settings has new-contact errors of its own: "
          "with fixed steps the first step of a new contact jumps it by F_s dt / c_n(amin) "
          "(the lead column: an overshoot of the overlap); with 'gaps land' the new contact is "
          "put down with the overlap 0.1 x adaptive x hfloor x R_p at the closing speed, so its "
          "neck starts late by about that overlap over the closing speed (the landing column).",
          ""]
    fc = s["free_chain"]
    L += [f"**Free chain (disc 2 not anchored), t = {fc['T']:g} s.** The gap 1-3 and the angle "
          "1-2-3:", "",
          md_table(["integrator", "mass (kg)", "dt (s)", "adaptive", "gap13 / R", "angle (deg)",
                    "status"],
                   [[q["integrator"], fmt(q.get("mass")), fmt(q.get("dt")), fmt(q.get("adaptive")),
                     f"{q['gap13_over_R']:.6g}" if "gap13_over_R" in q else "-",
                     f"{q['angle_deg']:.6g}" if "angle_deg" in q else "-", q["status"]]
                    for q in fc["rows"]]), "",
          f"Explicit DEM extrapolated to m -> 0: gap {fc['explicit_limit_gap13_over_R']:.6g} R; "
          f"overdamped: {fc['overdamped_gap13_over_R']:.6g} R (changing by "
          f"{fmt(fc['overdamped_change_with_A'])} R between its two step controls): "
          + ("they agree, i.e. the overdamped fix takes the hinge of the free chain (a "
             "three-particle mechanism, free of dissipation) as explicit DEM does in the limit."
             if abs(fc["overdamped_gap13_over_R"] - fc["explicit_limit_gap13_over_R"])
             <= 10 * max(fc["overdamped_change_with_A"], 1e-7) else
             "a difference that does not shrink with the mass: the hinge of the free chain (a "
             "three-particle mechanism, free of dissipation) is taken differently by the two "
             "integrators."), ""]
    return "\n".join(L) + "\n"
