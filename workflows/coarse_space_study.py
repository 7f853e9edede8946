"""Study: can a two-level preconditioner stop the CG growth of fix sinter/overdamped and keep
the m -> 0 limit of explicit DEM? (issue #11; see doc/findings.md, "Coarse spaces").

The fix's CG (preconditioned by M^-1, so that every solution is mass-orthogonal to the
mechanisms) needs about sqrt(N) iterations per step. For each layer of ``--sizes`` discs this
study takes the state of the ``implicit`` case of ``bench_scaling`` at ``--time`` (run here
unless ``--positions`` holds it as ``n{N}_t{T}_p1_implicit.npy``), builds its viscous system
in Python (:mod:`sinternet_studies.coarse_space`) and solves it with CG to the fix's
tolerances, preconditioned by:

* ``mass``: M^-1 (the fix's default);
* ``rigid``: M^-1 with a coarse space of the rigid motions of aggregates (grid cells of
  ``--cell`` mean diameters) inside the rigid sets of :mod:`sinternet_studies.rigid_sets`,
  mass-orthogonal within each set to its rigid motions (safe for any mechanism);
* ``local``: the same with the 6 slowest local modes of every aggregate (up to 8 000 discs);
* ``unsafe``: plain aggregation over all discs (not mass-orthogonal to the mechanisms);
* ``local_fine_smoothed`` and ``unsafe_fine_smoothed`` (up to 2 000 discs): the richest spaces
  tried, 6 local modes on cells of half the side, smoothed by 3 steps of (I - 4/3 S C) as in
  smoothed aggregation, safe (inside the rigid sets) and not;
* per layer also: what M^-1-CG at tol 1e-6 misses of the converged solution (its share of
  the mass norm, its Rayleigh quotient, the discs that carry it): a near-mechanism where it
  is large (doc/findings.md, "near-mechanisms");
* ``soft_B``: the local modes of the floppy components (:mod:`sinternet_studies.floppy_modes`)
  with eigenvalues below B lambda_max, made mass-orthogonal to the null space (safe);
  ``soft_ring_0.01``: those below 1e-2 of the components grown by one ring of the core's discs;
* above 8 000 discs only M^-1 (the dense coarse solves of Python would take hours);
* ``ideal_K`` and ``ideal_safe_K`` (up to 2 000 discs, dense): the exact K slowest modes of
  M^-1 C as the coarse space, whole or restricted to the rigid sets and projected: the best
  that any coarse space of K vectors, or any safe one, can do; ``ideal_exact_K``: restricted to
  the exact rigid component of the largest rule set (from the null space of C) instead.

Per layer: the share of discs in rigid sets, and per preconditioner the CG iterations (to
tol 1e-4 and 1e-6, and 1e-8 for M^-1 and the soft spaces) and the
error against M^-1-CG converged to 1e-10, in the mass norm after the free clusters' rigid
motions are set as the fix sets them (up to 8 000 discs: after the whole null-space part,
found by :mod:`sinternet_studies.floppy_modes`, is taken off both). Output: JSON and a markdown table (``--output``).

Usage::

    python workflows/coarse_space_study.py [--sizes N ...] [--time T] [--positions DIR]
        [--cell C] [--output PATH] [--fast]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_overdamped import write_data  # noqa: E402
from bench_scaling import CASES, RESULTS, packing, run_case  # noqa: E402

from sinternet.soft_modes import floppy as ff  # noqa: E402
from sinternet.soft_modes import solvers as so  # noqa: E402
from sinternet.soft_modes import viscous_system as sv  # noqa: E402
from sinternet.soft_modes.rigid_sets import rigid_sets  # noqa: E402
from sinternet_studies import coarse_space as cs  # noqa: E402

TOLS = (1e-4, 1e-6)  # the driver's setting and the fix's default
SOFT_BELOW = (1e-9, 1e-4, 1e-2)  # the local modes deflated (eigenvalue over lambda_max)
COARSE_MAX_N = 8000  # (larger: M^-1 only; the dense coarse solves of Python are too slow)
LOCAL_MAX_N = 8000
IDEAL_MAX_N = 2000
IDEAL_COUNTS = (40, 160, 640)


def layer_state(n: int, t_end: float, positions: Path | None) -> tuple[np.ndarray, np.ndarray]:
    """Positions at ``t_end`` and radii of the ``n``-disc layer (the ``implicit`` case)."""
    _, radii = packing(n)
    saved = positions / f"n{n}_t{t_end:g}_p1_implicit.npy" if positions else None
    if saved is not None and saved.exists():
        return np.load(saved), radii
    x0, _ = packing(n)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        write_data(work / "layer.data", x0, radii)
        out = run_case(work, "implicit", CASES["implicit"], t_end, 1, skin=1.0)
    return out["_xy"], radii


def remove_cluster_motions(system: sv.ViscousSystem, x: np.ndarray, v: np.ndarray):
    """v with zero momentum and angular momentum per cluster of touching discs (as the fix)."""
    n = len(x)
    comp = sv.clusters(system, n)
    out = v.copy()
    for c in np.unique(comp):
        members = np.flatnonzero(comp == c)
        if len(members) < 2:
            continue
        rm = sv.rigid_motions(members, x, n)
        mr = rm.multiply(system.mass[:, None]).tocsr()
        coef = np.linalg.solve((rm.T @ mr).toarray(), mr.T @ out)
        out -= rm @ coef
    return out


def physical(system, x, modes, v: np.ndarray) -> np.ndarray:
    """v without its null-space part: along the whole null basis where ``modes`` holds it,
    else the free clusters' rigid motions only (as the fix takes them off)."""
    if modes is None:
        return remove_cluster_motions(system, x, v)
    return v - ff.null_part(modes, v)


