"""The simulation core of the studies: :func:`simulate` runs free sintering of a few discs
in-process through ``in.sinter`` (:class:`sinternet.simulation.Simulation`, the model's one
set of LAMMPS commands) and returns :class:`Snapshot` objects in a :class:`SimResult`
(re-exported by :mod:`sinternet_studies.common`).
"""

from __future__ import annotations

import math
import tempfile
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sinternet import physics
from sinternet.geometry import contact_pairs
from sinternet.physics import COPPER, Material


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


#: Short form of :func:`lammps_number`.
_f = lammps_number


def open_lammps() -> Any:
    """A new in-process LAMMPS instance with the plugin loaded (:mod:`sinternet.lammps_env`;
    the three-disc runs of :mod:`sinternet_studies.transient_runs`)."""
    from sinternet.lammps_env import new_lammps

    return new_lammps()


#: fix sinter/overdamped settings of the studies where a study does not give them.
STUDY_OD_DEFAULTS = {"tol": 1e-6, "adaptive": 0}


def _od_keywords(od: Mapping[str, Any] | None) -> str:
    """The keywords of ``fix sinter/overdamped`` of a study (in.sinter's ``od_fix``)."""
    # the studies' settings are explicit: a fixed step and tol 1e-6 unless given (the fix's own
    # defaults became adaptive 0.1, tol 1e-4)
    return " ".join(f"{k} {v}" for k, v in {**STUDY_OD_DEFAULTS, **(od or {})}.items())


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
    """Run free sintering of discs (or spheres) from rest through ``in.sinter``; snapshots.

    The particles go to a data file; :class:`sinternet.simulation.Simulation` sets up
    ``in.sinter`` with :func:`simulate_variables` (``run=no``, its blow-up guard off) and the
    steps are run here, with the checks below, landing on every output time.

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
    from sinternet.errors import UserError
    from sinternet.simulation import Simulation, world

    if integrator not in ("explicit", "overdamped"):
        raise ValueError(f"integrator must be explicit or overdamped, not {integrator!r}")
    x = np.asarray(x, dtype=float)
    radii = np.asarray(radii, dtype=float)
    # quasi-static speed scale of the initial necks: a run far above it has blown up
    v_qs = _quasi_static_speed(x, radii, amin, material)
    ke_limit = KE_BLOWUP * 0.5 * mass * len(radii) * v_qs**2
    res = SimResult(status="ok")
    with tempfile.TemporaryDirectory(prefix="sinternet-simulate-") as tmp:
        folder = Path(tmp)
        data = write_particles(folder / "particles.data", x, radii, dim=dim, box_factor=box_factor)
        variables = simulate_variables(
            data,
            folder,
            radii,
            mass=mass,
            dt=dt,
            tend=float(times[-1]) if len(times) else 0.0,
            integrator=integrator,
            od=od,
            eta=eta,
            rotations=rotations,
            dim=dim,
            amin=amin,
            material=material,
        )
        try:
            sim = Simulation(world(), variables)
        except UserError as exc:  # in.sinter stopped while setting up (e.g. in its run 0)
            # LAMMPS's own error text (the UserError names the temporary log.lammps)
            res.status, res.message = lammps_failure(exc.__context__ or exc)
            return res
        try:
            _drive(
                sim.lmp,
                res,
                radii,
                integrator=integrator,
                od=od,
                dt=dt,
                times=times,
                checks=checks,
                ke_limit=ke_limit,
            )
        finally:
            sim.close()
    return res


def _drive(
    lmp: Any,
    res: SimResult,
    radii: np.ndarray,
    *,
    integrator: str,
    od: Mapping[str, Any] | None,
    dt: float,
    times: Sequence[float],
    checks: int,
    ke_limit: float,
) -> None:
    """The runs of :func:`simulate` on in.sinter's instance ``lmp`` (set up, ``run=no``):
    ``checks`` checks per output interval, a snapshot at every output time, into ``res``."""
    from lammps import LMP_STYLE_LOCAL, LMP_TYPE_ARRAY

    adaptive = integrator == "overdamped" and bool(od) and float(od.get("adaptive", 0)) > 0
    try:
        if integrator == "overdamped":
            # in.sinter's run 0 has solved the velocities once: the runs start from rest, so
            # that the first solve starts from zero at dt (one setup, as a fresh instance)
            lmp.command("velocity all set 0.0 0.0 0.0")
            lmp.command("set group all omega 0.0 0.0 0.0")
            lmp.command(f"timestep {_f(dt)}")
        # the setup of the output and fixes in.sinter defined after its run 0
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
            snap = _snapshot(lmp, len(radii), res.wall, LMP_STYLE_LOCAL, LMP_TYPE_ARRAY)
            res.snapshots.append(snap)
        res.steps = int(lmp.get_thermo("step"))
    except Exception as exc:  # LAMMPS errors (lost atoms, solver failure) arrive as exceptions
        res.status, res.message = lammps_failure(exc)
        try:
            res.steps = int(lmp.get_thermo("step"))
        except Exception:  # noqa: BLE001
            pass


def write_particles(
    path: Path, x: np.ndarray, radii: np.ndarray, *, dim: int = 2, box_factor: float = 3.0
) -> Path:
    """The data file of :func:`simulate`: the particles at z = 0 in a box of half-width
    ``box_factor`` times the layer's extent (in z too in 3D; 2D: twice the largest radius)."""
    x = np.asarray(x, dtype=float)
    radii = np.asarray(radii, dtype=float)
    extent = float(np.max(np.abs(x)) + radii.max())
    half = box_factor * extent
    zhalf = half if dim == 3 else radii.max() * 2
    lines = [
        "sinternet_studies.simulate: free sintering (atom_style sphere, SI)",
        "",
        f"{len(radii)} atoms",
        "1 atom types",
        "",
        f"{_f(-half)} {_f(half)} xlo xhi",
        f"{_f(-half)} {_f(half)} ylo yhi",
        f"{_f(-zhalf)} {_f(zhalf)} zlo zhi",
        "",
        "Atoms # sphere",
        "",
    ]
    # id type diameter density x y z (the density is replaced by in.sinter's mass)
    lines += [
        f"{k + 1} 1 {_f(2 * radii[k])} 1.0 {_f(x[k, 0])} {_f(x[k, 1])} 0.0"
        for k in range(len(radii))
    ]
    path.write_text("\n".join(lines) + "\n")
    return path


