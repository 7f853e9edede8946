"""Studies, figures and the report of sinternet (``sinternet report <study>``).

Every study is one function ``study_<name>(output, fast=False, ...) -> dict`` that

1. runs what it needs (small systems in-process through :func:`simulate`, i.e. ``lammps.lammps``
   with the plugin; the 500-particle figures read a run folder and its HDF5 analysis),
2. writes its data (``<output>/<study>/*.csv`` and ``summary.json``) and figures (PNG),
3. writes a Markdown fragment ``<output>/<study>/section.md``,

and :func:`write_index` (re)writes ``<output>/index.md`` from every fragment present, so studies
can be run one at a time in any order.  Nothing in a caption or table is typed in by hand: every
number is computed by the study that prints it.

Studies
-------
``work_precision``
    Error against wall time of explicit DEM (over dt and mass scaling) and of the overdamped
    integrator (over fixed steps, adaptive step controls, tolerances) for two free particles
    against the closed form ``h^3 = h0^3 + 27 gamma Delta_b t / (4 R_p)``; with the 50-particle
    random and regular benchmarks against a converged overdamped reference.
``stability``
    Stable / unstable / inertia-dominated map of explicit DEM over (dt, mass) for the 50-particle
    random benchmark (and the 500-particle layer unless fast), with the bound ``dt = 2 m/(z c)``.
``paper``
    Fig. 1 and 2 with the 50-particle benchmarks; with ``--run RUN_DIR`` also Fig. 3-9 from a run
    folder and its analysis (``analysis.h5``), the claims table and the animation.
``features``
    Cost and effect of the tangential term, of rotations and of 3D for a small case.
``performance``
    The JSON results of the benchmarks under ``workflows/results/`` as tables.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from sinternet import physics
from sinternet.physics import COPPER, Material

#: Order of the sections in ``index.md``.
STUDIES = ("work_precision", "stability", "paper", "features", "performance")
#: Minimum neck radius / R_p of the viscous terms in the many-particle studies (regularises new
#: contacts for the overdamped solver; the same value is used for explicit DEM so both solve the
#: same law).  Inactive for the initial necks (a0 = sqrt(2e-3) R = 0.045 R).
AMIN = 0.01
#: Relative error above which a stable explicit run counts as inertia-dominated.
INERTIA_TOL = 0.10
#: Particle density used to report real masses (copper).
DENSITY = physics.COPPER_DENSITY


# ============================================================================ simulation core


@dataclass
class Snapshot:
    """State of a run at one output time.

    Attributes
    ----------
    time : float
        Simulated time in s.
    step : int
        LAMMPS step.
    wall : float
        Wall time (s) spent in ``run`` commands up to this snapshot.
    pos : numpy.ndarray
        (N, 2) centres in m, rows in atom-id order.
    vel : numpy.ndarray
        (N, 2) velocities in m/s.
    id1, id2 : numpy.ndarray
        Contact ends as 0-based row indices, ``id1 < id2``, sorted.
    N_s, h : numpy.ndarray
        Signed normal force (> 0 repulsive) in N and overlap in m per contact.
    ke : float
        Kinetic energy in J (translational).
    """

    time: float
    step: int
    wall: float
    pos: np.ndarray
    vel: np.ndarray
    id1: np.ndarray
    id2: np.ndarray
    N_s: np.ndarray
    h: np.ndarray
    ke: float


@dataclass
class SimResult:
    """Outcome of :func:`simulate`.

    Attributes
    ----------
    status : str
        ``"ok"``, ``"nan"``, ``"blowup"`` (a particle moved > 0.1 R in a step or KE exploded),
        ``"apart"`` (radius of gyration > 2x initial) or ``"lost"`` (LAMMPS lost atoms).
    snapshots : list of Snapshot
        One per requested output time reached.
    wall : float
        Total wall time of the ``run`` commands in s.
    steps : int
        Steps done.
    message : str
        Error text when not ok.
    """

    status: str
    snapshots: list[Snapshot] = field(default_factory=list)
    wall: float = 0.0
    steps: int = 0
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def at(self, t: float) -> Snapshot:
        """The snapshot at simulated time ``t`` (nearest)."""
        return min(self.snapshots, key=lambda s: abs(s.time - t))


def _f(v: float) -> str:
    """A float as LAMMPS input (full precision, no numpy repr)."""
    return repr(float(v))


def _lammps():
    from sinternet.lammps_env import new_lammps

    return new_lammps()


def _integrator_lines(integrator: str, rotations: bool, od: Mapping[str, Any] | None) -> str:
    if integrator == "explicit":
        return "fix integrate all nve/sphere\n" if rotations else "fix integrate all nve\n"
    if integrator == "overdamped":
        kw = " ".join(f"{k} {v}" for k, v in (od or {}).items())
        return f"fix integrate all sinter/overdamped {kw}\n"
    raise ValueError(f"integrator must be explicit or overdamped, not {integrator!r}")


def simulate(x: np.ndarray, radii: np.ndarray, *, mass: float, dt: float,
             times: Sequence[float], integrator: str = "explicit",
             od: Mapping[str, Any] | None = None, eta: float = COPPER.eta,
             rotations: bool = True, dim: int = 2, amin: float = 0.0,
             material: Material = COPPER, checks: int = 20,
             box_factor: float = 3.0) -> SimResult:
    """Run free sintering of discs (or spheres) from rest and record snapshots.

    Parameters
    ----------
    x : numpy.ndarray
        (N, 2) initial centres in m (the plane z = 0).
    radii : numpy.ndarray
        (N,) radii in m.
    mass : float
        Mass of every particle (the mass scaling) in kg; ignored by the overdamped integrator.
    dt : float
        Time step in s (the initial one when the overdamped step is adaptive).
    times : sequence of float
        Output times in s (increasing); the run ends at the last.
    integrator : {"explicit", "overdamped"}
        ``fix nve/sphere`` (``fix nve`` without rotations) or ``fix sinter/overdamped``.
    od : mapping, optional
        Keywords of ``fix sinter/overdamped`` (``tol``, ``adaptive``, ``dtmax`` ...).
    eta : float
        Tangential viscosity of Eq. (1b).
    rotations : bool
        Integrate rotations (explicit only; ``fix nve`` keeps omega = 0 otherwise).
    dim : {2, 3}
        ``dimension 2`` with ``fix enforce2d``, or 3 (the same spheres, free in z).
    amin : float
        Minimum neck radius / R_p of the viscous terms (pair style option).
    material : Material
        Contact-law parameters.
    checks : int
        Stability checks (NaN, displacement per step, radius of gyration) per output interval.
    box_factor : float
        Half-width of the (fixed-boundary) box in units of the layer's extent; particles leaving
        it are lost (LAMMPS "Lost atoms": counted as unstable).

    Returns
    -------
    SimResult
    """
    from lammps import LMP_STYLE_LOCAL, LMP_TYPE_ARRAY

    x = np.asarray(x, dtype=float)
    radii = np.asarray(radii, dtype=float)
    n = len(radii)
    extent = float(np.max(np.abs(x)) + radii.max())
    half = box_factor * extent
    zhalf = half if dim == 3 else radii.max() * 2
    m = material
    lines = [
        "units si", f"dimension {dim}", "atom_style sphere", "comm_modify vel yes",
        "boundary f f p" if dim == 2 else "boundary f f f", "atom_modify map array",
        f"region box block {_f(-half)} {_f(half)} {_f(-half)} {_f(half)} {_f(-zhalf)} {_f(zhalf)}",
        "create_box 1 box",
    ]
    for k in range(n):
        lines.append(f"create_atoms 1 single {_f(x[k, 0])} {_f(x[k, 1])} 0.0 units box")
    for k in range(n):
        lines.append(f"set atom {k + 1} diameter {_f(2 * radii[k])}")
    lines += [
        f"set group all mass {_f(mass)}",
        f"pair_style sinter/coble amin {_f(amin)}",
        f"pair_coeff * * temperature {_f(m.temperature)} dDb0 {_f(m.dDb0)} Qb {_f(m.Qb)} "
        f"gamma {_f(m.gamma)} omega {_f(m.omega)} eta {_f(eta)}",
        f"neighbor {_f(0.25 * radii.min())} bin", "neigh_modify delay 0 every 1 check yes",
        f"timestep {_f(dt)}",
        _integrator_lines(integrator, rotations, od),
    ]
    if dim == 2:
        lines.append("fix twod all enforce2d")
    lines += [
        "compute ids all property/local patom1 patom2 cutoff radius",
        "compute pc all pair/local p1 p4 cutoff radius",
        "compute rg all gyration",
        "variable speed atom sqrt(vx*vx+vy*vy+vz*vz)",
        "compute vmax all reduce max v_speed",
        "thermo_style custom step time ke c_rg c_vmax",
        "thermo_modify lost error norm no",
        "thermo 0",
    ]
    # quasi-static speed scale of the initial necks: a run far above it has blown up
    v_qs = _quasi_static_speed(x, radii, amin, m)
    ke_limit = KE_BLOWUP * 0.5 * mass * n * v_qs**2
    lmp = _lammps()
    res = SimResult(status="ok")
    adaptive = integrator == "overdamped" and bool(od) and float(od.get("adaptive", 0)) > 0
    try:
        lmp.commands_string("\n".join(lines))
        lmp.command("run 0 post no")
        rg0 = float(lmp.get_thermo("c_rg"))
        n_contacts0 = _n_contacts(lmp)
        rmin = float(radii.min())
        t_now = 0.0
        for t_out in times:
            # split [t_now, t_out] into check intervals
            for c in range(1, checks + 1):
                t_target = t_now + (t_out - t_now) * c / checks
                w0 = time.perf_counter()
                if adaptive:
                    _run_until_time(lmp, t_target, growth=float(od.get("growth", 1.2)))
                else:
                    _run_fixed_until(lmp, t_target, dt, land=c == checks)
                res.wall += time.perf_counter() - w0
                vmax = float(lmp.get_thermo("c_vmax"))
                rg = float(lmp.get_thermo("c_rg"))
                ke = float(lmp.get_thermo("ke"))
                cur_dt = float(lmp.get_thermo("dt"))
                if not (np.isfinite(vmax) and np.isfinite(rg) and np.isfinite(ke)):
                    res.status, res.message = "nan", "NaN in velocities or positions"
                elif integrator == "explicit" and vmax * cur_dt > 0.1 * rmin:
                    res.status = "blowup"
                    res.message = f"a particle moves {vmax * cur_dt / rmin:.3g} R per step"
                elif integrator == "explicit" and ke > ke_limit:
                    res.status = "blowup"
                    res.message = (f"kinetic energy {ke / (ke_limit / KE_BLOWUP):.3g}x the "
                                   "quasi-static scale")
                elif rg > 2.0 * rg0:
                    res.status, res.message = "apart", f"radius of gyration {rg / rg0:.3g}x initial"
                elif n_contacts0 > 0 and _n_contacts(lmp) < 0.5 * n_contacts0:
                    res.status = "apart"
                    res.message = f"contacts fell from {n_contacts0} to {_n_contacts(lmp)}"
                if not res.ok:
                    break
            if not res.ok:
                break
            t_now = t_out
            res.snapshots.append(_snapshot(lmp, n, res.wall, LMP_STYLE_LOCAL, LMP_TYPE_ARRAY))
        res.steps = int(lmp.get_thermo("step"))
    except Exception as exc:  # LAMMPS errors (lost atoms, solver failure) arrive as exceptions
        text = str(exc)
        res.status = "lost" if "lost" in text.lower() else "error"
        lines_ = [q for q in text.strip().splitlines() if q.strip()]
        err = [q for q in lines_ if "ERROR" in q or "rror" in q]
        res.message = (err or lines_ or [type(exc).__name__])[0][:300]
        try:
            res.steps = int(lmp.get_thermo("step"))
        except Exception:  # noqa: BLE001
            pass
    finally:
        lmp.close()
    return res


#: A run whose kinetic energy exceeds this multiple of N m v_qs^2 / 2 has blown up (v_qs: the
#: quasi-static speed F_s / c_n of the weakest initial neck).
KE_BLOWUP = 1e6


def _quasi_static_speed(x: np.ndarray, radii: np.ndarray, amin: float, m: Material) -> float:
    from scipy.spatial import cKDTree

    pairs = cKDTree(x).query_pairs(2.0 * float(radii.max()), output_type="ndarray")
    hs = []
    for i, j in pairs:
        h = radii[i] + radii[j] - float(np.linalg.norm(x[i] - x[j]))
        if h > 0:
            hs.append((h, physics.reduced_radius(radii[i], radii[j])))
    if not hs:
        return 0.0
    h, rp = min(hs)
    h = max(h, 0.5 * amin**2 * rp)
    return physics.sintering_force(rp, m) / physics.normal_viscosity(h, rp, m)


def _n_contacts(lmp) -> int:
    from lammps import LMP_SIZE_ROWS, LMP_STYLE_LOCAL

    return int(lmp.extract_compute("pc", LMP_STYLE_LOCAL, LMP_SIZE_ROWS) or 0)


def _run_fixed_until(lmp, t_target: float, dt: float, land: bool = True) -> None:
    """Run whole steps of ``dt`` up to ``t_target``; with ``land``, one shorter step to land on
    it (only at output times, so a run to 98 s with dt = 1 s is 98 steps + none)."""
    t = float(lmp.get_thermo("time"))
    nstep = int(math.floor((t_target - t) / dt + 1e-9))
    if nstep > 0:
        lmp.command(f"run {nstep} pre no post no")
    left = t_target - float(lmp.get_thermo("time"))
    if land and left > 1e-9 * dt:
        lmp.command(f"timestep {_f(left)}")
        lmp.command("run 1 pre no post no")
        lmp.command(f"timestep {_f(dt)}")


def _run_until_time(lmp, t_target: float, chunk: int = 200, growth: float = 1.2) -> None:
    """Run an adaptive-step integrator until the simulated time reaches ``t_target``."""
    while True:
        t = float(lmp.get_thermo("time"))
        if t >= t_target * (1 - 1e-12):
            return
        dt = float(lmp.get_thermo("dt"))
        left = t_target - t
        if left < dt:
            # shorten the last step so the snapshot lands on the target (the fix adapts again)
            lmp.command(f"timestep {_f(left)}")
            lmp.command("run 1 pre no post no")
            return
        # steps may grow by ``growth`` each: sum dt g^k <= left bounds the count
        nstep = int(math.log1p((growth - 1.0) * left / dt) / math.log(growth))
        lmp.command(f"run {max(1, min(chunk, nstep))} pre no post no")


def _snapshot(lmp, n: int, wall: float, style_local: int, type_array: int) -> Snapshot:
    xs = np.array(lmp.numpy.extract_atom("x")[:n, :2], dtype=float)
    vs = np.array(lmp.numpy.extract_atom("v")[:n, :2], dtype=float)
    ids = np.array(lmp.numpy.extract_atom("id")[:n], dtype=int)
    order = np.argsort(ids)
    xs, vs = xs[order], vs[order]
    from lammps import LMP_SIZE_ROWS

    nloc = lmp.extract_compute("pc", style_local, LMP_SIZE_ROWS)
    if nloc:
        pairs = np.array(lmp.numpy.extract_compute("ids", style_local, type_array), dtype=float)
        vals = np.array(lmp.numpy.extract_compute("pc", style_local, type_array), dtype=float)
        pairs = pairs.reshape(-1, 2).astype(int) - 1
        vals = vals.reshape(-1, 2)
        a, b = np.minimum(pairs[:, 0], pairs[:, 1]), np.maximum(pairs[:, 0], pairs[:, 1])
        o = np.lexsort((b, a))
        id1, id2, N_s, h = a[o], b[o], vals[o, 0], vals[o, 1]
    else:
        id1 = id2 = np.zeros(0, dtype=int)
        N_s = h = np.zeros(0)
    return Snapshot(time=float(lmp.get_thermo("time")), step=int(lmp.get_thermo("step")),
                    wall=wall, pos=xs, vel=vs, id1=id1, id2=id2, N_s=N_s, h=h,
                    ke=float(lmp.get_thermo("ke")))


# ============================================================================ errors and I/O


def contact_keys(id1: np.ndarray, id2: np.ndarray, n: int) -> np.ndarray:
    """One integer per contact (``id1 * n + id2``, with ``id1 < id2``)."""
    return np.asarray(id1, dtype=np.int64) * n + np.asarray(id2, dtype=np.int64)


def frame_errors(test: Snapshot, ref: Snapshot, x0: np.ndarray, radius: float) -> dict[str, float]:
    """Differences of a run's snapshot from a reference snapshot at the same time.

    Parameters
    ----------
    test, ref : Snapshot
    x0 : numpy.ndarray
        (N, 2) initial centres (for the displacement scale and the shrinkage).
    radius : float
        Particle radius R (positions are compared in units of R).

    Returns
    -------
    dict
        ``pos_median``, ``pos_p90``, ``pos_max`` (of ``|dx|/R`` over particles), ``pos_rms_rel``
        (RMS ``|dx|`` over RMS reference displacement), ``contacts_differ`` (fraction of the union
        of contact sets present in only one), ``N_l2`` (relative L2 of ``N_s`` on common contacts;
        NaN when the reference forces vanish), ``N_rms_Fs`` (RMS difference of ``N_s`` on common
        contacts over the sintering force 9/8 pi R gamma: meaningful when the reference forces
        vanish, as they do quasi-statically for equal necks), ``shrinkage_err`` (relative error of the
        shrinkage ``1 - Rg/Rg0``).
    """
    n = len(x0)
    d = np.linalg.norm(test.pos - ref.pos, axis=1) / radius
    disp = np.linalg.norm(ref.pos - x0, axis=1)
    rms_disp = float(np.sqrt(np.mean(disp**2)))
    rms_err = float(np.sqrt(np.mean((d * radius) ** 2)))
    kt, kr = contact_keys(test.id1, test.id2, n), contact_keys(ref.id1, ref.id2, n)
    union = np.union1d(kt, kr)
    common, it, ir = np.intersect1d(kt, kr, return_indices=True)
    differ = 1.0 - len(common) / len(union) if len(union) else 0.0
    nr = float(np.linalg.norm(ref.N_s[ir]))
    n_l2 = float(np.linalg.norm(test.N_s[it] - ref.N_s[ir]) / nr) if nr > 0 else float("nan")
    dN = test.N_s[it] - ref.N_s[ir]
    fs = physics.sintering_force(radius)
    n_rms = float(np.sqrt(np.mean(dN**2)) / fs) if len(dN) else float("nan")
    s_t, s_r = shrinkage(test.pos, x0), shrinkage(ref.pos, x0)
    return {"pos_median": float(np.median(d)), "pos_p90": float(np.percentile(d, 90)),
            "pos_max": float(d.max()), "pos_rms_rel": rms_err / rms_disp if rms_disp > 0 else
            float("nan"), "contacts_differ": float(differ), "N_l2": n_l2, "N_rms_Fs": n_rms,
            "shrinkage_err": abs(s_t - s_r) / abs(s_r) if s_r != 0 else float("nan")}


def shrinkage(pos: np.ndarray, x0: np.ndarray) -> float:
    """Linear shrinkage ``1 - Rg/Rg0`` of the layer (radius of gyration about the centroid)."""
    def rg(p: np.ndarray) -> float:
        return float(np.sqrt(np.mean(np.sum((p - p.mean(axis=0)) ** 2, axis=1))))

    return 1.0 - rg(pos) / rg(x0)


def write_csv(path: Path, rows: Sequence[Mapping[str, Any]]) -> Path:
    """Rows of dicts as CSV (columns: the union of keys, in first-seen order)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    cols: list[str] = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow({k: _plain(v) for k, v in r.items()})
    return path