def exact_rigid_component(system, x, null: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Labels with the exact rigid component of the largest rule set B as one set: the discs
    that every mechanism (columns of ``null``) moves as it moves B; the other discs alone."""
    n = len(x)
    big = np.flatnonzero(labels == np.argmax(np.bincount(labels)))
    dofs = np.concatenate([3 * big, 3 * big + 1, 3 * big + 2])
    coef = np.linalg.lstsq(sv.rigid_motions(big, x, n).toarray()[dofs], null[dofs], rcond=None)[0]
    # B's rigid motions continued over every disc (about B's centroid, as fitted)
    ext = sv.rigid_motions(np.arange(n), x, n, centre=x[big].mean(axis=0)).toarray()
    off = np.abs(null - ext @ coef).reshape(n, 3, -1).max(axis=(1, 2))
    touching = np.bincount(np.concatenate([system.i, system.j]), minlength=n) > 0
    out = np.arange(n) + 1
    out[(off <= 1e-8 * np.abs(null).max()) & touching] = 0
    return out


def restricted(z: np.ndarray, x, mass, labels: np.ndarray, min_set: int) -> sp.csr_matrix:
    """``z`` restricted to the sets of ``labels`` with ``min_set`` discs or more, each part made
    mass-orthogonal within its set to the set's rigid motions."""
    ids, counts = np.unique(labels, return_counts=True)
    safe = np.zeros_like(z)
    for set_id in ids[counts >= min_set]:
        members = np.flatnonzero(labels == set_id)
        dofs = np.concatenate([3 * members, 3 * members + 1, 3 * members + 2])
        part = sp.csr_matrix(z * np.isin(np.arange(len(z)), dofs)[:, None])
        rm, g = cs.safe_projection(part, members, x, mass)
        safe += part.toarray() - rm @ g
    return sp.csr_matrix(safe)


def ideal_spaces(system, x: np.ndarray, labels: np.ndarray, min_set: int, row: dict):
    """The exact slowest modes of M^-1 C (dense): whole, restricted to the rule sets, and
    restricted to the exact rigid component (its share goes into ``row``)."""
    live = np.flatnonzero(system.live)
    s = 1.0 / np.sqrt(system.mass[live])
    lam, vec = np.linalg.eigh(s[:, None] * system.C[live][:, live].toarray() * s[None, :])
    modes = np.flatnonzero(lam > 1e-12 * lam[-1])
    null = np.zeros((len(system.mass), len(lam) - len(modes)))
    null[live] = s[:, None] * vec[:, lam <= 1e-12 * lam[-1]]
    exact = exact_rigid_component(system, x, null, labels)
    row["exact_rigid_component"] = float(np.mean(exact == 0))
    for count in [c for c in IDEAL_COUNTS if c <= len(modes) // 2]:
        z = np.zeros((len(system.mass), count))
        z[live] = s[:, None] * vec[:, modes[:count]]
        yield f"ideal_{count}", sp.csr_matrix(z), None, None
        yield f"ideal_safe_{count}", restricted(z, x, system.mass, labels, min_set), None, None
        yield f"ideal_exact_{count}", restricted(z, x, system.mass, exact, min_set), None, None


def spaces(system, x, radii, labels, n: int, cell: float, row: dict, modes, min_set: int = 6):
    """The coarse spaces of the study, as (name, Z, R, G)."""
    if n > COARSE_MAX_N:
        return
    for below in SOFT_BELOW:  # the local soft modes of the floppy components
        yield (f"soft_{below:g}", *ff.soft_space(modes, below))
    # ... of the components grown by a ring of the core's discs (null basis unchanged)
    ringed = ff.floppy_modes(system, x, labels, rings=1)
    yield ("soft_ring_0.01", *ff.soft_space(ringed, 1e-2))
    d = cell * 2.0 * float(np.mean(radii))
    yield ("rigid", *cs.coarse_space(system, x, labels, d, 0, min_set))
    if n <= LOCAL_MAX_N:
        yield ("local", *cs.coarse_space(system, x, labels, d, 6, min_set))
    plain = np.zeros(n, dtype=int)
    yield ("unsafe", *cs.coarse_space(system, x, plain, d, 0, 1))
    if n <= IDEAL_MAX_N:  # the richest spaces: cells of half the side, 6 local modes, smoothed
        for name, lab, least in (
            ("local_fine_smoothed", labels, min_set),
            ("unsafe_fine_smoothed", plain, 1),
        ):
            z, r, g = cs.coarse_space(system, x, lab, d / 2.0, 6, least)
            yield name, cs.smoothed(system, z, r, g, 3), None, None
        yield from ideal_spaces(system, x, labels, min_set, row)


def missed_part(system: sv.ViscousSystem, x: np.ndarray, v: np.ndarray, ref: np.ndarray):
    """What the solution ``v`` misses of ``ref``: its share of ref's mass norm, its Rayleigh
    quotient over lambda_max(M^-1 C), the discs that carry 90 % of it (how many, their speed
    in ``ref`` over the median speed, their distance from the centre over the layer's
    radius)."""
    d = ref - v
    w = (system.mass * d * d).reshape(-1, 3).sum(axis=1)
    order = np.argsort(w)[::-1]
    carry = order[: int(np.searchsorted(np.cumsum(w[order]) / w.sum(), 0.9)) + 1]
    speed = np.hypot(*ref.reshape(-1, 3)[:, :2].T)
    r = np.hypot(*(x - x.mean(axis=0)).T)
    return {
        "mass_share": float(np.sqrt(w.sum() / np.sum(system.mass * ref * ref))),
        "rayleigh_over_lambda_max": float(
            (d @ (system.C @ d)) / (d @ (system.mass * d)) / sv.largest_eigenvalue(system)
        ),
        "discs_carrying_90_percent": int(len(carry)),
        "their_speed_over_median": float(speed[carry].max() / np.median(speed)),
        "their_radius_over_layer_radius": float(np.median(r[carry]) / r.max()),
    }


def study_layer(n: int, t_end: float, positions: Path | None, cell: float) -> dict:
    x, radii = layer_state(n, t_end, positions)
    system = sv.viscous_system(x, radii)
    labels = rigid_sets(n, system.i, system.j, system.pins)
    sizes = np.bincount(labels)
    ref, ref_its = so.pcg(system, so.mass_preconditioner(system), 1e-10, maxiter=400000)
    modes = ff.floppy_modes(system, x, labels) if n <= COARSE_MAX_N else None
    ref = physical(system, x, modes, ref)
    row = {
        "n": n,
        "contacts_per_disc": 2.0 * len(system.i) / n,
        "in_rigid_sets": float(np.sum(sizes[sizes >= 6]) / n),
        "largest_rigid_set": float(sizes.max() / n),
        "reference_iterations": ref_its,
        "cases": {},
    }
    if modes is not None:
        near = sum(int(np.sum((v >= ff.NULL_SHARE) & (v < 1e-9))) for v in modes.values)
        row["floppy"] = {
            "components": modes.components,
            "largest_component": modes.largest,
            "local_mechanisms": int(modes.null.shape[1] - 3),
            "near_mechanisms_below_1e-9": near,
        }
    todo = [("mass", None, None, None)] + list(
        spaces(system, x, radii, labels, n, cell, row, modes)
    )
    for name, z, r, g in todo:
        t0 = time.perf_counter()
        pre = so.mass_preconditioner(system) if z is None else so.TwoLevel(system, z, r, g)
        case = {"coarse_vectors": 0 if z is None else int(z.shape[1])}
        tols = TOLS + (1e-8,) if name == "mass" or name.startswith("soft") else TOLS
        for tol in tols:
            v, its = so.pcg(system, pre, tol, maxiter=20000)
            v = physical(system, x, modes, v)
            case[f"iterations_{tol:g}"] = its
            case[f"mass_error_{tol:g}"] = so.mass_error(v, ref, system.mass)
            if name == "mass" and tol == 1e-6:
                row["missed_by_mass_cg"] = missed_part(system, x, v, ref)
        case["seconds"] = time.perf_counter() - t0
        row["cases"][name] = case
        print(f"  {n} {name}: {case}", flush=True)
    return row


def table(rows: list[dict]) -> str:
    names = list(dict.fromkeys(k for r in rows for k in r["cases"]))
    head = "| case | " + " | ".join(f"{r['n']} discs" for r in rows) + " |"
    lines = [head, "|---" * (len(rows) + 1) + "|"]
    lines.append(
        "| discs in rigid sets | "
        + " | ".join(
            f"{r['in_rigid_sets']:.2f} (largest {r['largest_rigid_set']:.2f})" for r in rows
        )
        + " |"
    )
    for nm in names:
        cells = []
        for r in rows:
            c = r["cases"].get(nm)
            cells.append(
                "–"
                if c is None
                else f"{c['iterations_1e-06']} its, err {c['mass_error_1e-06']:.1e}"
            )
        lines.append(f"| {nm} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[500, 2000, 8000, 32000])
    ap.add_argument("--time", type=float, default=1e4, help="the state's time, s")
    ap.add_argument("--positions", type=Path, help="bench_scaling --keep-positions DIR")
    ap.add_argument("--cell", type=float, default=4.0, help="aggregate side, mean diameters")
    ap.add_argument("--fast", action="store_true", help="150 and 400 discs at 1e3 s")
    ap.add_argument("--output", type=Path, default=RESULTS / "coarse_space_study.json")
    args = ap.parse_args(argv)
    if args.fast:
        args.sizes, args.time = [150, 400], 1e3
    if not args.cell > 0.0:
        ap.error(f"--cell {args.cell}: the aggregate side must be > 0")
    rows = [study_layer(n, args.time, args.positions, args.cell) for n in args.sizes]
    out = {"time": args.time, "cell": args.cell, "tols": list(TOLS), "rows": rows}
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(out, indent=1))
    args.output.with_suffix(".md").write_text(table(rows))
    print(table(rows))
    return out


if __name__ == "__main__":
    main()
