"""The helpers shared by every study of :mod:`sinternet_studies`, and its simulation core.

:func:`simulate` runs free sintering of a few discs in-process through ``in.sinter`` and
returns :class:`Snapshot` objects (all three are in :mod:`sinternet_studies.simcore` and
re-exported here); :func:`frame_errors` compares two snapshots; the packings, the
overdamped reference and the stability-rule mass used by several studies live here, as do the
CSV/JSON/Markdown writers (:func:`write_csv`, :func:`write_json`, :func:`fmt`,
:func:`md_table`) and :func:`fit_slope`.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sinternet import physics
from sinternet.geometry import contact_keys, contact_pairs  # noqa: F401  (contact_keys re-exported)
from sinternet.physics import COPPER
from sinternet_studies.simcore import (  # noqa: F401  (re-exported)
    KE_BLOWUP,
    STUDY_OD_DEFAULTS,
    SimResult,
    Snapshot,
    lammps_failure,
    lammps_number,
    open_lammps,
    simulate,
)

#: Minimum neck radius / R_p of the viscous terms in the many-particle studies (regularises new
#: contacts for the overdamped solver; the same value is used for explicit DEM so both solve the
#: same law).  Inactive for the initial necks (a0 = sqrt(2e-3) R = 0.045 R).
AMIN = 0.01
#: Relative error above which a stable explicit run counts as inertia-dominated.
INERTIA_TOL = 0.10
#: Particle density used to report real masses (copper).
DENSITY = physics.COPPER_DENSITY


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