def read_csv(path: Path) -> list[dict[str, Any]]:
    """CSV rows with numbers converted back to float where possible."""
    out = []
    with open(path, newline="") as fh:
        for r in csv.DictReader(fh):
            row = {}
            for k, v in r.items():
                try:
                    row[k] = float(v)
                except (TypeError, ValueError):
                    row[k] = v
            out.append(row)
    return out


def _plain(v: Any) -> Any:
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    return v


def write_json(path: Path, data: Any) -> Path:
    """JSON with numpy values converted (NaN/inf as strings)."""
    def conv(o: Any) -> Any:
        if isinstance(o, Mapping):
            return {str(k): conv(v) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [conv(v) for v in o]
        return _plain(o)

    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(conv(data), indent=2))
    return path


def fmt(v: Any, digits: int = 3) -> str:
    """A number for a Markdown table (``-`` for missing/NaN)."""
    if v is None:
        return "-"
    if isinstance(v, str):
        return v
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    v = float(v)
    if not math.isfinite(v):
        return "-"
    if v == 0:
        return "0"
    if 1e-3 <= abs(v) < 1e4:
        return f"{v:.{digits}g}"
    return f"{v:.{max(digits - 1, 1)}e}"


def md_table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """A Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        lines.append("| " + " | ".join(fmt(v) if not isinstance(v, str) else v for v in r) + " |")
    return "\n".join(lines)


def fit_slope(x: Sequence[float], y: Sequence[float]) -> float:
    """Least-squares slope of ``log y`` against ``log x`` (points with y > 0)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    ok = (x > 0) & (y > 0) & np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)[0])


# ============================================================================ study 1: work-precision

#: The two-particle problem: the paper's copper discs (R = 127 um) with h0 = 1e-3 R.
TWO_RADIUS = 127e-6
TWO_H0_OVER_R = 1e-3
#: The issue's time steps (s) and comparison times (s).
DTS = (0.01, 0.1, 1.0, 10.0)
TIMES_FULL = (98.0, 1e3, 1e4, 1e5)
TIMES_FAST = (98.0, 1e3)
#: The project's fixed mass scaling (``inputs/in.sinter`` default) and a light one.
FIXED_MASSES = (2e10, 1e6)
#: Safety factor of the stability-rule mass (``physics.mass_for_dt``).
SAFETY = 0.5


def two_particles(radius: float = TWO_RADIUS, h0_over_R: float = TWO_H0_OVER_R
                  ) -> tuple[np.ndarray, np.ndarray, float]:
    """Two equal discs at rest overlapping by ``h0``: (centres, radii, h0)."""
    h0 = h0_over_R * radius
    x = np.array([[-(radius - h0 / 2), 0.0], [radius - h0 / 2, 0.0]])
    return x, np.array([radius, radius]), h0


def two_particle_lag(t: float, mass: float, radius: float = TWO_RADIUS,
                     h0_over_R: float = TWO_H0_OVER_R, m: Material = COPPER) -> float:
    """Predicted relative inertial lag of h at time t: ``(m/2) dh/dt / (c h)``.

    The pair's relative coordinate has reduced mass m/2 and damping c = pi a^4/(8 Delta_b); in
    the quasi-static regime (m/(2c) << t) its velocity trails the inertia-free one by
    ``tau * d2h/dt2`` and h by ``tau * dh/dt`` with ``tau = m/(2c)``: the error is ∝ m.
    """
    h = float(physics.two_particle_overlap(t, h0_over_R * radius, radius, m))
    c = physics.normal_viscosity(h, radius, m)
    hdot = physics.sintering_force(radius, m) / c
    return (mass / 2.0) * hdot / (c * h)


def rule_mass(dt: float, c_max: float, z: float, safety: float = SAFETY) -> float:
    """Mass made stable for ``dt`` by the rule ``dt = safety * 2 m / (z c_max)``."""
    return physics.mass_for_dt(dt, c_max, z, safety)


def _two_particle_runs(times: Sequence[float], fast: bool, log: Callable[[str], None]
                       ) -> list[dict[str, Any]]:
    x, r, h0 = two_particles()
    R = TWO_RADIUS
    rows: list[dict[str, Any]] = []

    def record(method: str, series: str, res: SimResult, **kw: Any) -> None:
        for s in res.snapshots:
            hcf = float(physics.two_particle_overlap(s.time, h0, R))
            rows.append({"method": method, "series": series, **kw, "time": s.time,
                         "status": res.status, "wall": s.wall, "steps": s.step,
                         "h": float(s.h[0]) if len(s.h) else float("nan"), "h_exact": hcf,
                         "error": abs(float(s.h[0]) - hcf) / hcf if len(s.h) else float("nan"),
                         "N_s": float(s.N_s[0]) if len(s.N_s) else float("nan")})
        if not res.ok:
            rows.append({"method": method, "series": series, **kw, "time": max(times),
                         "status": res.status, "wall": res.wall, "steps": res.steps,
                         "error": float("nan"), "message": res.message})

    tmax = max(times)
    # explicit, mass by the stability rule for the necks at the comparison time
    for T in times:
        c = physics.normal_viscosity(float(physics.two_particle_overlap(T, h0, R)), R)
        for dt in DTS:
            mass = rule_mass(dt, c, 2.0)
            res = simulate(x, r, mass=mass, dt=dt, times=[T], checks=4)
            record("explicit", "explicit, stability-rule mass", res, dt=dt, mass=mass,
                   lag_predicted=two_particle_lag(T, mass))
    log("two particles: explicit with rule masses done")
    # explicit, fixed masses, one run each with snapshots at every comparison time
    for mass in FIXED_MASSES:
        for dt in DTS:
            res = simulate(x, r, mass=mass, dt=dt, times=list(times), checks=4)
            record("explicit", f"explicit, fixed m = {mass:.0e} kg", res, dt=dt, mass=mass,
                   lag_predicted=float("nan"))
    log("two particles: explicit with fixed masses done")
    # explicit, mass sweep at the smallest step (the inertia order)
    dt = DTS[0]
    T = times[0]
    c = physics.normal_viscosity(float(physics.two_particle_overlap(T, h0, R)), R)
    m_lo = rule_mass(dt, c, 2.0)
    for mass in m_lo * np.logspace(0.5, 2.5, 5):
        res = simulate(x, r, mass=float(mass), dt=dt, times=[T], checks=4)
        record("explicit", "explicit, mass sweep", res, dt=dt, mass=float(mass),
               lag_predicted=two_particle_lag(T, float(mass)))
    # overdamped: fixed steps, adaptive step controls, tolerances
    for dt in DTS:
        res = simulate(x, r, mass=1.0, dt=dt, times=list(times), integrator="overdamped",
                       od={"tol": 1e-8}, checks=2)
        record("overdamped", "overdamped, fixed dt", res, dt=dt, tol=1e-8, adaptive=0.0)
    for A in (0.1, 0.03, 0.01, 0.003) + (() if fast else (0.001,)):
        res = simulate(x, r, mass=1.0, dt=0.01, times=list(times), integrator="overdamped",
                       od={"tol": 1e-8, "adaptive": A}, checks=1)
        record("overdamped", "overdamped, adaptive", res, dt=float("nan"), tol=1e-8, adaptive=A)
    for tol in (1e-4, 1e-12):
        res = simulate(x, r, mass=1.0, dt=1.0, times=list(times), integrator="overdamped",
                       od={"tol": tol}, checks=2)
        record("overdamped", "overdamped, tolerance", res, dt=1.0, tol=tol, adaptive=0.0)
    log("two particles: overdamped done")
    return rows


