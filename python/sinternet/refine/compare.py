"""How well the dense frames of a re-run window reproduce the coarse frames inside it."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sinternet.dumps import TextFrame, read_text_frames
from sinternet.geometry import contact_keys


def _contact_table(fr: TextFrame) -> tuple[np.ndarray, np.ndarray]:
    """Sorted (min id, max id) keys and N_s of a local-dump frame."""
    a, b = fr.col("id1").astype(np.int64), fr.col("id2").astype(np.int64)
    key = contact_keys(a, b, 1 << 32)  # one base for every frame, so keys compare across frames
    order = np.argsort(key)
    return key[order], fr.col("N_s")[order]


def compare_with_coarse(
    run_dir: str | os.PathLike,
    window_dir: str | os.PathLike,
    window_steps: tuple[int, int],
    start_step: int | None = None,
    mode: str = "step",
) -> dict[str, Any]:
    """How well the dense frames of a window reproduce the coarse frames inside it.

    Both dumps are read as text in float64.  Every coarse frame of the run with
    ``s0 <= step <= s1`` is compared with

    * ``mode="step"`` (fixed dt): the dense frame of the same step;
    * ``mode="time"`` (adaptive steps, which differ between the runs): the dense frames linearly
      interpolated to the coarse frame's time (positions, ``N_s`` of the contacts present in both
      bracketing frames; the nearest frame outside the dense range).

    A dense frame at ``start_step`` (the restart step) carries the net forces ``f`` of LAMMPS's
    setup after ``read_restart`` (evaluated with full-step velocities where the run used
    half-step ones), so its ``df`` is reported as ``df_start`` and left out of the maximum
    ``df``; its positions and ``N_s`` (``compute pair/local`` uses the full-step velocities in
    both runs) are the run's.

    Returns
    -------
    dict
        ``frames``: per coarse frame ``step``, ``time``, ``dense_step`` / ``dense_time`` (the
        nearest dense frame), ``dx_R`` (largest position difference over the mean radius),
        ``dx_window`` (the same over the largest displacement of a particle across the window),
        ``dN`` (largest ``|Delta N_s|`` of the common contacts over the coarse ``<|N_s|>``),
        ``df`` (largest ``|Delta f|`` of the atoms over their mean ``|f|``; step mode only),
        ``same_contacts``, ``at_start``; the maxima ``dx_R``, ``dx_window``, ``dN``, ``df``
        (these two without the frame at the restart step, which is ``dN_start`` /
        ``df_start``), ``dt`` (largest time offset to the nearest dense frame),
        ``same_contacts`` (all frames); and ``mode``.
    """
    from sinternet.dumps import find_dumps

    run_dir, wdir = Path(run_dir), Path(window_dir)
    s0, s1 = int(window_steps[0]), int(window_steps[1])
    ra, rc = find_dumps(run_dir)
    wa, wc = find_dumps(wdir)
    in_win = lambda s, t: s0 <= s <= s1  # noqa: E731
    ca = read_text_frames(ra, in_win, stop_after=s1)
    cc = {f.step: f for f in read_text_frames(rc, in_win, stop_after=s1)}
    da = read_text_frames(wa)
    dc = {f.step: f for f in read_text_frames(wc)}
    if not ca or not da:
        return {
            "frames": [],
            "dx_R": math.nan,
            "dx_window": math.nan,
            "dN": math.nan,
            "dN_start": math.nan,
            "df": math.nan,
            "df_start": math.nan,
            "dt": math.nan,
            "same_contacts": False,
            "mode": mode,
        }
    dense = _DenseFrames(da, dc)
    rmean = float(np.mean(ca[0].col("radius")))
    x_first, x_last = _by_id(ca[0], ("x", "y")), _by_id(ca[-1], ("x", "y"))
    moved = float(np.max(np.linalg.norm(x_last - x_first, axis=1))) if len(ca) > 1 else 0.0
    rows = []
    for f in ca:
        t = cc[f.step].time if f.step in cc else None
        bracket = dense.bracket(f.step, t, mode)
        if bracket is None:
            continue
        rows.append(_compare_frame(f, cc.get(f.step), t, dense, bracket, rmean, moved, start_step))
    return _summary(rows, mode)


def _by_id(fr: TextFrame, names: Sequence[str]) -> np.ndarray:
    """Columns ``names`` of a per-atom frame, rows sorted by atom id."""
    order = np.argsort(fr.col("id"))
    return fr.data[order][:, [fr.columns.index(n) for n in names]]


class _DenseFrames:
    """The dense frames of a window: per-atom frames in order, local frames by step.

    Parameters
    ----------
    atoms : list of TextFrame
        Per-atom frames of the window, by increasing step.
    contacts : dict
        Local-dump frames of the window by step (their ``time`` dates the per-atom frames).
    """

    def __init__(self, atoms: list[TextFrame], contacts: dict[int, TextFrame]) -> None:
        self.atoms = atoms
        self.contacts = contacts
        self.time = np.array(
            [
                contacts[f.step].time
                if f.step in contacts and contacts[f.step].time is not None
                else math.nan
                for f in atoms
            ]
        )
        self.by_step = {f.step: q for q, f in enumerate(atoms)}

    def bracket(self, step: int, t: float | None, mode: str) -> tuple[int, int, float] | None:
        """Dense frames ``q0, q1`` and weight ``w`` of ``q1`` to compare a coarse frame with.

        ``mode="step"`` (or no coarse time) takes the dense frame of the same step; ``"time"``
        the two dense frames around ``t`` (the nearest one outside the dense range).  ``None``
        when there is nothing to compare with.
        """
        if mode == "step" or t is None:
            if step not in self.by_step:
                return None
            q = self.by_step[step]
            return q, q, 0.0
        dense_t = self.time
        if not np.isfinite(dense_t).any():
            return None
        q1 = int(np.searchsorted(dense_t, t))
        if q1 <= 0 or q1 >= len(self.atoms):
            q = min(max(q1, 0), len(self.atoms) - 1)
            return q, q, 0.0
        q0 = q1 - 1
        span = dense_t[q1] - dense_t[q0]
        return q0, q1, float((t - dense_t[q0]) / span) if span > 0 else 0.0

    def contacts_at(self, q: int) -> tuple[np.ndarray, np.ndarray]:
        """Sorted contact keys and ``N_s`` of dense frame ``q`` (empty without a local frame)."""
        step = self.atoms[q].step
        if step in self.contacts:
            return _contact_table(self.contacts[step])
        return np.zeros(0, np.int64), np.zeros(0)


def _compare_frame(
    f: TextFrame,
    fc_local: TextFrame | None,
    t: float | None,
    dense: _DenseFrames,
    bracket: tuple[int, int, float],
    rmean: float,
    moved: float,
    start_step: int | None,
) -> dict[str, Any]:
    """One row of :func:`compare_with_coarse`: a coarse frame against its dense bracket."""
    q0, q1, w = bracket
    da, dense_t = dense.atoms, dense.time
    near = q1 if w >= 0.5 else q0
    x = (1 - w) * _by_id(da[q0], ("x", "y")) + w * _by_id(da[q1], ("x", "y"))
    dx = float(np.max(np.linalg.norm(x - _by_id(f, ("x", "y")), axis=1)))
    row: dict[str, Any] = {
        "step": f.step,
        "time": t,
        "dense_step": da[near].step,
        "dense_time": float(dense_t[near]) if np.isfinite(dense_t[near]) else None,
        "dx_R": dx / rmean,
        "dx_window": dx / moved if moved > 0 else math.nan,
        "at_start": start_step is not None and q0 == q1 and da[q0].step == start_step,
    }
    if q0 == q1:
        fc = _by_id(f, ("fx", "fy"))
        row["df"] = float(
            np.max(np.abs(_by_id(da[q0], ("fx", "fy")) - fc))
            / max(float(np.mean(np.abs(fc))), 1e-300)
        )
    if fc_local is not None:
        k1, n1 = _contact_table(fc_local)
        ka, na = dense.contacts_at(q0)
        kb, nb = dense.contacts_at(q1)
        common, ia, ib = np.intersect1d(ka, kb, return_indices=True)
        n2 = (1 - w) * na[ia] + w * nb[ib]
        both, i1, i2 = np.intersect1d(k1, common, return_indices=True)
        mean = float(np.mean(np.abs(n1))) if len(n1) else math.nan
        row["dN"] = float(np.max(np.abs(n1[i1] - n2[i2])) / mean) if len(both) else math.nan
        row["same_contacts"] = bool(np.array_equal(k1, ka) and np.array_equal(k1, kb))
    return row


def _summary(rows: list[dict[str, Any]], mode: str) -> dict[str, Any]:
    """The maxima over the rows of :func:`compare_with_coarse` (its return value)."""

    def mx(name: str, skip_start: bool = False) -> float:
        vals = [
            r[name]
            for r in rows
            if r.get(name) is not None
            and np.isfinite(r[name])
            and not (skip_start and r["at_start"])
        ]
        return float(max(vals)) if vals else math.nan

    dts = [
        abs(r["dense_time"] - r["time"])
        for r in rows
        if r["time"] is not None and r["dense_time"] is not None
    ]
    starts = [r["df"] for r in rows if r["at_start"] and "df" in r]
    nstarts = [r["dN"] for r in rows if r["at_start"] and "dN" in r]
    # the frame at the restart step is skipped in df and dN: LAMMPS's setup after read_restart
    # computes the forces with the full-step velocities of the restart file, where the run
    # itself had used its half-step ones (the dumped N_s is the applied force)
    return {
        "frames": rows,
        "dx_R": mx("dx_R"),
        "dx_window": mx("dx_window"),
        "dN": mx("dN", skip_start=True),
        "dN_start": nstarts[0] if nstarts else math.nan,
        "df": mx("df", skip_start=True),
        "df_start": starts[0] if starts else math.nan,
        "dt": float(max(dts)) if dts else math.nan,
        "same_contacts": bool(rows) and all(r.get("same_contacts", False) for r in rows),
        "mode": mode,
    }
