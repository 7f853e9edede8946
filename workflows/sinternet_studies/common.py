"""The simulation core and the helpers shared by every study of :mod:`sinternet_studies`.

:func:`simulate` runs free sintering of a few discs in-process (``lammps.lammps`` with the
plugin) and returns :class:`Snapshot` objects; :func:`frame_errors` compares two snapshots; the
packings, the overdamped reference and the stability-rule mass used by several studies live
here, as do the CSV/JSON/Markdown writers (:func:`write_csv`, :func:`write_json`, :func:`fmt`,
:func:`md_table`) and :func:`fit_slope`.
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sinternet import physics
from sinternet.geometry import contact_keys, contact_pairs
from sinternet.physics import COPPER, Material

#: Minimum neck radius / R_p of the viscous terms in the many-particle studies (regularises new
#: contacts for the overdamped solver; the same value is used for explicit DEM so both solve the
#: same law).  Inactive for the initial necks (a0 = sqrt(2e-3) R = 0.045 R).
AMIN = 0.01
#: Relative error above which a stable explicit run counts as inertia-dominated.
INERTIA_TOL = 0.10
#: Particle density used to report real masses (copper).
DENSITY = physics.COPPER_DENSITY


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


def lammps_number(v: float) -> str:
    """A float as LAMMPS input (full precision, no numpy repr)."""
    return repr(float(v))


#: Short form of :func:`lammps_number` for the long LAMMPS input lines below.
_f = lammps_number


def open_lammps() -> Any:
    """A new in-process LAMMPS instance with the plugin loaded (:mod:`sinternet.lammps_env`)."""
    from sinternet.lammps_env import new_lammps

    return new_lammps()


#: fix sinter/overdamped settings of the studies where a study does not give them.
STUDY_OD_DEFAULTS = {"tol": 1e-6, "adaptive": 0}


def _integrator_lines(integrator: str, rotations: bool, od: Mapping[str, Any] | None) -> str:
    if integrator == "explicit":
        return "fix integrate all nve/sphere\n" if rotations else "fix integrate all nve\n"
    if integrator == "overdamped":
        # the studies' settings are explicit: a fixed step and tol 1e-6 unless given (the fix's
        # own defaults became adaptive 0.1, tol 1e-4)
        settings = {**STUDY_OD_DEFAULTS, **(od or {})}
        kw = " ".join(f"{k} {v}" for k, v in settings.items())
        return f"fix integrate all sinter/overdamped {kw}\n"
    raise ValueError(f"integrator must be explicit or overdamped, not {integrator!r}")


def simulate(
    x: np.ndarray,
    radii: np.ndarray,
    *,
    mass: float,
    dt: float,
    times: Sequence[float],
    integrator: str = "explicit",
    od: Mapping[str, Any] | None = None,
    eta: float = COPPER.eta,
    rotations: bool = True,
    dim: int = 2,
    amin: float = 0.0,
    material: Material = COPPER,
    checks: int = 20,
    box_factor: float = 3.0,
) -> SimResult:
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
    lines = _setup_lines(
        x,
        radii,
        mass=mass,
        dt=dt,
        integrator=integrator,
        od=od,
        eta=eta,
        rotations=rotations,
        dim=dim,
        amin=amin,
        material=material,
        box_factor=box_factor,
    )
    # quasi-static speed scale of the initial necks: a run far above it has blown up
    v_qs = _quasi_static_speed(x, radii, amin, material)
    ke_limit = KE_BLOWUP * 0.5 * mass * n * v_qs**2
    lmp = open_lammps()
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
                failure = _check_run(
                    lmp, integrator, rmin=rmin, ke_limit=ke_limit, rg0=rg0, n_contacts0=n_contacts0
                )
                if failure is not None:
                    res.status, res.message = failure
                    break
            if not res.ok:
                break
            t_now = t_out
            res.snapshots.append(_snapshot(lmp, n, res.wall, LMP_STYLE_LOCAL, LMP_TYPE_ARRAY))
        res.steps = int(lmp.get_thermo("step"))
    except Exception as exc:  # LAMMPS errors (lost atoms, solver failure) arrive as exceptions
        res.status, res.message = lammps_failure(exc)
        try:
            res.steps = int(lmp.get_thermo("step"))
        except Exception:  # noqa: BLE001
            pass
    finally:
        lmp.close()
    return res


def _setup_lines(
    x: np.ndarray,
    radii: np.ndarray,
    *,
    mass: float,
    dt: float,
    integrator: str,
    od: Mapping[str, Any] | None,
    eta: float,
    rotations: bool,
    dim: int,
    amin: float,
    material: Material,
    box_factor: float,
) -> list[str]:
    """The LAMMPS input of :func:`simulate` up to the first ``run`` (same parameters)."""
    n = len(radii)
    extent = float(np.max(np.abs(x)) + radii.max())
    half = box_factor * extent
    zhalf = half if dim == 3 else radii.max() * 2
    m = material
    lines = [
        "units si",
        f"dimension {dim}",
        "atom_style sphere",
        "comm_modify vel yes",
        "boundary f f p" if dim == 2 else "boundary f f f",
        "atom_modify map array",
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
        f"neighbor {_f(0.25 * radii.min())} bin",
        "neigh_modify delay 0 every 1 check yes",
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
    return lines


def _check_run(
    lmp: Any, integrator: str, *, rmin: float, ke_limit: float, rg0: float, n_contacts0: int
) -> tuple[str, str] | None:
    """``(status, message)`` of :class:`SimResult` if the run has failed, else ``None``.

    NaN, a particle moving more than 0.1 R in a step or a kinetic energy far above the
    quasi-static scale (explicit only: the overdamped solver has no inertia to blow up), the
    layer flying apart (radius of gyration doubled) or losing half its contacts.
    """
    vmax = float(lmp.get_thermo("c_vmax"))
    rg = float(lmp.get_thermo("c_rg"))
    ke = float(lmp.get_thermo("ke"))
    cur_dt = float(lmp.get_thermo("dt"))
    if not (np.isfinite(vmax) and np.isfinite(rg) and np.isfinite(ke)):
        return "nan", "NaN in velocities or positions"
    if integrator == "explicit" and vmax * cur_dt > 0.1 * rmin:
        return "blowup", f"a particle moves {vmax * cur_dt / rmin:.3g} R per step"
    if integrator == "explicit" and ke > ke_limit:
        return "blowup", (
            f"kinetic energy {ke / (ke_limit / KE_BLOWUP):.3g}x the quasi-static scale"
        )
    if rg > 2.0 * rg0:
        return "apart", f"radius of gyration {rg / rg0:.3g}x initial"
    if n_contacts0 > 0 and _n_contacts(lmp) < 0.5 * n_contacts0:
        return "apart", f"contacts fell from {n_contacts0} to {_n_contacts(lmp)}"
    return None


def lammps_failure(exc: Exception) -> tuple[str, str]:
    """``(status, message)`` of a run that LAMMPS stopped with an exception."""
    text = str(exc)
    status = "lost" if "lost" in text.lower() else "error"
    lines_ = [q for q in text.strip().splitlines() if q.strip()]
    err = [q for q in lines_ if "ERROR" in q or "rror" in q]
    return status, (err or lines_ or [type(exc).__name__])[0][:600]


#: A run whose kinetic energy exceeds this multiple of N m v_qs^2 / 2 has blown up (v_qs: the
#: quasi-static speed F_s / c_n of the weakest initial neck).
KE_BLOWUP = 1e6


def _quasi_static_speed(x: np.ndarray, radii: np.ndarray, amin: float, m: Material) -> float:
    c = contact_pairs(x, radii)
    if not len(c):
        return 0.0
    k = int(np.lexsort((c.r_p, c.h))[0])  # the smallest neck (ties: the smaller R_p)
    h, rp = float(c.h[k]), float(c.r_p[k])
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
    return Snapshot(
        time=float(lmp.get_thermo("time")),
        step=int(lmp.get_thermo("step")),
        wall=wall,
        pos=xs,
        vel=vs,
        id1=id1,
        id2=id2,
        N_s=N_s,
        h=h,
        ke=float(lmp.get_thermo("ke")),
    )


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
    return {
        "pos_median": float(np.median(d)),
        "pos_p90": float(np.percentile(d, 90)),
        "pos_max": float(d.max()),
        "pos_rms_rel": rms_err / rms_disp if rms_disp > 0 else float("nan"),
        "contacts_differ": float(differ),
        "N_l2": n_l2,
        "N_rms_Fs": n_rms,
        "shrinkage_err": abs(s_t - s_r) / abs(s_r) if s_r != 0 else float("nan"),
    }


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


def rate_cell(v: Any) -> str:
    """A rate or time for a table cell: 3 significant digits, large values without exponent."""
    if isinstance(v, (int, float)) and math.isfinite(v) and abs(v) >= 1e4:
        return f"{float(f'{v:.3g}'):.0f}"
    return fmt(v)


def count_cell(v: Any) -> str:
    """A count for a table cell (``-`` when not recorded)."""
    return "-" if v is None else str(int(v))


def fit_slope(x: Sequence[float], y: Sequence[float]) -> float:
    """Least-squares slope of ``log y`` against ``log x`` (points with y > 0)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    ok = (x > 0) & (y > 0) & np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)[0])