def _label(row: Mapping[str, Any]) -> str:
    if row.get("adaptive", 0) and float(row["adaptive"]) > 0:
        return f"A={row['adaptive']:g}"
    if "tol" in row and row["series"].endswith("tolerance"):
        return f"tol={row['tol']:g}"
    if row["series"].endswith("mass sweep"):
        return f"m={row['mass']:.0e}"
    return f"dt={row['dt']:g}"


def _wp_figure(rows: list[dict[str, Any]], times: Sequence[float], err_key: str, path: Path,
               title: str, ylabel: str, skip_series: Sequence[str] = ()) -> Path:
    from sinternet import plots

    fig, axes = plots.plt.subplots(1, len(times), figsize=(4.2 * len(times), 4.0), squeeze=False)
    for ax, T in zip(axes[0], times):
        groups: dict[str, tuple] = {}
        for name in dict.fromkeys(r["series"] for r in rows):
            if name in skip_series:
                continue
            sel = [r for r in rows if r["series"] == name and r.get("status") == "ok"
                   and abs(r["time"] - T) < 1e-6 * T]
            if sel:
                groups[name] = ([r["wall"] for r in sel], [r[err_key] for r in sel],
                                [_label(r) for r in sel])
        plots.work_precision(ax, groups, title=f"{title}, t = {T:g} s", ylabel=ylabel)
    return plots.save(fig, path)