#: Steps between frames of in.sinter's dumps and thermo.dat in :func:`simulate` (only step 0:
#: the snapshots are taken from the instance).
NO_FRAMES = 1_000_000_000


def simulate_variables(
    data: Path,
    out: Path,
    radii: np.ndarray,
    *,
    mass: float,
    dt: float,
    tend: float,
    integrator: str,
    od: Mapping[str, Any] | None,
    eta: float,
    rotations: bool,
    dim: int,
    amin: float,
    material: Material,
) -> dict[str, Any]:
    """The in.sinter variables of :func:`simulate` (same parameters)."""
    m = material
    v: dict[str, Any] = {
        "data": str(data),
        "out": str(out),
        "dt": _f(dt),
        "tend": _f(tend),
        "mass": _f(mass),
        "integrator": integrator,
        "rotations": "yes" if rotations else "no",
        "dimension": int(dim),
        "temperature": _f(m.temperature),
        "dDb0": _f(m.dDb0),
        "Qb": _f(m.Qb),
        "gamma": _f(m.gamma),
        "omega": _f(m.omega),
        "eta": _f(eta),
        "amin": _f(amin),
        "skin": _f(0.25 * float(np.min(radii))),
        "newton": "on",
        "dump_every": NO_FRAMES,
        "thermo_every": NO_FRAMES,
        "halt_every": 0,
        "run": "no",
    }
    if integrator == "overdamped":
        v["od_fix"] = _od_keywords(od)
    return v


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
        # in.sinter's compute pc: dist N_s T_s a h hdot
        vals = vals.reshape(-1, 6)
        a, b = np.minimum(pairs[:, 0], pairs[:, 1]), np.maximum(pairs[:, 0], pairs[:, 1])
        o = np.lexsort((b, a))
        id1, id2, N_s, h = a[o], b[o], vals[o, 1], vals[o, 4]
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