#: Safety factor of the stability-rule mass (``physics.mass_for_dt``).
SAFETY = 0.5


def rule_mass(dt: float, c_max: float, z: float, safety: float = SAFETY) -> float:
    """Mass made stable for ``dt`` by the rule ``dt = safety * 2 m / (z c_max)``."""
    return physics.mass_for_dt(dt, c_max, z, safety)


def benchmark_packing(name: str, seed: int = 0):
    """The paper's 50-particle benchmark (``random50`` / ``regular50``) or ``paper500``."""
    from sinternet.packing import make_preset

    return make_preset(name, seed=seed)


def reference_run(
    x: np.ndarray,
    radii: np.ndarray,
    times: Sequence[float],
    adaptive: float,
    amin: float = AMIN,
    eta: float = COPPER.eta,
) -> SimResult:
    """The overdamped reference: adaptive steps of relative overlap change ``adaptive``."""
    return simulate(
        x,
        radii,
        mass=1.0,
        dt=1e-3,
        times=list(times),
        integrator="overdamped",
        od={"tol": 1e-10, "adaptive": adaptive},
        amin=amin,
        eta=eta,
        checks=1,
    )


def neck_scale(snap: Snapshot, radius: float) -> tuple[float, float]:
    """(c_max, z_max): largest normal viscosity and coordination of a snapshot."""
    if len(snap.h) == 0:
        return 0.0, 0.0
    c_max = physics.normal_viscosity(float(np.max(snap.h)), radius)
    z = np.bincount(np.concatenate([snap.id1, snap.id2]), minlength=len(snap.pos))
    return c_max, float(z.max())


def initial_necks(x: np.ndarray, radii: np.ndarray) -> tuple[float, float]:
    """(c_max, z_max) of a packing: stiffest initial neck and largest coordination."""
    c = contact_pairs(x, radii)
    z = c.degree(len(radii))
    c_max = max((physics.normal_viscosity(h, rp) for h, rp in zip(c.h, c.r_p)), default=0.0)
    return c_max, float(z.max()) if len(z) else 0.0