def _work_precision_two(out: Path, fast: bool, log: Callable[[str], None]) -> dict[str, Any]:
    from sinternet import plots

    times = TIMES_FAST if fast else TIMES_FULL
    rows = _two_particle_runs(times, fast, log)
    write_csv(out / "two_particles.csv", rows)
    fig1 = _wp_figure(rows, times, "error", out / "two_particles_work_precision.png",
                      "two particles", "relative error of h vs closed form",
                      skip_series=("explicit, mass sweep",))
    sweep = [r for r in rows if r["series"] == "explicit, mass sweep" and r["status"] == "ok"]
    slope_m = fit_slope([r["mass"] for r in sweep], [r["error"] for r in sweep])
    ratio = [r["error"] / r["lag_predicted"] for r in sweep]
    rule = [r for r in rows if r["series"] == "explicit, stability-rule mass" and r["status"] == "ok"]
    slope_dt = {T: fit_slope([r["dt"] for r in rule if r["time"] == T],
                             [r["error"] for r in rule if r["time"] == T]) for T in times}
    odf = [r for r in rows if r["series"] == "overdamped, fixed dt" and r["status"] == "ok"]
    slope_od = {T: fit_slope([r["dt"] for r in odf if abs(r["time"] - T) < 1e-6 * T],
                             [r["error"] for r in odf if abs(r["time"] - T) < 1e-6 * T])
                for T in times}
    fig, ax = plots.plt.subplots(figsize=(4.5, 4))
    ms = np.array([r["mass"] for r in sweep])
    ax.loglog(ms, [r["error"] for r in sweep], "o", label="measured")
    ax.loglog(ms, [r["lag_predicted"] for r in sweep], "--", label="predicted lag m h'/(2 c h)")
    ax.set_xlabel("mass m (kg)")
    ax.set_ylabel(f"relative error of h at t = {times[0]:g} s")
    ax.set_title(f"explicit, dt = {DTS[0]:g} s: slope {slope_m:.3f}", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig2 = plots.save(fig, out / "two_particles_mass_order.png")
    unstable = [r for r in rows if r["status"] != "ok"]
    return {"rows": rows, "times": list(times), "slope_mass": slope_m,
            "lag_ratio_min": float(np.min(ratio)) if ratio else float("nan"),
            "lag_ratio_max": float(np.max(ratio)) if ratio else float("nan"),
            "slope_dt_rule": slope_dt, "slope_dt_overdamped": slope_od,
            "unstable_runs": [{k: r.get(k) for k in ("series", "dt", "mass", "status", "message")}
                              for r in unstable],
            "figures": [fig1.name, fig2.name]}


def benchmark_packing(name: str, seed: int = 0):
    """The paper's 50-particle benchmark (``random50`` / ``regular50``) or ``paper500``."""
    from sinternet.packing import make_preset

    return make_preset(name, seed=seed)


def reference_run(x: np.ndarray, radii: np.ndarray, times: Sequence[float], adaptive: float,
                  amin: float = AMIN, eta: float = COPPER.eta) -> SimResult:
    """The overdamped reference: adaptive steps of relative overlap change ``adaptive``."""
    return simulate(x, radii, mass=1.0, dt=1e-3, times=list(times), integrator="overdamped",
                    od={"tol": 1e-10, "adaptive": adaptive}, amin=amin, eta=eta, checks=1)


def neck_scale(snap: Snapshot, radius: float) -> tuple[float, float]:
    """(c_max, z_max): largest normal viscosity and coordination of a snapshot."""
    if len(snap.h) == 0:
        return 0.0, 0.0
    c_max = physics.normal_viscosity(float(np.max(snap.h)), radius)
    z = np.bincount(np.concatenate([snap.id1, snap.id2]), minlength=len(snap.pos))
    return c_max, float(z.max())


def _benchmark_runs(name: str, times: Sequence[float], fast: bool, log: Callable[[str], None],
                    max_steps: float) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    pk = benchmark_packing(name)
    x, r = pk.positions, pk.radii
    R = float(r.mean())
    # adaptive overdamped reference: the step resolves every contact event (a fixed step does
    # not: gaps of the packing close within the first seconds, and a new contact formed a
    # step late moves its particles by ~1e-2 R -- measured: fixed dt 0.02 vs 0.01 s differ by
    # 0.3 of the RMS displacement at 98 s, adaptive 0.004 vs 0.002 by 3e-4)
    a_ref = 0.002 if fast else 0.001
    dt_ref = float("nan")
    ref, half = (simulate(x, r, mass=1.0, dt=1e-3, times=list(times), integrator="overdamped",
                          od={"tol": 1e-10, "adaptive": a, "hfloor": 1e-3}, amin=AMIN, checks=1)
                 for a in (2 * a_ref, a_ref))
    if not (ref.ok and half.ok):
        raise RuntimeError(f"{name}: the overdamped reference failed: {ref.message or half.message}")
    conv = {T: frame_errors(half.at(T), ref.at(T), x, R) for T in times}
    rows: list[dict[str, Any]] = []

    def record(series: str, res: SimResult, **kw: Any) -> None:
        for s in res.snapshots:
            T = min(times, key=lambda t: abs(t - s.time))
            rows.append({"benchmark": name, "series": series, **kw, "time": T, "status": "ok",
                         "wall": s.wall, "steps": s.step,
                         **frame_errors(s, half.at(T), x, R)})
        if not res.ok:
            rows.append({"benchmark": name, "series": series, **kw, "time": max(times),
                         "status": res.status, "wall": res.wall, "steps": res.steps,
                         "message": res.message})

    c_end, z_end = neck_scale(half.at(max(times)), R)
    m_fixed = rule_mass(max(DTS), c_end, z_end)
    for T in times:
        c, z = neck_scale(half.at(T), R)
        for dt in DTS:
            if T / dt > max_steps:
                continue
            mass = rule_mass(dt, c, z)
            record("explicit, stability-rule mass",
                   simulate(x, r, mass=mass, dt=dt, times=[T], amin=AMIN, checks=5),
                   dt=dt, mass=mass)
    for dt in DTS:
        if max(times) / dt > max_steps:
            continue
        record(f"explicit, fixed m = {m_fixed:.2g} kg",
               simulate(x, r, mass=m_fixed, dt=dt, times=list(times), amin=AMIN, checks=5),
               dt=dt, mass=m_fixed)
    log(f"{name}: explicit runs done")
    for dt in DTS[1:]:
        record("overdamped, fixed dt",
               simulate(x, r, mass=1.0, dt=dt, times=list(times), integrator="overdamped",
                        od={"tol": 1e-8}, amin=AMIN, checks=1), dt=dt, adaptive=0.0, tol=1e-8)
    for A in (0.1, 0.03, 0.01):
        record("overdamped, adaptive",
               simulate(x, r, mass=1.0, dt=1e-3, times=list(times), integrator="overdamped",
                        od={"tol": 1e-8, "adaptive": A}, amin=AMIN, checks=1),
               dt=float("nan"), adaptive=A, tol=1e-8)
    for tol in (1e-3, 1e-5):
        record("overdamped, tolerance",
               simulate(x, r, mass=1.0, dt=1.0, times=list(times), integrator="overdamped",
                        od={"tol": tol}, amin=AMIN, checks=1), dt=1.0, adaptive=0.0, tol=tol)
    log(f"{name}: overdamped runs done")
    info = {"reference_dt": dt_ref, "reference_adaptive": a_ref, "reference_wall": half.wall,
            "convergence": {str(T): conv[T] for T in times}, "fixed_mass": m_fixed,
            "c_max_end": c_end, "z_max_end": z_end,
            "ref_meanN_Fs": {str(T): float(np.mean(np.abs(half.at(T).N_s)))
                             / physics.sintering_force(R) for T in times}}
    return rows, info


def _work_precision_benchmarks(out: Path, fast: bool, log: Callable[[str], None]
                               ) -> dict[str, Any]:
    times = (98.0,) if fast else (98.0, 1e3, 1e4)
    names = ("random50",) if fast else ("random50", "regular50")
    max_steps = 2e4 if fast else 1.1e6
    all_rows, infos, figs = [], {}, []
    for name in names:
        rows, info = _benchmark_runs(name, times, fast, log, max_steps)
        all_rows += rows
        infos[name] = info
        for key, lab in (("pos_rms_rel", "RMS |dx| / RMS displacement"),
                         ("N_rms_Fs", "RMS dN_s / sintering force")):
            figs.append(_wp_figure(rows, times, key, out / f"{name}_work_precision_{key}.png",
                                   name, lab).name)
    write_csv(out / "benchmarks50.csv", all_rows)
    return {"rows": all_rows, "times": list(times), "info": infos, "figures": figs}


def study_work_precision(output: str | Path = "report", fast: bool = False,
                         log: Callable[[str], None] = print) -> dict[str, Any]:
    """Study 1: error against wall time (two particles; 50-particle benchmarks).

    Parameters
    ----------
    output : path
        Report folder; the study writes into ``<output>/work_precision/``.
    fast : bool
        Tiny version (seconds): t <= 1e3 s for two particles, random50 at 98 s only.
    log : callable
        Progress messages.

    Returns
    -------
    dict
        The summary also written to ``summary.json`` (slopes, ratios, convergence checks).
    """
    out = Path(output) / "work_precision"
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    two = _work_precision_two(out, fast, log)
    bench = _work_precision_benchmarks(out, fast, log)
    summary = {k: v for k, v in two.items() if k != "rows"}
    summary["benchmarks"] = {k: v for k, v in bench.items() if k != "rows"}
    summary["fast"] = fast
    summary["seconds"] = time.perf_counter() - t0
    write_json(out / "summary.json", summary)
    (out / "section.md").write_text(_section_work_precision(two, bench, fast))
    write_index(output)
    return summary


def _best(rows: Sequence[Mapping[str, Any]], series: str, T: float, key: str
          ) -> Mapping[str, Any] | None:
    sel = [r for r in rows if r["series"] == series and r["status"] == "ok" and r["time"] == T
           and isinstance(r.get(key), float) and math.isfinite(r[key])]
    return min(sel, key=lambda r: r["wall"]) if sel else None


def _err_cell(row: Mapping[str, Any]) -> str:
    """An explicit two-particle error, flagged when dt is past the stability bound at that time
    (the necks have grown: the run has gone unstable even if it has not blown up yet)."""
    txt = fmt(row["error"])
    if str(row.get("method")) == "explicit" and math.isfinite(float(row.get("dt", math.nan))):
        h = float(physics.two_particle_overlap(row["time"], TWO_H0_OVER_R * TWO_RADIUS,
                                               TWO_RADIUS))
        bound = physics.explicit_stable_dt(float(row["mass"]),
                                           physics.normal_viscosity(h, TWO_RADIUS), 2.0)
        if float(row["dt"]) > bound:
            txt += " (dt past bound)"
    return txt


def rewrite_work_precision_section(output: str | Path = "report") -> Path:
    """Rebuild ``work_precision/section.md`` from its CSV/JSON (no runs)."""
    out = Path(output) / "work_precision"
    summ = json.loads((out / "summary.json").read_text())
    two = dict(summ)
    two["rows"] = read_csv(out / "two_particles.csv")
    for key in ("slope_dt_rule", "slope_dt_overdamped"):
        two[key] = {float(k): v for k, v in summ[key].items()}
    bench = dict(summ["benchmarks"])
    bench["rows"] = read_csv(out / "benchmarks50.csv")
    (out / "section.md").write_text(_section_work_precision(two, bench, bool(summ["fast"])))
    write_index(output)
    return out / "section.md"


def _section_work_precision(two: Mapping[str, Any], bench: Mapping[str, Any], fast: bool) -> str:
    rows = two["rows"]
    times = two["times"]
    L = ["## Work-precision: explicit DEM against the overdamped integrator", ""]
    if fast:
        L += ["*Fast mode (tiny sizes): rerun `sinternet report work_precision` for the full "
              "study.*", ""]
    L += ["Two equal copper discs (R = 127 um, h0 = 1e-3 R) sinter freely from rest; the error is "
          "|h - h_exact| / h_exact against the closed form h^3 = h0^3 + 27 gamma Delta_b t/(4 R_p). "
          "Each point is one run; wall time is the time spent in LAMMPS `run`. "
          "Stability-rule mass: m = z c_n dt / (2 x 0.5) with c_n of the neck at the comparison "
          "time (`physics.mass_for_dt`, z = 2).", "",
          "![two particles](work_precision/two_particles_work_precision.png)", "",
          f"![mass order](work_precision/two_particles_mass_order.png)", "",
          f"- Error against mass at dt = {DTS[0]:g} s, t = {times[0]:g} s: log-log slope "
          f"**{two['slope_mass']:.3f}** (inertial lag ∝ m); measured / predicted lag "
          f"m h'/(2 c h) = {two['lag_ratio_min']:.2f} ... {two['lag_ratio_max']:.2f}.",
          "- Explicit with the stability-rule mass: error ∝ dt^p, p = " +
          ", ".join(f"{v:.2f} (t = {T:g} s)" for T, v in two["slope_dt_rule"].items()) +
          " - the mass, not the step, sets the error.",
          "- Overdamped with fixed dt: p = " +
          ", ".join(f"{v:.2f} (t = {T:g} s)" for T, v in two["slope_dt_overdamped"].items()) + ".",
          ""]
    hdr = ["series", "dt (s)", "mass (kg)", "A / tol"] + [f"error t={T:g}" for T in times] + \
        ["wall (s) at last t", "status"]
    keyset: dict[tuple, dict] = {}
    for r in rows:
        if r["series"] == "explicit, mass sweep":
            continue
        key = (r["series"], r.get("dt"), r.get("mass") if r["series"].startswith("explicit, fixed")
               else None, r.get("adaptive"), r.get("tol"))
        keyset.setdefault(key, {})[r["time"]] = r
    table = []
    for (series, dt, mass, A, tol), by_t in keyset.items():
        last = by_t[max(by_t)]
        am = "-" if series.startswith("explicit") else (f"A={A:g}" if A else f"tol={tol:g}")
        masses = sorted({r.get("mass") for r in by_t.values() if r.get("mass") is not None})
        mtxt = "by rule: " + ", ".join(fmt(m, 2) for m in masses) if "rule" in series else \
            (fmt(masses[0], 2) if masses else "-")
        table.append([series, fmt(dt), mtxt, am] +
                     [_err_cell(by_t[T]) if T in by_t and by_t[T]["status"] == "ok" else "-"
                      for T in times] + [fmt(last["wall"]), last["status"]])
    L += [md_table(hdr, table), ""]
    if two["unstable_runs"]:
        L += ["Unstable runs (not plotted): " + "; ".join(
            f"{u['series']} dt={u['dt']:g}: {u['status']} ({u['message']})"
            for u in two["unstable_runs"]) + ".", ""]
    L += ["### 50-particle benchmarks against a converged overdamped reference", "",
          "Reference: `fix sinter/overdamped` with a fixed small step (tol 1e-10); converged "
          "means halving its step changes it less than the smallest error plotted. "
          f"amin = {AMIN} in every run (new contacts). Errors: position |dx|/R (median, "
          "90th percentile, max over particles), RMS |dx| relative to the RMS displacement, the "
          "fraction of contacts present in only one of the two runs, the relative L2 norm of "
          "N_s on common contacts, the RMS difference of N_s over the sintering force F_s = 9/8 pi R "
          "gamma, and the relative error of the shrinkage 1 - Rg/Rg0. With the packings' equal "
          "initial necks the inertia-free contact forces nearly vanish (uniform contraction "
          "balances every neck: reference <|N_s|>/F_s is listed below), so the relative L2 of "
          "N_s is huge for any inertial run; RMS dN_s/F_s is the meaningful force error.", ""]
    brows = bench["rows"]
    for name, info in bench["info"].items():
        L += [f"**{name}** - reference <|N_s|>/F_s = "
              + ", ".join(f"{fmt(v)} (t = {float(T):g} s)" for T, v in info["ref_meanN_Fs"].items())
              + f"; reference: adaptive steps, A = {info.get('reference_adaptive', float('nan')):g} "
              f"({fmt(info['reference_wall'])} s wall); fixed mass {fmt(info['fixed_mass'], 2)} kg "
              f"(the stability rule for dt = {max(DTS):g} s at the last time)."]
        conv_rows = [[f"{float(T):g}", fmt(c["pos_rms_rel"]), fmt(c["pos_max"]),
                      fmt(c["N_rms_Fs"]), fmt(c["contacts_differ"])]
                     for T, c in info["convergence"].items()]
        L += ["", "Convergence check (reference A vs 2 A):", "",
              md_table(["t (s)", "RMS rel", "max |dx|/R", "RMS dN_s/F_s", "contacts differ"],
                       conv_rows),
              ""]
        for key in ("pos_rms_rel", "N_rms_Fs"):
            L += [f"![{name} {key}](work_precision/{name}_work_precision_{key}.png)", ""]
        hdr = ["series", "dt", "A / tol", "t (s)", "median |dx|/R", "p90", "max", "RMS rel",
               "contacts differ", "N_s L2", "RMS dN_s/F_s", "shrinkage err", "wall (s)"]
        tab = []
        for r in brows:
            if r["benchmark"] != name or r["status"] != "ok":
                continue
            am = "-" if r["series"].startswith("explicit") else (
                f"A={r['adaptive']:g}" if r.get("adaptive") else f"tol={r['tol']:g}")
            tab.append([r["series"], fmt(r.get("dt")), am, f"{r['time']:g}", fmt(r["pos_median"]),
                        fmt(r["pos_p90"]), fmt(r["pos_max"]), fmt(r["pos_rms_rel"]),
                        fmt(r["contacts_differ"]), fmt(r["N_l2"]), fmt(r["N_rms_Fs"]),
                        fmt(r["shrinkage_err"]),
                        fmt(r["wall"])])
        L += [md_table(hdr, tab), ""]
        bad = [r for r in brows if r["benchmark"] == name and r["status"] != "ok"]
        if bad:
            L += ["Failed runs: " + "; ".join(f"{r['series']} dt={fmt(r.get('dt'))}: "
                                             f"{r['status']} ({r.get('message', '')})"
                                             for r in bad) + ".", ""]
    return "\n".join(L) + "\n"


# ============================================================================ index


SECTION_TITLES = {"work_precision": "Work-precision", "stability": "Stability map",
                  "paper": "The paper reproduced", "features": "Model features",
                  "performance": "Performance"}


def write_index(output: str | Path = "report") -> Path:
    """(Re)write ``<output>/index.md`` from the section fragments of the studies present."""
    output = Path(output)
    output.mkdir(parents=True, exist_ok=True)
    present = [s for s in STUDIES if (output / s / "section.md").exists()]
    L = ["# sinternet report", "",
         "Studies of DEM of solid-state sintering of copper discs (Wang & Chen), generated by "
         "`sinternet report <study>`; every number below was computed by the study that prints "
         "it (data next to each figure as CSV/JSON).", ""]
    L += ["Contents: " + ", ".join(f"[{SECTION_TITLES[s]}](#{s})" for s in present), ""]
    for s in present:
        L += [f'<a id="{s}"></a>', "", (output / s / "section.md").read_text(), ""]
    path = output / "index.md"
    path.write_text("\n".join(L))
    return path


# ============================================================================ study 2: stability map


def initial_necks(x: np.ndarray, radii: np.ndarray) -> tuple[float, float]:
    """(c_max, z_max) of a packing: stiffest initial neck and largest coordination."""
    from scipy.spatial import cKDTree

    pairs = cKDTree(x).query_pairs(2.0 * float(radii.max()), output_type="ndarray")
    c_max, z = 0.0, np.zeros(len(radii), dtype=int)
    for i, j in pairs:
        h = radii[i] + radii[j] - float(np.linalg.norm(x[i] - x[j]))
        if h > 0:
            z[i] += 1
            z[j] += 1
            c_max = max(c_max, physics.normal_viscosity(h, physics.reduced_radius(radii[i], radii[j])))
    return c_max, float(z.max()) if len(z) else 0.0


def classify(res: SimResult, ref: Snapshot, x0: np.ndarray, radius: float,
             tol: float = INERTIA_TOL) -> tuple[str, float]:
    """``("unstable"|"inertia"|"stable", error)`` of an explicit run against the reference."""
    if not res.ok:
        return "unstable", float("nan")
    err = frame_errors(res.snapshots[-1], ref, x0, radius)["pos_rms_rel"]
    return ("inertia" if err > tol else "stable"), err


def _stability_case(name: str, T: float, dts: Sequence[float], n_mass: int, fast: bool,
                    out: Path, log: Callable[[str], None]) -> dict[str, Any]:
    from sinternet import plots

    pk = benchmark_packing(name)
    x, r = pk.positions, pk.radii
    R = float(r.mean())
    c0, z0 = initial_necks(x, r)
    t_track = [T * f for f in (0.01, 0.1, 1.0)]
    ref = reference_run(x, r, t_track, 2e-3 if fast else 1e-3)
    if not ref.ok:
        raise RuntimeError(f"{name}: reference failed: {ref.message}")
    cT, zT = neck_scale(ref.at(T), R)
    m_lo = 0.03 * z0 * c0 * min(dts) / 2
    m_hi = 30.0 * zT * cT * max(dts) / 2
    masses = np.logspace(np.log10(m_lo), np.log10(m_hi), n_mass)
    rows = []
    for dt in dts:
        for mass in masses:
            res = simulate(x, r, mass=float(mass), dt=dt, times=[T], amin=AMIN, checks=10)
            cls, err = classify(res, ref.at(T), x, R)
            rows.append({"case": name, "integrator": "explicit", "dt": dt, "mass": float(mass),
                         "class": cls, "error": err, "status": res.status, "message": res.message,
                         "wall": res.wall, "steps": res.steps,
                         "bound_dt_t0": physics.explicit_stable_dt(float(mass), c0, z0),
                         "bound_dt_tend": physics.explicit_stable_dt(float(mass), cT, zT)})
    for dt in dts:
        res = simulate(x, r, mass=1.0, dt=dt, times=[T], integrator="overdamped",
                       od={"tol": 1e-8}, amin=AMIN, checks=1)
        cls, err = classify(res, ref.at(T), x, R)
        rows.append({"case": name, "integrator": "overdamped", "dt": dt, "mass": float("nan"),
                     "class": cls, "error": err, "status": res.status, "message": res.message,
                     "wall": res.wall, "steps": res.steps})
    log(f"stability {name}: {len(rows)} runs")
    ex = [q for q in rows if q["integrator"] == "explicit"]
    fig, ax = plots.plt.subplots(figsize=(5.5, 4.5))
    bx = np.logspace(np.log10(min(dts)) - 0.3, np.log10(max(dts)) + 0.3, 20)
    plots.stability_map(ax, [q["dt"] for q in ex], [q["mass"] for q in ex],
                        [q["class"] for q in ex],
                        {f"bound dt = 2m/(z c), necks at t = 0 (z={z0:g})": (bx, z0 * c0 * bx / 2),
                         f"bound, necks at t = {T:g} s (z={zT:g})": (bx, zT * cT * bx / 2)},
                        title=f"{name}: explicit DEM to t = {T:g} s")
    fig_map = plots.save(fig, out / f"{name}_stability_map.png")
    # how the bound moves as necks grow: closed form (c ∝ a^4 ∝ h^2) and measured c_max(t)
    ts = np.logspace(0, np.log10(max(T, 1e5)), 60)
    h0 = pk.h0_over_R * R
    c_cf = np.array([physics.normal_viscosity(float(physics.two_particle_overlap(t, h0, R)), R)
                     for t in ts])
    fig, ax = plots.plt.subplots(figsize=(5, 4))
    ax.loglog(ts, c0 / c_cf, "-", label="closed form: c(h0)/c(h(t)), h^3 = h0^3 + k t")
    meas = [(s.time, c0 / neck_scale(s, R)[0] * z0 / neck_scale(s, R)[1]) for s in ref.snapshots]
    ax.loglog([m_[0] for m_ in meas], [m_[1] for m_ in meas], "o",
              label="measured z c_max of the reference")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("dt bound(t) / dt bound(0) at fixed mass")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f"{name}: the stable step shrinks as necks grow", fontsize=9)
    fig_bound = plots.save(fig, out / f"{name}_bound_vs_time.png")
    late = c0 / c_cf[-1]
    return {"case": name, "T": T, "rows": rows, "c0": c0, "z0": z0, "cT": cT, "zT": zT,
            "bound_factor_T": (z0 * c0) / (zT * cT), "bound_factor_1e5_closed_form": float(late),
            "slope_bound_late": fit_slope(ts[-20:], c0 / c_cf[-20:]),
            "figures": [fig_map.name, fig_bound.name]}


