"""Compare final states of one layer beyond the positions: the rigid recoil, and the network.

On large free layers the positions of two runs can differ far more than their networks do. In
the m -> 0 limit every free cluster keeps zero momentum, so a few rim discs that take other
paths (rolling along their mechanisms) make the rest of their cluster recoil as a rigid body.
This study separates that recoil from what differs inside the layer:

* the raw position differences (as ``bench_scaling.py`` reports them);
* the rigid motion (rotation, translation) that best maps the first state onto the second on
  the ``fit_share`` of the discs that differ least, and the differences left after it;
* the contacts: how many, how many formed or lost since the start, how many are in one state
  only, and the overlaps of the contacts both states share, against the RMS growth of those
  overlaps over the run.

Run on the final positions that ``bench_scaling.py --keep-positions DIR`` saved
(``DIR/n{N}_t{T}_p{P}_{case}.npy``)::

    python workflows/compare_states.py --n 8000 --positions DIR --cases reference,res05,fac8

Findings: doc/findings.md ("what the position differences at 8 000 discs are").
"""

from __future__ import annotations

import argparse
import itertools
import sys
from pathlib import Path

import numpy as np

from sinternet.geometry import contact_pairs

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_scaling  # noqa: E402


def rigid_fit(a: np.ndarray, b: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The rotation Q and translation t minimising sum_k w_k |Q a_k + t - b_k|^2 (2d, Kabsch).

    Parameters
    ----------
    a, b : (n, 2) arrays
        The points, paired by row.
    w : (n,) array
        Non-negative weights (masses).

    Returns
    -------
    Q : (2, 2) array
        A proper rotation (det Q = 1).
    t : (2,) array

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> a = rng.normal(size=(20, 2))
    >>> c, s = np.cos(0.3), np.sin(0.3)
    >>> b = a @ np.array([[c, -s], [s, c]]).T + [1.0, -2.0]
    >>> Q, t = rigid_fit(a, b, np.ones(20))
    >>> bool(np.allclose(Q, [[c, -s], [s, c]])), bool(np.allclose(t, [1.0, -2.0]))
    (True, True)
    """
    w = np.asarray(w, dtype=float) / np.sum(w)
    ca, cb = w @ a, w @ b
    h = ((a - ca) * w[:, None]).T @ (b - cb)
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(vt.T @ u.T))
    q = vt.T @ np.diag([1.0, d]) @ u.T
    return q, cb - q @ ca


def overlaps(x: np.ndarray, r: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """h = R_i + R_j - r_ij of the given pairs (rows i, j)."""
    i, j = pairs[:, 0], pairs[:, 1]
    return r[i] + r[j] - np.hypot(*(x[i] - x[j]).T)


def contact_set(x: np.ndarray, r: np.ndarray) -> set[tuple[int, int]]:
    """The pairs (i < j) in contact, h > 0 (the project's finder,
    :func:`sinternet.geometry.contact_pairs`)."""
    c = contact_pairs(x, r)
    return set(zip(c.i.tolist(), c.j.tolist()))


def _stats(dx: np.ndarray, disp_rms: float, scale: float) -> dict:
    e = dx / scale
    return {
        "rms_over_displacement": float(np.sqrt(np.mean(dx**2)) / disp_rms),
        "median": float(np.median(e)),
        "p90": float(np.percentile(e, 90)),
        "max": float(e.max()),
        "over_0.01R": int(np.sum(e > 0.01)),
    }


def compare(
    a: np.ndarray, b: np.ndarray, x0: np.ndarray, r: np.ndarray, fit_share: float = 0.95
) -> dict:
    """State a against state b (positions (n, 2), the same discs) of the layer that started at
    x0 with radii r; lengths in units of the mean radius.

    Examples
    --------
    A rigid motion changes no contact and no overlap; fitted on all discs it is found exactly:

    >>> x0 = np.array([[0.0, 0.0], [1.99, 0.0], [0.0, 1.99], [5.0, 5.0]])
    >>> r = np.ones(4)
    >>> b = x0 @ np.array([[0.0, -1.0], [1.0, 0.0]]).T + [0.5, 0.0]
    >>> out = compare(x0, b, x0, r, fit_share=1.0)
    >>> round(out["recoil_angle"], 6), round(out["recoil_shift"], 6), out["in_one_only"]
    (1.570796, 0.5, 0)
    >>> bool(out["aligned"]["max"] < 1e-12), out["contacts"]
    (True, (2, 2))
    """
    scale = float(np.mean(r))
    disp_rms = float(np.sqrt(np.mean(np.sum((b - x0) ** 2, axis=1)))) or 1.0
    dx = np.hypot(*(a - b).T)
    keep = dx <= np.quantile(dx, fit_share)
    q, t = rigid_fit(a[keep], b[keep], r[keep] ** 2)
    aligned = np.hypot(*(a @ q.T + t - b).T)
    c0, ca, cb = contact_set(x0, r), contact_set(a, r), contact_set(b, r)
    both = np.array(sorted(ca & cb), dtype=int).reshape(-1, 2)
    ha, hb, h0 = overlaps(a, r, both), overlaps(b, r, both), overlaps(x0, r, both)
    growth = float(np.sqrt(np.mean((hb - h0) ** 2))) if len(both) else 0.0
    dh = np.abs(ha - hb)
    return {
        "raw": _stats(dx, disp_rms, scale),
        "recoil_angle": float(np.arctan2(q[1, 0], q[0, 0])),
        "recoil_shift": float(np.hypot(*t) / scale),
        "aligned": _stats(aligned[keep], disp_rms, scale),
        "contacts": (len(ca), len(cb)),
        "new": (len(ca - c0), len(cb - c0)),
        "lost": (len(c0 - ca), len(c0 - cb)),
        "in_one_only": len(ca ^ cb),
        "overlap_rms_over_growth": float(np.sqrt(np.mean(dh**2)) / growth) if growth else 0.0,
        "overlap_max": float(dh.max() / scale) if len(dh) else 0.0,
    }


def table(n: int, states: dict[str, np.ndarray], x0: np.ndarray, r: np.ndarray) -> str:
    """The markdown table of every pair of states."""
    rows = [
        "| a vs b | raw RMS | raw median / max (R) | recoil: angle, shift (R) | after it, 95 %: "
        "median / p90 (R) | contacts a / b (new; lost) | in one only | common overlaps: RMS "
        "diff / RMS growth |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for x, y in itertools.combinations(states, 2):
        c = compare(states[x], states[y], x0, r)
        rows.append(
            f"| {x} vs {y} | {100 * c['raw']['rms_over_displacement']:.1f} % | "
            f"{c['raw']['median']:.2e} / {c['raw']['max']:.2f} | "
            f"{c['recoil_angle']:.1e} rad, {c['recoil_shift']:.1e} | "
            f"{c['aligned']['median']:.1e} / {c['aligned']['p90']:.1e} | "
            f"{c['contacts'][0]} / {c['contacts'][1]} ({c['new'][0]} / {c['new'][1]}; "
            f"{c['lost'][0]} / {c['lost'][1]}) | {c['in_one_only']} | "
            f"{100 * c['overlap_rms_over_growth']:.2f} % |"
        )
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--n", type=int, required=True, help="the layer's number of discs")
    ap.add_argument("--seed", type=int, default=1, help="its packing seed (bench_scaling's)")
    ap.add_argument("--positions", type=Path, required=True, help="bench_scaling's DIR")
    ap.add_argument("--cases", required=True, help="comma-separated case names")
    ap.add_argument("--output", type=Path, help="also write the table here")
    args = ap.parse_args(argv)
    x0, r = bench_scaling.packing(args.n, args.seed)
    states = {}
    for case in args.cases.split(","):
        found = sorted(args.positions.glob(f"n{args.n}_*_{case}.npy"))
        if len(found) != 1:
            sys.exit(f"compare_states: need one file n{args.n}_*_{case}.npy in {args.positions}")
        states[case] = np.load(found[0])
    text = table(args.n, states, x0, r)
    print(text)
    if args.output:
        args.output.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
