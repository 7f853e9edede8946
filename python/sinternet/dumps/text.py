"""Dumps as text: opening (``.gz`` too), float64 frames and cutting a dump back to a step.

MDAnalysis keeps positions in float32; where that is too coarse (comparing a dense re-run with
its run to 1e-7 R, :mod:`sinternet.refine`), :func:`read_text_frames` parses any dump as text in
float64.  :func:`truncate_dump` is what a resumed run uses to drop the frames it writes again.
"""

from __future__ import annotations

import gzip
import io
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import numpy as np


def open_text(path: str | Path) -> IO[str]:
    """Open a dump for reading as text, decompressing ``.gz`` transparently."""
    path = Path(path)
    if path.suffix == ".gz":
        return io.TextIOWrapper(gzip.open(path, "rb"), encoding="ascii", newline="\n")
    return open(path, encoding="ascii", newline="\n")


@dataclass
class TextFrame:
    """One frame of a dump parsed as text in float64 (:func:`read_text_frames`)."""

    step: int
    time: float | None
    columns: list[str]
    data: np.ndarray

    def col(self, name: str) -> np.ndarray:
        """The column ``name`` of every row (a view into :attr:`data`)."""
        return self.data[:, self.columns.index(name)]


def read_text_frames(
    path: str | os.PathLike,
    keep: Callable[[int, float | None], bool] = lambda s, t: True,
    stop_after: int | None = None,
) -> list[TextFrame]:
    """Frames of a per-atom or local dump (``.gz`` too) for which ``keep(step, time)`` holds.

    A frame repeated with the same step keeps the later copy; reading stops after the first
    frame with a step above ``stop_after``.
    """
    frames: dict[int, TextFrame] = {}
    with open_text(Path(path)) as fh:
        pending_time = None
        while True:
            line = fh.readline()
            if not line:
                break
            if line.startswith("ITEM: TIME") and not line.startswith("ITEM: TIMESTEP"):
                pending_time = float(fh.readline())
                continue
            if not line.startswith("ITEM: TIMESTEP"):
                continue
            step = int(fh.readline())
            fh.readline()
            n = int(fh.readline())
            for _ in range(5):  # ITEM: BOX BOUNDS, its 3 lines, ITEM: ATOMS/ENTRIES ...
                header = fh.readline()
            cols = header.split()[2:]
            rows = [fh.readline() for _ in range(n)]
            t, pending_time = pending_time, None
            if stop_after is not None and step > stop_after:
                break
            if keep(step, t):
                data = np.loadtxt(rows, ndmin=2) if n else np.zeros((0, len(cols)))
                frames[step] = TextFrame(step, t, cols, data.reshape(n, len(cols)))
    return [frames[s] for s in sorted(frames)]


def truncate_dump(path: Path, step: int) -> int:
    """Cut a LAMMPS dump (per-atom or local, with or without ``ITEM: TIME``) before ``step``.

    Frames of timestep >= ``step`` are removed (the resumed run writes them again).  Returns
    the number of frames kept.
    """
    if not path.exists():
        return 0
    kept = 0
    cut = None
    frame_start = 0  # offset where the current frame starts (its ITEM: TIME, if any)
    with path.open("rb") as fh:
        offset = 0
        pending_time = None  # offset of an "ITEM: TIME" line that opens the next frame
        expect = None
        for line in fh:
            if expect == "time":
                expect = None
            elif expect == "step":
                expect = None
                if int(line.split()[0]) >= step:
                    cut = frame_start
                    break
                kept += 1
            elif line.startswith(b"ITEM: TIME") and not line.startswith(b"ITEM: TIMESTEP"):
                pending_time = offset
                expect = "time"
            elif line.startswith(b"ITEM: TIMESTEP"):
                frame_start = pending_time if pending_time is not None else offset
                pending_time = None
                expect = "step"
            offset += len(line)
    if cut is not None:
        with path.open("r+b") as fh:
            fh.truncate(cut)
    return kept