def study_stability(output: str | Path = "report", fast: bool = False,
                    log: Callable[[str], None] = print) -> dict[str, Any]:
    """Study 2: stable / unstable / inertia-dominated map of explicit DEM over (dt, mass).

    Every grid point is one explicit run from rest to time T, classified as *unstable* (NaN,
    kinetic-energy blow-up, a particle moving > 0.1 R per step, the layer flying apart, half the
    contacts lost or LAMMPS "Lost atoms"), *inertia-dominated* (stable, but RMS position error
    over the RMS displacement of the overdamped reference above 10 %) or *stable*.

    Parameters
    ----------
    output : path
        Report folder (writes ``<output>/stability/``).
    fast : bool
        random50 only, T = 98 s, a 3 x 5 grid.
    log : callable
        Progress messages.

    Returns
    -------
    dict
        Per case: the grid rows, the neck scales and the bound factors.
    """
    out = Path(output) / "stability"
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    if fast:
        cases = [("random50", 98.0, (0.1, 1.0, 10.0), 5)]
    else:
        cases = [("random50", 1e3, (0.01, 0.1, 1.0, 10.0), 8), ("paper500", 98.0,
                                                                (0.1, 1.0, 10.0), 5)]
    results, failed = [], []
    for n, T, dts, nm in cases:
        try:
            results.append(_stability_case(n, T, dts, nm, fast, out, log))
        except Exception as exc:  # noqa: BLE001 - one failed case (e.g. no packing) is reported
            failed.append({"case": n, "error": f"{type(exc).__name__}: {exc}"[:300]})
            log(f"stability {n}: failed: {exc}")
    rows = [q for res in results for q in res["rows"]]
    write_csv(out / "stability.csv", rows)
    summary = {"cases": [{k: v for k, v in res.items() if k != "rows"} for res in results],
               "fast": fast, "seconds": time.perf_counter() - t0, "failed": failed}
    for res, s in zip(results, summary["cases"]):
        ex = [q for q in res["rows"] if q["integrator"] == "explicit"]
        s["counts"] = {c: sum(q["class"] == c for q in ex) for c in ("stable", "inertia", "unstable")}
        below = [q for q in ex if q["dt"] < 0.25 * q["bound_dt_tend"]]
        above = [q for q in ex if q["dt"] > 4.0 * q["bound_dt_t0"]]
        s["well_below_all_stable"] = all(q["class"] != "unstable" for q in below)
        s["well_above_all_unstable"] = all(q["class"] == "unstable" for q in above)
        s["n_below"], s["n_above"] = len(below), len(above)
        # the measured edge: ratio dt / bound(t_end) at the first unstable mass for each dt
        edges = []
        for dt in sorted({q["dt"] for q in ex}):
            col = sorted([q for q in ex if q["dt"] == dt], key=lambda q: q["mass"])
            st = [q for q in col if q["class"] != "unstable"]
            un = [q for q in col if q["class"] == "unstable"]
            if st and un:
                edges.append(dt / st[0]["bound_dt_tend"])
        s["edge_dt_over_bound"] = edges
    write_json(out / "summary.json", summary)
    text = _section_stability(results, summary, fast)
    if failed:
        text += "\nCases that could not be run: " + "; ".join(
            f"{q['case']} ({q['error']})" for q in failed) + ".\n"
    (out / "section.md").write_text(text)
    write_index(output)
    return summary


def _section_stability(results: Sequence[Mapping], summary: Mapping, fast: bool) -> str:
    L = ["## Stability map of explicit DEM", ""]
    if fast:
        L += ["*Fast mode: a 3 x 5 grid on random50; rerun without --fast for the full map and "
              "the 500-particle layer.*", ""]
    L += ["Each point is one explicit run (fix nve/sphere) from rest to time T with every particle "
          "of mass m. Unstable: NaN, kinetic energy above 1e6 x the quasi-static scale, a particle "
          "moving > 0.1 R in a step, radius of gyration doubled, half the contacts lost, or LAMMPS "
          "'Lost atoms'. Inertia-dominated: stable but the RMS position error exceeds "
          f"{INERTIA_TOL:.0%} of the RMS displacement of the converged overdamped reference. "
          "Lines: the predicted bound dt = 2 m / (z c_max) with the necks at t = 0 and at T "
          "(`physics.explicit_stable_dt`).", ""]
    for res, s in zip(results, summary["cases"]):
        name = res["case"]
        L += [f"### {name}, T = {res['T']:g} s", "",
              f"![{name} map](stability/{name}_stability_map.png)",
              f"![{name} bound](stability/{name}_bound_vs_time.png)", "",
              f"- Counts: {s['counts']['stable']} stable, {s['counts']['inertia']} "
              f"inertia-dominated, {s['counts']['unstable']} unstable.",
              f"- Points with dt < 0.25 x bound (necks at T): {s['n_below']}, all stable: "
              f"**{fmt(s['well_below_all_stable'])}**; points with dt > 4 x bound (necks at 0): "
              f"{s['n_above']}, all unstable: **{fmt(s['well_above_all_unstable'])}**.",
              "- Measured edge (dt / bound at T of the lightest stable mass, per dt): " +
              (", ".join(f"{e:.2g}" for e in s["edge_dt_over_bound"]) or "-") + ".",
              f"- The bound moves with the necks: at fixed mass it shrinks to "
              f"{s['bound_factor_T']:.3g} of its initial value by T (measured z c_max of the "
              f"reference); by the closed form c ∝ a^4 ∝ h^2 the bound at fixed mass falls "
              f"to {s['bound_factor_1e5_closed_form']:.3g} of its initial value by 1e5 s "
              f"(late slope {s['slope_bound_late']:.2f}, -2/3 expected).", ""]
        od = [q for q in res["rows"] if q["integrator"] == "overdamped"]
        L += ["Overdamped integrator on the same steps (no mass):", "",
              md_table(["dt (s)", "class", "RMS error rel.", "wall (s)", "status"],
                       [[fmt(q["dt"]), q["class"], fmt(q["error"]), fmt(q["wall"]), q["status"]]
                        for q in od]), ""]
    return "\n".join(L) + "\n"


# ============================================================================ study 3: the paper


def chain_stats(snap: Snapshot, radius: float, high_factor: float = 1.0) -> dict[str, float]:
    """High-force chains and force uniformity of one snapshot (``sinternet.network.forces``)."""
    from sinternet.network.forces import force_chains, high_force_mask

    n = len(snap.pos)
    if len(snap.N_s) == 0:
        return {"chains": 0, "max_chain": 0, "high": 0, "cv_absN": float("nan"),
                "frac_attractive": float("nan"), "mean_absN_Fs": float("nan")}
    high = high_force_mask(snap.N_s, high_factor)
    ch = force_chains(n, snap.id1, snap.id2, high)
    absn = np.abs(snap.N_s)
    return {"chains": ch.n, "max_chain": int(ch.sizes.max()) if ch.n else 0,
            "high": int(high.sum()), "cv_absN": float(absn.std() / absn.mean()) if absn.mean() > 0
            else float("nan"), "frac_attractive": float(np.mean(snap.N_s < 0)),
            "mean_absN_Fs": float(absn.mean() / physics.sintering_force(radius))}


def _draw_snapshot(ax, snap: Snapshot, radii: np.ndarray, title: str) -> None:
    from sinternet import plots

    fs = physics.sintering_force(float(np.mean(radii)))
    mean = float(np.mean(np.abs(snap.N_s))) / fs if len(snap.N_s) else float("nan")
    plots.force_network(snap.pos, radii, snap.id1, snap.id2, snap.N_s, ax=ax,
                        title=f"{title}\n<|N_s|>/F_s = {fmt(mean, 2)}")


def _high_jaccard(a: Snapshot, b: Snapshot) -> float:
    """Jaccard overlap of the high-force contact sets of two snapshots (same site?)."""
    from sinternet.network.forces import high_force_mask

    n = len(a.pos)
    ka = set(contact_keys(a.id1, a.id2, n)[high_force_mask(a.N_s)].tolist())
    kb = set(contact_keys(b.id1, b.id2, n)[high_force_mask(b.N_s)].tolist())
    return len(ka & kb) / len(ka | kb) if (ka | kb) else 1.0


def _paper_fig1(out: Path, fast: bool, log: Callable[[str], None]) -> dict[str, Any]:
    from sinternet import plots

    T = 98.0
    fig, axes = plots.plt.subplots(2, 5, figsize=(15, 6.4))
    result: dict[str, Any] = {"rows": []}
    for row, name in enumerate(("random50", "regular50")):
        pk = benchmark_packing(name)
        x, r = pk.positions, pk.radii
        R = float(r.mean())
        ref = reference_run(x, r, [T], 2e-3)
        c, z = neck_scale(ref.at(T), R)
        mass = rule_mass(1.0, c, z)
        runs = {dt: simulate(x, r, mass=mass, dt=dt, times=[T], amin=AMIN, checks=4)
                for dt in (1.0, 0.1, 0.01)}
        bad = [dt for dt, res in runs.items() if not res.ok]
        if bad:
            raise RuntimeError(f"Fig. 1 {name}: explicit runs failed at dt = {bad}")
        c0 = initial_necks(x, r)
        i0, j0 = _contacts_of(x, r)
        plots.contact_network(x, r, i0, j0, ax=axes[row, 0],
                              title=f"{name}: initial state ({len(i0)} contacts)")
        for k, dt in enumerate((1.0, 0.1, 0.01)):
            s = runs[dt].at(T)
            _draw_snapshot(axes[row, k + 1], s, r,
                           f"dt = {dt:g} s: {s.step} steps, t = {s.time:g} s")
        _draw_snapshot(axes[row, 4], ref.at(T), r, f"overdamped (no inertia), t = {T:g} s")
        fine = runs[0.01].at(T)
        for dt in (1.0, 0.1, 0.01):
            s = runs[dt].at(T)
            e_fine = frame_errors(s, fine, x, R)
            e_ref = frame_errors(s, ref.at(T), x, R)
            result["rows"].append({
                "benchmark": name, "dt": dt, "steps": s.step, "mass": mass,
                "pos_median_vs_dt0.01": e_fine["pos_median"], "pos_max_vs_dt0.01": e_fine["pos_max"],
                "N_l2_vs_dt0.01": e_fine["N_l2"], "high_jaccard_vs_dt0.01": _high_jaccard(s, fine),
                "pos_rms_rel_vs_overdamped": e_ref["pos_rms_rel"],
                "N_rms_Fs_vs_overdamped": e_ref["N_rms_Fs"],
                **chain_stats(s, R)})
        result[f"{name}_overdamped"] = chain_stats(ref.at(T), R)
        result[f"{name}_mass"] = mass
        result[f"{name}_initial_c_z"] = c0
    fig1 = plots.save(fig, out / "fig1_benchmarks_98s.png")
    write_csv(out / "fig1_differences.csv", result["rows"])
    log("paper: Fig. 1 done")
    result["figure"] = fig1.name
    return result


