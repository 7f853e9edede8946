"""The three-disc simulation of study ``transient``: one run, sampled around the new contact.

:func:`run_three_discs` runs discs 1-2-3 (:func:`sinternet_studies.transient_scales.three_discs`)
in-process until a window after discs 1 and 3 touch and returns a :class:`Trace`;
:func:`transient_metrics` compares a trace's new-contact transient with a reference's.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sinternet import physics
from sinternet.physics import COPPER, Material
from sinternet_studies.common import AMIN, STUDY_OD_DEFAULTS, lammps_failure, open_lammps
from sinternet_studies.common import lammps_number as _f
from sinternet_studies.transient_scales import TRANSIENT_RADIUS, sign_changes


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


def _script(
    x: np.ndarray,
    radii: np.ndarray,
    integrator: str,
    mass: float,
    dt: float,
    od: Mapping[str, Any] | None,
    amin: float,
    anchor_middle: bool,
    m: Material,
) -> str:
    """The LAMMPS input of :func:`run_three_discs` up to the first ``run`` (same parameters)."""
    R = float(radii.max())
    half = 6.0 * R
    lines = [
        "units si",
        "dimension 2",
        "atom_style sphere",
        "comm_modify vel yes",
        "boundary f f p",
        "atom_modify map array",
        f"region box block {_f(-half)} {_f(half)} {_f(-half)} {_f(half)} {_f(-2 * R)} {_f(2 * R)}",
        "create_box 1 box",
    ]
    lines += [f"create_atoms 1 single {_f(p[0])} {_f(p[1])} 0.0 units box" for p in x]
    lines += [f"set atom {k + 1} diameter {_f(2 * radii[k])}" for k in range(len(radii))]
    lines += [
        f"set group all mass {_f(mass)}",
        f"pair_style sinter/coble amin {_f(amin)}",
        f"pair_coeff * * {m.pair_coeff_args()}",
        f"neighbor {_f(0.1 * R)} bin",
        "neigh_modify delay 0 every 1 check yes",
        "group mobile id 1 3" if anchor_middle else "group mobile id 1 2 3",
        f"timestep {_f(dt)}",
    ]
    if integrator == "explicit":
        lines.append("fix integrate mobile nve/sphere")
    else:
        kw = " ".join(f"{k} {v}" for k, v in {**STUDY_OD_DEFAULTS, **(od or {})}.items())
        lines.append(f"fix integrate mobile sinter/overdamped {kw}")
    lines += [
        "fix twod all enforce2d",
        "compute ids all property/local patom1 patom2 cutoff radius",
        "compute pc all pair/local p1 p4 cutoff radius",
        "variable speed atom sqrt(vx*vx+vy*vy)",
        "compute vmax all reduce max v_speed",
        "thermo_style custom step time dt c_vmax",
        "thermo_modify norm no",
        "thermo 0",
    ]
    return "\n".join(lines)


def run_three_discs(
    x: np.ndarray,
    radii: np.ndarray,
    *,
    integrator: str,
    mass: float = 1.0,
    dt: float,
    window: float,
    od: Mapping[str, Any] | None = None,
    amin: float = AMIN,
    anchor_middle: bool = True,
    label: str = "",
    t_max: float = 5e3,
    s_first: float = 1e-3,
    growth: float = 1.04,
    m: Material = COPPER,
) -> Trace:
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
    tr = Trace(
        label=label,
        integrator=integrator,
        mass=mass if integrator == "explicit" else float("nan"),
        dt=dt,
    )
    gap0 = -(2 * R - float(np.linalg.norm(x[0] - x[2])))
    lmp = open_lammps()
    run = _Sampler(lmp, tr, R, (LMP_SIZE_ROWS, LMP_STYLE_LOCAL, LMP_TYPE_ARRAY))
    contact_at: float | None = None
    try:
        lmp.commands_string(_script(x, radii, integrator, mass, dt, od, amin, anchor_middle, m))
        lmp.command("run 0 post no")
        run.sample()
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
            t = run.advance(target, every_step=near)
            t, h13 = run.sample()
            failure = run.unstable(h13)
            if failure is not None:
                tr.status, tr.message = "unstable", failure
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
        status, tr.message = lammps_failure(exc)
        tr.status = "unstable" if status == "lost" else status
    finally:
        lmp.close()
    arr = np.array(sorted(set(run.rows)), dtype=float).reshape(-1, 4)
    tr.t, tr.h13, tr.h12, tr.N13 = arr[:, 0], arr[:, 1], arr[:, 2], arr[:, 3]
    return tr


class _Sampler:
    """Samples, advances and checks one three-disc run of :func:`run_three_discs`.

    Parameters
    ----------
    lmp : lammps.lammps
        The instance, set up by :func:`_script`.
    tr : Trace
        The trace being filled (its ``integrator`` and ``dt``; ``wall`` is added to).
    R : float
        Disc radius (m).
    consts : tuple
        ``LMP_SIZE_ROWS, LMP_STYLE_LOCAL, LMP_TYPE_ARRAY`` of the ``lammps`` module.
    """

    def __init__(self, lmp: Any, tr: Trace, R: float, consts: tuple[int, int, int]) -> None:
        self.lmp, self.tr, self.R = lmp, tr, R
        self.consts = consts
        #: (t, h13, h12, N13) of every sample, in the order taken
        self.rows: list[tuple[float, float, float, float]] = []

    def sample(self) -> tuple[float, float]:
        """Record (t, h13, h12, N13) now; returns ``(t, h13)``."""
        lmp, R = self.lmp, self.R
        LMP_SIZE_ROWS, LMP_STYLE_LOCAL, LMP_TYPE_ARRAY = self.consts
        xs = np.array(lmp.numpy.extract_atom("x")[:3, :2], dtype=float)
        ids = np.array(lmp.numpy.extract_atom("id")[:3], dtype=int)
        xs = xs[np.argsort(ids)]
        h13 = 2 * R - float(np.linalg.norm(xs[0] - xs[2]))
        h12 = 2 * R - float(np.linalg.norm(xs[0] - xs[1]))
        n13 = float("nan")
        if lmp.extract_compute("pc", LMP_STYLE_LOCAL, LMP_SIZE_ROWS):
            pairs = (
                np.array(
                    lmp.numpy.extract_compute("ids", LMP_STYLE_LOCAL, LMP_TYPE_ARRAY), dtype=float
                )
                .reshape(-1, 2)
                .astype(int)
            )
            vals = np.array(
                lmp.numpy.extract_compute("pc", LMP_STYLE_LOCAL, LMP_TYPE_ARRAY), dtype=float
            ).reshape(-1, 2)
            hit = [k for k in range(len(pairs)) if sorted(pairs[k]) == [1, 3]]
            if hit:
                n13 = float(vals[hit[0], 0])
        t = float(lmp.get_thermo("time"))
        self.rows.append((t, h13, h12, n13))
        return t, h13

    def advance(self, target: float, every_step: bool) -> float:
        """Run to ``target`` (explicit: whole steps, the first one past it; overdamped: its own
        steps, each one sampled with ``every_step``).  Returns the time reached."""
        lmp, tr = self.lmp, self.tr
        t = float(lmp.get_thermo("time"))
        w0 = time.perf_counter()
        if tr.integrator == "explicit":
            n = max(1, int(math.ceil((target - t) / tr.dt - 1e-9)))
            lmp.command(f"run {n} pre no post no")
        else:
            while t < target:
                lmp.command("run 1 pre no post no")
                t = float(lmp.get_thermo("time"))
                if every_step and t < target:
                    # the sample's own cost is not the integrator's: keep it out of the wall time
                    tr.wall += time.perf_counter() - w0
                    self.sample()
                    w0 = time.perf_counter()
        tr.wall += time.perf_counter() - w0
        return float(lmp.get_thermo("time"))

    def unstable(self, h13: float) -> str | None:
        """Why the run is unstable (NaN, a disc moving > 0.1 R in a step, discs 1 and 3 more
        than R apart), or ``None``."""
        lmp, R = self.lmp, self.R
        vmax = float(lmp.get_thermo("c_vmax"))
        cur_dt = float(lmp.get_thermo("dt"))
        if not (math.isfinite(h13) and math.isfinite(vmax)):
            return "NaN in positions or velocities"
        if self.tr.integrator == "explicit" and vmax * cur_dt > 0.1 * R:
            return f"a disc moves {vmax * cur_dt / R:.3g} R per step"
        if h13 < -R:
            return f"discs 1 and 3 {-h13 / R:.3g} R apart"
        return None


def transient_metrics(
    tr: Trace,
    ref: Trace,
    window: float,
    scales: Mapping[str, float] | None,
    radius: float = TRANSIENT_RADIUS,
    m: Material = COPPER,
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
    out: dict[str, float] = {
        "t_contact": tr.contact_time(),
        "t_contact_shift": tr.contact_time() - ref.contact_time(),
    }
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
    out.update(
        {
            "dev_max": float(np.abs(dev[k]) / h_end),
            "s_dev_max": float(s[k]),
            "dev_sign": float(np.sign(dev[k])),
            "lead_max": float(max(0.0, dev.max()) / h_end),
            "h_ref_window": h_end,
            "h_window": float(np.interp(window, s, h)),
            "N_min": float(n.min()) if len(n) else float("nan"),
            "N_peak": float(n[kp]) if len(n) else float("nan"),
            "N_abs_max": float(np.abs(n).max()) if len(n) else float("nan"),
            "s_release": float(release),
            "s_peak": float(sn[kp]) if len(n) else float("nan"),
            "decay": float(sn[after[0]] - sn[kp]) if len(after) else float("nan"),
            "sign_changes": float(sign_changes(n, 1e-3)) if len(n) else float("nan"),
        }
    )
    if scales:
        T = scales["T"]
        for key in ("s_release", "s_peak", "decay", "s_dev_max"):
            out[f"{key}_over_T"] = out[key] / T
        out["dev_max_over_H"] = float(np.abs(dev[k]) / scales["H"])
    return out
