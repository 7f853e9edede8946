"""What both dump readers share: the file check, the restart rule and the truncation warning."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from sinternet.errors import UserError


class TruncatedFrameWarning(UserWarning):
    """The last frame of a dump is incomplete (the run was killed while writing); it is skipped."""


def check_dump_file(path: Path, what: str) -> None:
    """Raise a one-line error if the dump ``path`` is missing or empty.

    Parameters
    ----------
    path : Path
        The dump file.
    what : str
        What the file is (``"atom dump"``, ``"contact dump"``), for the message.

    Raises
    ------
    UserError
        If the file does not exist or has zero bytes.
    """
    if not path.is_file():
        raise UserError(f"{what} not found: {path}")
    if path.stat().st_size == 0:
        raise UserError(f"{what} is empty: {path}")


def keep_last_of_step(frames: Iterator, path: Path) -> Iterator:
    """Yield frames, keeping the later of two consecutive frames with the same step.

    A restarted run appends to its dumps and writes its first step again, so the later copy
    is the one that continues the run.

    Parameters
    ----------
    frames : iterator
        Frames with a ``step`` attribute, in file order.
    path : Path
        The dump they come from (named in the error).

    Raises
    ------
    UserError
        If a timestep goes backwards.
    """
    prev = None
    for fr in frames:
        if prev is not None:
            if fr.step == prev.step:
                prev = fr  # a restart rewrote this step: the later one wins
                continue
            if fr.step < prev.step:
                raise UserError(
                    f"{path.name}: timestep goes backwards from {prev.step} to {fr.step}"
                )
            yield prev
        prev = fr
    if prev is not None:
        yield prev