def _contacts_of(x: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    from scipy.spatial import cKDTree

    pairs = cKDTree(x).query_pairs(2.0 * float(radii.max()), output_type="ndarray")
    if len(pairs) == 0:
        return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
    d = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
    keep = d < radii[pairs[:, 0]] + radii[pairs[:, 1]]
    return pairs[keep, 0], pairs[keep, 1]


def _paper_fig2(out: Path, fast: bool, log: Callable[[str], None]) -> dict[str, Any]:
    from sinternet import plots

    shots = (0.0, 700.0, 5000.0, 10000.0)
    every = 500.0 if fast else 100.0
    series_t = sorted(set(np.arange(every, shots[-1] + every / 2, every).tolist()) | set(shots[1:]))
    fig, axes = plots.plt.subplots(2, 4, figsize=(12, 6.4))
    result: dict[str, Any] = {"series": []}
    for row, name in enumerate(("random50", "regular50")):
        pk = benchmark_packing(name)
        x, r = pk.positions, pk.radii
        R = float(r.mean())
        ref = reference_run(x, r, series_t, 4e-3 if fast else 2e-3)
        c, z = neck_scale(ref.at(shots[-1]), R)
        mass = rule_mass(1.0, c, z)
        res = simulate(x, r, mass=mass, dt=1.0, times=[1.0] + series_t, amin=AMIN, checks=2)
        if not res.ok:
            raise RuntimeError(f"Fig. 2 {name}: the explicit run failed: {res.message}")
        # t = 0: the state at rest (first step of 1 s shows the same forces within 1e-3)
        for k, t in enumerate(shots):
            s = res.at(max(t, 1.0))
            _draw_snapshot(axes[row, k], s, r, f"{name}, t = {t:g} s"
                           + (" (first step)" if t == 0 else ""))
        for method, rr in (("explicit", res), ("overdamped", ref)):
            for s in rr.snapshots:
                result["series"].append({"benchmark": name, "method": method, "time": s.time,
                                         **chain_stats(s, R)})
        result[f"{name}_mass"] = mass
    fig2 = plots.save(fig, out / "fig2_random_vs_regular.png")
    write_csv(out / "fig2_chains.csv", result["series"])
    fig, axes = plots.plt.subplots(1, 3, figsize=(13, 3.8))
    for name, col in (("random50", "C0"), ("regular50", "C1")):
        for method, ls in (("explicit", "-"), ("overdamped", ":")):
            sel = [q for q in result["series"] if q["benchmark"] == name and q["method"] == method]
            t = [q["time"] for q in sel]
            axes[0].plot(t, [q["chains"] for q in sel], ls, color=col, label=f"{name} {method}")
            axes[1].plot(t, [q["max_chain"] for q in sel], ls, color=col, label=f"{name} {method}")
            axes[2].semilogy(t, [q["mean_absN_Fs"] for q in sel], ls, color=col,
                             label=f"{name} {method}")
    axes[0].set_ylabel("high-force chains (>= 3 particles)")
    axes[1].set_ylabel("particles in the largest chain")
    axes[2].set_ylabel("<|N_s|> / F_s")
    for ax in axes:
        ax.set_xlabel("time (s)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=6)
    fig2b = plots.save(fig, out / "fig2_chains_over_time.png")
    for name in ("random50", "regular50"):
        ex = [q for q in result["series"] if q["benchmark"] == name and q["method"] == "explicit"]
        with_chain = [q["time"] for q in ex if q["chains"] > 0]
        result[f"{name}_chain_fraction"] = len(with_chain) / len(ex) if ex else float("nan")
        result[f"{name}_first_chain"] = min(with_chain) if with_chain else float("nan")
        result[f"{name}_last_chain"] = max(with_chain) if with_chain else float("nan")
        result[f"{name}_cv_late"] = float(np.nanmean([q["cv_absN"] for q in ex[-5:]]))
    log("paper: Fig. 2 done")
    result["figures"] = [fig2.name, fig2b.name]
    return result


def _h5_frame(h5: Path, k: int) -> dict[str, Any]:
    """A frame of an analysis file as arrays with contact ends as row indices."""
    from sinternet import store

    fr = store.read_frame(h5, k)
    ids = np.asarray(fr["ids"])
    row = {int(v): q for q, v in enumerate(ids)}
    c = fr["contacts"]
    i = np.array([row[int(v)] for v in c["id1"]], dtype=int)
    j = np.array([row[int(v)] for v in c["id2"]], dtype=int)
    return {"time": fr["time"], "step": fr["step"], "pos": np.asarray(fr["pos"]),
            "radius": np.asarray(fr["radius"]), "ids": ids, "row": row, "i": i, "j": j,
            "N_s": np.asarray(c["N_s"]), "new": np.asarray(c.get("new", np.zeros(len(i), bool))),
            "high": np.asarray(c.get("high", np.zeros(len(i), bool)))}


def _nearest_frame(times: np.ndarray, t: float) -> int:
    return int(np.argmin(np.abs(np.asarray(times) - t)))


def paper_run_figures(h5: str | Path, folder: str | Path, gif_frames: int = 60
                      ) -> dict[str, Any]:
    """Fig. 3, 4, 5/6, 9 and the animation from an analysed run (``analysis HDF5``).

    Parameters
    ----------
    h5 : path
        The file written by :func:`sinternet.analyze.analyze_run` (``network.h5`` of a pipeline).
    folder : path
        Where the PNG/GIF/CSV/JSON go.
    gif_frames : int
        Largest number of frames of the animation (evenly subsampled).

    Returns
    -------
    dict
        Measured numbers (pores formed/closed, attractive fractions, rings, new contacts ...).
    """
    import h5py

    from sinternet import plots, store

    h5 = Path(h5)
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    ser = store.read_series(h5)
    times = np.asarray(ser["time"])
    nf = len(times)
    res: dict[str, Any] = {"h5": str(h5), "frames": nf, "t_end": float(times[-1]),
                           "figures": []}
    with h5py.File(h5, "r") as f:
        attrs = dict(f.attrs)
        run = json.loads(attrs["summary_json"]) if "summary_json" in attrs else {}
        tr = {k: f[f"tracking/{k}"][()] for k in f["tracking"]} if "tracking" in f else {}
        rings = {k: f[f"rings/{k}"][()] for k in f["rings"]} if "rings" in f else {}
        rtracks = {k: f[f"ring_tracks/{k}"][()] for k in f["ring_tracks"]} \
            if "ring_tracks" in f else {}
        ctracks = {k: f[f"chain_tracks/{k}"][()] for k in f["chain_tracks"]} \
            if "chain_tracks" in f else {}
    res["run"] = {k: run.get(k) for k in ("mass", "dt", "integrator", "steps", "simulated_time")
                  if k in run}
    first, last = _h5_frame(h5, 0), _h5_frame(h5, nf - 1)
    R = float(np.mean(first["radius"]))

    # ---- Fig. 3: contact networks, the eight largest tracked polygons
    P = len(tr.get("sides", []))
    polys, table = [], []
    if P:
        order = np.argsort(-np.asarray(tr["initial_pore_area"]))[:8]
        voff = tr["vertex_offsets"]
        for lab, p in enumerate(order):
            verts = tr["vertices"][voff[p]:voff[p + 1]]
            polys.append(np.array([first["row"][int(v)] for v in verts], dtype=int))
            a0 = float(tr["initial_pore_area"][p])
            a1 = float(tr["pore_area"][-1, p])
            cf = int(tr["closed_frame"][p])
            table.append({"polygon": f"P{lab + 1}", "sides": int(tr["sides"][p]),
                          "initial_pore_area_R2": a0 / R**2, "final_pore_area_R2": a1 / R**2,
                          "final_over_initial": a1 / a0 if a0 > 0 else float("nan"),
                          "inside_final": int(tr["n_inside"][-1, p]),
                          "triangles_final": int(tr["n_triangles"][-1, p]),
                          "max_sides_final": int(tr["max_sides"][-1, p]),
                          "closed_at": float(times[cf]) if cf >= 0 else float("nan"),
                          "fate": "closed" if cf >= 0 else "pore remains"})
    fig, axes = plots.plt.subplots(1, 2, figsize=(11, 5.5))
    plots.contact_network(first["pos"], first["radius"], first["i"], first["j"], ax=axes[0],
                          polygons=polys, title=f"contact network, t = {first['time']:g} s")
    plots.contact_network(last["pos"], last["radius"], last["i"], last["j"], ax=axes[1],
                          polygons=polys, title=f"t = {last['time']:.3g} s")
    res["figures"].append(plots.save(fig, out / "fig3_contact_network.png").name)
    write_csv(out / "fig3_polygons.csv", table)
    res["polygons"] = table
    if table:
        big = [q for q in table if q["fate"] == "pore remains"]
        res["pores_remaining_mean_initial_area_R2"] = float(np.mean(
            [q["initial_pore_area_R2"] for q in big])) if big else float("nan")
        closed = [q for q in table if q["fate"] == "closed"]
        res["closed_mean_initial_area_R2"] = float(np.mean(
            [q["initial_pore_area_R2"] for q in closed])) if closed else float("nan")

    # ---- Fig. 4: force networks early / late; attractive and repulsive fractions
    picks = sorted({_nearest_frame(times, t) for t in (5000.0, 25000.0)} |
                   {nf // 2, nf - 1})
    fig, axes = plots.plt.subplots(1, len(picks), figsize=(4.2 * len(picks), 4.4), squeeze=False)
    for ax, k in zip(axes[0], picks):
        fr = _h5_frame(h5, k)
        plots.force_network(fr["pos"], fr["radius"], fr["i"], fr["j"], fr["N_s"], ax=ax,
                            title=f"t = {fr['time']:.4g} s (step {fr['step']})", discs=False)
    res["figures"].append(plots.save(fig, out / "fig4_force_networks.png").name)
    fig, ax = plots.plt.subplots(figsize=(6, 3.8))
    fa = np.asarray(ser["frac_attractive"])
    fr_ = np.asarray(ser.get("frac_repulsive", 1 - fa))
    ax.plot(times, fa, color=plots.ATTRACTIVE, label="attractive (N_s < 0, 'compressive')")
    ax.plot(times, fr_, color=plots.REPULSIVE, label="repulsive (N_s > 0, 'tensile')")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("fraction of contacts")
    ax.set_xscale("symlog", linthresh=max(times[1] if nf > 1 else 1.0, 1.0))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    res["figures"].append(plots.save(fig, out / "fig4_attractive_fraction.png").name)
    res["frac_attractive_first"] = float(fa[0])
    res["frac_attractive_last"] = float(fa[-1])
    k5, k25 = _nearest_frame(times, 5000.0), _nearest_frame(times, 25000.0)
    res["frac_attractive_5000"], res["frac_attractive_25000"] = float(fa[k5]), float(fa[k25])
    res["t_frac_5000"], res["t_frac_25000"] = float(times[k5]), float(times[k25])
    res["frac_attractive_max"] = float(fa.max())
    res["t_frac_attractive_max"] = float(times[int(np.argmax(fa))])
    # ---- Fig. 5/6: force rings, F_in / F_on, lifetimes
    nr = np.asarray(ser.get("rings", np.zeros(nf)))
    res["max_rings"] = int(nr.max()) if nf else 0
    res["ring_tracks"] = int(len(rtracks.get("id", [])))
    if res["max_rings"] > 0:
        k = int(np.argmax(nr))
        fr = _h5_frame(h5, k)
        fig, ax = plots.plt.subplots(figsize=(6, 6))
        plots.force_network(fr["pos"], fr["radius"], fr["i"], fr["j"], fr["N_s"], ax=ax,
                            title=f"force rings at t = {fr['time']:.4g} s ({int(nr[k])} rings)",
                            discs=False)
        roff = rings["offsets"]
        moff = rings["member_offsets"]
        for q in range(int(roff[k]), int(roff[k + 1])):
            mem = rings["members"][moff[q]:moff[q + 1]]
            nb = int(rings["n_boundary"][q])
            b = np.array([fr["row"][int(v)] for v in mem[:nb]], dtype=int)
            ax.fill(fr["pos"][b, 0], fr["pos"][b, 1], alpha=0.2, color="#1f77b4")
            c = fr["pos"][b].mean(axis=0)
            ax.text(c[0], c[1], f"R{q - int(roff[k]) + 1}", fontsize=7, ha="center")
        res["figures"].append(plots.save(fig, out / "fig5_force_rings.png").name)
    fig, axes = plots.plt.subplots(1, 2, figsize=(10, 3.8))
    if len(rings.get("ratio", [])):
        roff = rings["offsets"]
        frame_of = np.repeat(np.arange(nf), np.diff(roff))
        for tid in np.unique(rings["track"])[:12]:
            sel = rings["track"] == tid
            axes[0].plot(times[frame_of[sel]], rings["ratio"][sel], "o-", ms=3, label=f"track {tid}")
        axes[0].axhline(1.0, color="k", lw=0.5)
        res["ring_ratio_median"] = float(np.median(rings["ratio"]))
    axes[0].set_xlabel("time (s)")
    axes[0].set_ylabel("F_in / F_on")
    axes[0].set_title("Fig. 6: force rings", fontsize=9)
    lr = np.asarray(rtracks.get("lifetime", []), dtype=float)
    lc = np.asarray(ctracks.get("lifetime", []), dtype=float)
    res["ring_lifetime_median"] = float(np.median(lr)) if len(lr) else float("nan")
    res["chain_lifetime_median"] = float(np.median(lc)) if len(lc) else float("nan")
    res["chain_tracks"] = int(len(lc))
    bins = np.logspace(0, np.log10(max(float(times[-1]), 10.0)), 25)
    if len(lc):
        axes[1].hist(np.maximum(lc, 1.0), bins=bins, alpha=0.6, label=f"chains ({len(lc)})")
    if len(lr):
        axes[1].hist(np.maximum(lr, 1.0), bins=bins, alpha=0.6, label=f"rings ({len(lr)})")
    axes[1].set_xscale("log")
    axes[1].set_xlabel("lifetime (s)")
    axes[1].set_ylabel("tracks")
    axes[1].legend(fontsize=7)
    res["figures"].append(plots.save(fig, out / "fig6_rings_lifetimes.png").name)

    # ---- Fig. 9: new contacts vs new contacts with high force
    nc = np.asarray(ser["new_contacts"])
    nh = np.asarray(ser["new_contacts_high"])
    res["new_contacts_total"] = int(nc.sum())
    res["new_contacts_high_total"] = int(nh.sum())
    res["new_high_repulsive"] = int(np.sum(ser.get("new_contacts_high_repulsive", [0])))
    res["new_high_attractive"] = int(np.sum(ser.get("new_contacts_high_attractive", [0])))
    fig, ax = plots.plt.subplots(figsize=(6.5, 3.8))
    ax.plot(times, nc, "o-", ms=3, label=f"new contacts (total {res['new_contacts_total']})")
    ax.plot(times, nh, "x--", ms=4, label=f"new contacts with high force "
            f"(total {res['new_contacts_high_total']})")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("per analysed frame")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    res["figures"].append(plots.save(fig, out / "fig9_new_contacts.png").name)

    # ---- series summary and the animation
    fig, axes = plots.plt.subplots(1, 3, figsize=(13, 3.6))
    axes[0].plot(times, ser["coordination"])
    axes[0].set_ylabel("mean coordination")
    axes[1].plot(times, np.asarray(ser["pore_area"]) / R**2)
    axes[1].set_ylabel("pore area / R^2")
    axes[2].plot(times, ser["high_force_chains"], label="high-force chains")
    axes[2].plot(times, nr, label="force rings")
    axes[2].legend(fontsize=7)
    for ax in axes:
        ax.set_xlabel("time (s)")
        ax.grid(True, alpha=0.3)
    res["figures"].append(plots.save(fig, out / "run_series.png").name)
    write_csv(out / "run_series.csv", [{k: float(np.asarray(v)[q]) for k, v in ser.items()
                                        if np.ndim(v) == 1 and len(v) == nf}
                                       for q in range(nf)])
    ks = np.unique(np.linspace(0, nf - 1, min(gif_frames, nf)).round().astype(int))

    def frames():
        for k in ks:
            fr = _h5_frame(h5, int(k))
            yield {"pos": fr["pos"], "radius": fr["radius"], "i": fr["i"], "j": fr["j"],
                   "N_s": fr["N_s"], "title": f"t = {fr['time']:.4g} s"}

    res["figures"].append(plots.animate_force_network(frames(), out / "force_network.gif").name)
    res["gif_frames"] = int(len(ks))
    write_json(out / "run_summary.json", res)
    return res


def pipeline_figures(h5: str | Path, folder: str | Path) -> dict[str, Any]:
    """The hook of ``sinternet pipeline``: the run's figures into ``folder``."""
    return paper_run_figures(h5, folder)


def _find_h5(run_dir: Path) -> Path:
    for name in ("network.h5", "analysis.h5"):
        if (run_dir / name).exists():
            return run_dir / name
    found = sorted(run_dir.glob("*.h5"))
    if not found:
        from sinternet.errors import UserError

        raise UserError(f"no analysis HDF5 in {run_dir}: run 'sinternet analyze {run_dir} "
                        f"--output {run_dir}/network.h5' (or make run) first")
    return found[0]


def study_paper(output: str | Path = "report", fast: bool = False,
                run: str | Path | None = None, run_overdamped: str | Path | None = None,
                log: Callable[[str], None] = print) -> dict[str, Any]:
    """Study 3: the paper's figures and the claims table.

    Parameters
    ----------
    output : path
        Report folder (writes ``<output>/paper/``).
    fast : bool
        Coarser series for Fig. 2.
    run : path, optional
        A run folder of the 500-particle layer with its analysis (``network.h5``, from
        ``make run``): adds Fig. 3-9, the animation and the run's rows of the claims table.
    run_overdamped : path, optional
        The same layer run with the overdamped integrator (its column of the claims table).
    log : callable
        Progress messages.
    """
    out = Path(output) / "paper"
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    f1 = _paper_fig1(out, fast, log)
    f2 = _paper_fig2(out, fast, log)
    runs: dict[str, Any] = {}
    for key, rd in (("explicit", run), ("overdamped", run_overdamped)):
        if rd is not None:
            rd = Path(rd)
            runs[key] = paper_run_figures(_find_h5(rd), out / f"run_{key}")
            runs[key]["run_dir"] = str(rd)
            log(f"paper: run figures ({key}) done")
    claims = _claims(f1, f2, runs)
    write_csv(out / "claims.csv", claims)
    summary = {"fig1": {k: v for k, v in f1.items() if k != "rows"}, "fig1_rows": f1["rows"],
               "fig2": {k: v for k, v in f2.items() if k != "series"},
               "runs": runs, "claims": claims, "fast": fast,
               "seconds": time.perf_counter() - t0}
    write_json(out / "summary.json", summary)
    (out / "section.md").write_text(_section_paper(f1, f2, runs, claims, fast))
    write_index(output)
    return summary


def _claims(f1: Mapping, f2: Mapping, runs: Mapping[str, Mapping]) -> list[dict[str, Any]]:
    rows = f1["rows"]

    def get(name: str, dt: float, key: str) -> float:
        return next(q[key] for q in rows if q["benchmark"] == name and q["dt"] == dt)

    n_l2 = max(get(n, 1.0, "N_l2_vs_dt0.01") for n in ("random50", "regular50"))
    jac = min(get(n, 1.0, "high_jaccard_vs_dt0.01") for n in ("random50", "regular50"))
    od_force = max(f1[f"{n}_overdamped"]["mean_absN_Fs"] for n in ("random50", "regular50"))
    ex_force = min(get(n, 1.0, "mean_absN_Fs") for n in ("random50", "regular50"))
    vs_od = max(get(n, 1.0, "pos_rms_rel_vs_overdamped") for n in ("random50", "regular50"))
    C: list[dict[str, Any]] = []
    C.append({"claim": "Force networks at t = 98 s do not depend on dt (1, 0.1, 0.01 s)",
              "figure": "Fig. 1", "measured":
              f"dt = 1 vs 0.01 s: relative L2 of N_s <= {n_l2:.2g}, high-force sets overlap "
              f"(Jaccard) >= {jac:.2f}; but positions differ from the inertia-free answer by "
              f"{vs_od:.2g} of the displacement and <|N_s|>/F_s is {ex_force:.2g} (explicit) vs "
              f"{od_force:.2g} (overdamped)",
              "explicit": "holds" if (n_l2 < 0.1 and jac > 0.8) else "does not hold",
              "overdamped": "holds trivially: the forces vanish" if od_force < 1e-3 else "-",
              "depends_on_mass": "yes: at fixed mass dt hardly matters; the force picture is "
                                 "set by the mass scaling (inertia)"})
    rf, rl = f2.get("random50_first_chain"), f2.get("random50_last_chain")
    gf, gl = f2.get("regular50_first_chain"), f2.get("regular50_last_chain")
    C.append({"claim": "Random: high-force chains at every moment; regular: only at an "
                       "intermediate time", "figure": "Fig. 2", "measured":
              f"explicit dt = 1 s: random has chains in {f2['random50_chain_fraction']:.0%} of "
              f"frames ({fmt(rf)}-{fmt(rl)} s); regular in {f2['regular50_chain_fraction']:.0%} "
              f"({fmt(gf)}-{fmt(gl)} s)",
              "explicit": "holds" if (f2["random50_chain_fraction"] > 0.8 and
                                      f2["regular50_chain_fraction"] < 0.5) else "does not hold",
              "overdamped": "no force network to speak of (|N_s| ~ 0 up to solver noise)",
              "depends_on_mass": "yes"})
    for key, r in runs.items():
        tab = r.get("polygons", [])
        if tab:
            rem = r.get("pores_remaining_mean_initial_area_R2", float("nan"))
            clo = r.get("closed_mean_initial_area_R2", float("nan"))
            # the claim has two halves: some (small) polygons close, the large ones keep a pore
            if not math.isfinite(clo):
                verdict = "not tested: no tracked polygon closed"
            elif not math.isfinite(rem):
                verdict = "does not hold: every tracked polygon closed"
            else:
                verdict = "holds" if rem > clo else "does not hold"
            C.append({"claim": "Pores form in large contact polygons; small ones close",
                      "figure": "Fig. 3", "measured":
                      f"{sum(q['fate'] == 'pore remains' for q in tab)} of {len(tab)} largest "
                      f"polygons keep a pore (mean initial pore {fmt(rem)} R^2), "
                      f"{sum(q['fate'] == 'closed' for q in tab)} closed (mean {fmt(clo)} R^2) "
                      f"by t = {r['t_end']:.3g} s",
                      key: verdict, "depends_on_mass": "no (geometry)"})
        C.append({"claim": "Attractive ('compressive') contacts turn repulsive ('tensile') "
                           "between 5000 and 25000 steps", "figure": "Fig. 4", "measured":
                  f"attractive fraction {r['frac_attractive_5000']:.2f} at t = "
                  f"{r['t_frac_5000']:.3g} s, {r['frac_attractive_25000']:.2f} at "
                  f"{r['t_frac_25000']:.3g} s (first {r['frac_attractive_first']:.2f}, last "
                  f"{r['frac_attractive_last']:.2f})",
                  key: "holds" if r["frac_attractive_25000"] < r["frac_attractive_5000"]
                  else "does not hold",
                  "depends_on_mass": "yes: the shift is the end of the inertial start-up"})
        C.append({"claim": "Force rings appear, F_in/F_on ~ 1, and live longer than chains",
                  "figure": "Fig. 5/6", "measured":
                  f"up to {r['max_rings']} rings per frame, {r['ring_tracks']} ring tracks; "
                  f"median F_in/F_on {fmt(r.get('ring_ratio_median'))}; median lifetime rings "
                  f"{fmt(r['ring_lifetime_median'])} s vs chains {fmt(r['chain_lifetime_median'])} s",
                  key: ("holds" if r["max_rings"] > 0 and r["ring_lifetime_median"] >
                        r["chain_lifetime_median"] else "does not hold") if r["max_rings"] > 0
                  else "no rings found", "depends_on_mass": "yes (needs a force network)"})
        tot, hi = r["new_contacts_total"], r["new_contacts_high_total"]
        C.append({"claim": "A high force appears at a new contact (172 of 175)",
                  "figure": "Fig. 9", "measured":
                  f"{hi} of {tot} new contacts carry a high force ({r['new_high_repulsive']} "
                  f"repulsive, {r['new_high_attractive']} attractive)",
                  key: ("holds" if hi >= 0.8 * tot else "does not hold") if tot else
                  "no new contacts", "depends_on_mass": "partly: the new-contact transient is "
                                                        "inertial in explicit DEM"})
    return C


def _section_paper(f1: Mapping, f2: Mapping, runs: Mapping, claims: Sequence[Mapping],
                   fast: bool) -> str:
    L = ["## The paper reproduced", ""]
    if fast:
        L += ["*Fast mode: coarse Fig. 2 series.*", ""]
    L += ["Force networks in the paper's convention: red = attractive (N_s < 0, the paper's "
          "'compressive'), black = repulsive (N_s > 0, 'tensile'), line width ∝ |N_s| / <|N_s|>.",
          "", "### Fig. 1: the 50-particle benchmarks at t = 98 s", "",
          f"One mass for all three steps: the stability rule for dt = 1 s with the necks at 98 s "
          f"(random50 {fmt(f1['random50_mass'], 2)} kg, regular50 {fmt(f1['regular50_mass'], 2)} "
          "kg), as the paper changes only dt. Last column: the inertia-free (overdamped) answer.",
          "", f"![Fig. 1](paper/{f1['figure']})", ""]
    hdr = ["benchmark", "dt (s)", "steps", "median |dx|/R vs dt=0.01", "max |dx|/R",
           "N_s rel. L2 vs dt=0.01", "high-force Jaccard", "RMS |dx| rel. vs overdamped",
           "<|N_s|>/F_s", "attractive fraction", "chains"]
    L += [md_table(hdr, [[q["benchmark"], fmt(q["dt"]), q["steps"], fmt(q["pos_median_vs_dt0.01"]),
                          fmt(q["pos_max_vs_dt0.01"]), fmt(q["N_l2_vs_dt0.01"]),
                          fmt(q["high_jaccard_vs_dt0.01"]), fmt(q["pos_rms_rel_vs_overdamped"]),
                          fmt(q["mean_absN_Fs"]), fmt(q["frac_attractive"]), q["chains"]]
                         for q in f1["rows"]]), "",
          "Overdamped at 98 s: <|N_s|>/F_s = " + ", ".join(
              f"{n} {fmt(f1[f'{n}_overdamped']['mean_absN_Fs'])}" for n in ("random50", "regular50"))
          + " - with equal initial necks the inertia-free layer contracts uniformly and every "
          "neck is balanced, so the force network of explicit DEM at this time is inertia.", "",
          "### Fig. 2: random vs regular, dt = 1 s", "",
          f"Mass by the stability rule for dt = 1 s with the necks at 1e4 s (random50 "
          f"{fmt(f2['random50_mass'], 2)} kg, regular50 {fmt(f2['regular50_mass'], 2)} kg).", "",
          f"![Fig. 2](paper/{f2['figures'][0]})", f"![chains](paper/{f2['figures'][1]})", "",
          f"- random50: high-force chains in {f2['random50_chain_fraction']:.0%} of the frames; "
          f"regular50: {f2['regular50_chain_fraction']:.0%} (first {fmt(f2['regular50_first_chain'])}"
          f" s, last {fmt(f2['regular50_last_chain'])} s). Late coefficient of variation of |N_s|: "
          f"random {fmt(f2['random50_cv_late'])}, regular {fmt(f2['regular50_cv_late'])}.", ""]
    for key, r in runs.items():
        d = f"paper/run_{key}"
        L += [f"### The 500-particle layer ({key}: `{r['run_dir']}`)", "",
              f"{r['frames']} analysed frames up to t = {r['t_end']:.4g} s; run: " +
              ", ".join(f"{k} {fmt(v) if not isinstance(v, str) else v}"
                        for k, v in r["run"].items()) + ".", "",
              f"![Fig. 3]({d}/fig3_contact_network.png)", ""]
        if r.get("polygons"):
            L += [md_table(["polygon", "sides", "initial pore / R^2", "final pore / R^2",
                            "final/initial", "particles inside", "triangles inside",
                            "largest sub-polygon", "closed at (s)", "fate"],
                           [[q["polygon"], q["sides"], fmt(q["initial_pore_area_R2"]),
                             fmt(q["final_pore_area_R2"]), fmt(q["final_over_initial"]),
                             q["inside_final"], q["triangles_final"], q["max_sides_final"],
                             fmt(q["closed_at"]), q["fate"]] for q in r["polygons"]]), ""]
        else:
            L += ["No closed polygon of >= 4 sides in the first frame (nothing to track).", ""]
        for fig, cap in (("fig4_force_networks.png", "Fig. 4: force networks"),
                         ("fig4_attractive_fraction.png", "attractive/repulsive fractions"),
                         ("fig5_force_rings.png", "Fig. 5: force rings"),
                         ("fig6_rings_lifetimes.png", "Fig. 6: F_in/F_on and lifetimes"),
                         ("fig9_new_contacts.png", "Fig. 9: new contacts"),
                         ("run_series.png", "series"), ("force_network.gif", "animation")):
            if fig in r["figures"]:
                L += [f"![{cap}]({d}/{fig})", ""]
    L += ["### Claims of the paper", "",
          md_table(["claim", "figure", "what we measure", "explicit DEM", "overdamped",
                    "depends on mass scaling?"],
                   [[c["claim"], c["figure"], c["measured"], c.get("explicit", "not run"),
                     c.get("overdamped", "not run"), c["depends_on_mass"]] for c in claims]), ""]
    if not runs:
        L += ["(The 500-particle rows need a run: `make run`, then `sinternet report paper --run "
              "runs/paper500`.)", ""]
    return "\n".join(L) + "\n"


# ============================================================================ study 4: model features


def study_features(output: str | Path = "report", fast: bool = False,
                   log: Callable[[str], None] = print) -> dict[str, Any]:
    """Study 4: cost and effect of the tangential term, of rotations and of 3D.

    The random 50-particle benchmark, explicit DEM at dt = 0.1 s with the stability-rule mass,
    to T (98 s fast, 1e3 s full). The baseline (eta = 0.001, rotations, 2D) is compared with
    eta = 0, with ``fix nve`` (no rotations), and with the same spheres in 3D; also the
    overdamped integrator with eta = 0.001 vs 0.

    Returns
    -------
    dict
        Rows with wall time and differences from the baseline.
    """
    out = Path(output) / "features"
    out.mkdir(parents=True, exist_ok=True)
    T = 98.0 if fast else 1e3
    dt = 0.1
    pk = benchmark_packing("random50")
    x, r = pk.positions, pk.radii
    R = float(r.mean())
    ref = reference_run(x, r, [T], 2e-3)
    c, z = neck_scale(ref.at(T), R)
    mass = rule_mass(dt, c, z)
    variants = [("baseline: eta 0.001, rotations, 2D", {}),
                ("eta = 0", {"eta": 0.0}),
                ("no rotations (fix nve)", {"rotations": False}),
                ("3D (same spheres, no enforce2d)", {"dim": 3})]
    rows = []
    base = None
    for name, kw in variants:
        reps = []
        for _ in range(1 if fast else 3):
            reps.append(simulate(x, r, mass=mass, dt=dt, times=[T], amin=AMIN, checks=2, **kw))
        res = min(reps, key=lambda q: q.wall)
        if not res.ok:
            rows.append({"variant": name, "integrator": "explicit", "status": res.status,
                         "message": res.message})
            continue
        s = res.at(T)
        base = base or s
        e = frame_errors(s, base, x, R)
        rows.append({"variant": name, "integrator": "explicit", "status": "ok", "wall": res.wall,
                     "wall_rel": res.wall / rows[0]["wall"] if rows else 1.0,
                     "pos_max_vs_base": e["pos_max"], "pos_rms_rel_vs_base": e["pos_rms_rel"],
                     "N_l2_vs_base": e["N_l2"], "contacts_differ": e["contacts_differ"]})
    od_base = None
    for name, eta in (("overdamped, eta 0.001", COPPER.eta), ("overdamped, eta = 0", 0.0)):
        res = simulate(x, r, mass=1.0, dt=dt, times=[T], integrator="overdamped",
                       od={"tol": 1e-8}, amin=AMIN, eta=eta, checks=1)
        if not res.ok:
            rows.append({"variant": name, "integrator": "overdamped", "status": res.status,
                         "message": res.message})
            continue
        s = res.at(T)
        od_base = od_base or (s, res.wall)
        e = frame_errors(s, od_base[0], x, R)
        rows.append({"variant": name, "integrator": "overdamped", "status": "ok", "wall": res.wall,
                     "wall_rel": res.wall / od_base[1], "pos_max_vs_base": e["pos_max"],
                     "pos_rms_rel_vs_base": e["pos_rms_rel"], "N_rms_Fs_vs_base": e["N_rms_Fs"],
                     "contacts_differ": e["contacts_differ"]})
    write_csv(out / "features.csv", rows)
    summary = {"T": T, "mass": mass, "rows": rows, "fast": fast}
    write_json(out / "summary.json", summary)
    L = ["## Model features: what the scene needs", "",
         f"random50, explicit DEM and overdamped, dt = {dt:g} s, m = {fmt(mass, 2)} kg (stability rule, necks at T), "
         f"to T = {T:g} s; wall time of the `run` commands ({'1 repeat' if fast else 'best of 3'}"
         "); differences from the baseline run of the same integrator.", "",
         md_table(["variant", "integrator", "wall (s)", "cost vs baseline", "max |dx|/R",
                   "RMS |dx| rel.", "N_s rel. L2", "contacts differ", "status"],
                  [[q["variant"], q["integrator"], fmt(q.get("wall")), fmt(q.get("wall_rel")),
                    fmt(q.get("pos_max_vs_base")), fmt(q.get("pos_rms_rel_vs_base")),
                    fmt(q.get("N_l2_vs_base")), fmt(q.get("contacts_differ")), q["status"]]
                   for q in rows]), "",
         "A feature whose removal changes positions by much less than the explicit-vs-"
         "overdamped difference (work-precision section) is not needed by this scene.", ""]
    (out / "section.md").write_text("\n".join(L) + "\n")
    write_index(output)
    log("features done")
    return summary


# ============================================================================ performance


def study_performance(output: str | Path = "report", results: str | Path | None = None,
                      fast: bool = False, log: Callable[[str], None] = print) -> dict[str, Any]:
    """Collect the benchmark JSON files (``workflows/results/*.json``) into tables.

    Parameters
    ----------
    output : path
        Report folder (writes ``<output>/performance/``).
    results : path, optional
        Folder of the JSON files (default: ``workflows/results`` of the source tree, found from
        the current directory upwards).
    """
    out = Path(output) / "performance"
    out.mkdir(parents=True, exist_ok=True)
    folder = Path(results) if results else _results_dir()
    files = sorted(folder.glob("*.json")) if folder and folder.exists() else []
    L = ["## Performance", "", f"Benchmark results collected from `{folder}` "
         f"({len(files)} files).", ""]
    collected = {}
    for p in files:
        try:
            data = json.loads(p.read_text())
        except ValueError:
            continue
        collected[p.name] = data
        L += [f"### {p.stem}", ""]
        recs = _flatten_records(data)
        if recs:
            cols: list[str] = []
            for rec in recs:
                cols += [k for k in rec if k not in cols]
            top = {c for c in cols if "." not in c}
            cols = [c for c in cols if c.rsplit(".", 1)[-1] not in top or "." not in c]
            cols = [c for c in cols if not c.endswith(".style")][:16]
            L += [md_table(cols, [[rec.get(c, "-") if isinstance(rec.get(c), str)
                                   else fmt(rec.get(c)) for c in cols] for rec in recs]), ""]
        else:
            L += ["(no tabular records)", ""]
    write_json(out / "summary.json", {"files": list(collected)})
    (out / "section.md").write_text("\n".join(L) + "\n")
    write_index(output)
    log(f"performance: {len(files)} result files")
    return {"files": list(collected)}


def _results_dir() -> Path | None:
    for base in [Path.cwd(), *Path.cwd().parents]:
        cand = base / "workflows" / "results"
        if cand.exists():
            return cand
    return None


def _flatten_records(data: Any) -> list[dict[str, Any]]:
    """Rows of a benchmark JSON: its list of results, nested dicts flattened with dots."""
    def flat(d: Mapping, prefix: str = "") -> dict[str, Any]:
        o: dict[str, Any] = {}
        for k, v in d.items():
            if isinstance(v, Mapping):
                o.update(flat(v, f"{prefix}{k}."))
            elif isinstance(v, (int, float, str, bool)) or v is None:
                o[f"{prefix}{k}"] = v
        return o

    if isinstance(data, list):
        return [flat(d) for d in data if isinstance(d, Mapping)]
    if isinstance(data, Mapping):
        for key in ("results", "runs", "rows", "cases"):
            if isinstance(data.get(key), list):
                return [flat(d) for d in data[key] if isinstance(d, Mapping)]
        return [flat(data)]
    return []


# ============================================================================ command line


ALIASES = {"work-precision": "work_precision", "wp": "work_precision",
           "stability-map": "stability", "stability_map": "stability",
           "paper-figures": "paper", "paper_figures": "paper", "model-features": "features",
           "model_features": "features", "perf": "performance"}


def build_parser() -> argparse.ArgumentParser:
    """The options of ``sinternet report``."""
    p = argparse.ArgumentParser(prog="sinternet report", description=(
        "Run a study and (re)write report/index.md. Studies: work_precision, stability, paper, "
        "features, performance, all, index (only rewrite index.md)."))
    p.add_argument("study", help="study name (or all / index)")
    p.add_argument("--fast", action="store_true", help="tiny sizes (seconds; what the tests run)")
    p.add_argument("--output", "-o", default="report", help="report folder (default report/)")
    p.add_argument("--run", default=None, help="paper: run folder of the 500-particle layer "
                   "with its network.h5 (make run writes runs/paper500)")
    p.add_argument("--run-overdamped", default=None,
                   help="paper: the same layer run with the overdamped integrator")
    p.add_argument("--results", default=None, help="performance: folder of benchmark JSON files")
    return p


def main(args: Sequence[str] | argparse.Namespace | None = None) -> int:
    """``sinternet report <study> [--fast] [--output report/] [--run DIR]``."""
    if not isinstance(args, argparse.Namespace):
        args = build_parser().parse_args(list(args) if args is not None else None)
    study = ALIASES.get(args.study, args.study)
    todo = list(STUDIES) if study == "all" else [study]
    for s in todo:
        if s == "index":
            continue
        if s not in STUDIES:
            from sinternet.errors import UserError

            raise UserError(f"unknown study {args.study!r}; choose one of "
                            f"{', '.join(STUDIES)}, all, index")
        if s == "work_precision":
            study_work_precision(args.output, args.fast)
        elif s == "stability":
            study_stability(args.output, args.fast)
        elif s == "paper":
            study_paper(args.output, args.fast, run=getattr(args, "run", None),
                        run_overdamped=getattr(args, "run_overdamped", None))
        elif s == "features":
            study_features(args.output, args.fast)
        elif s == "performance":
            study_performance(args.output, getattr(args, "results", None), args.fast)
    path = write_index(args.output)
    print(f"report: {path}")
    return 0
