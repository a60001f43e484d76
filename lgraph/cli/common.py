"""What every ``lgraph`` command shares: the usage error and the checked output writers.

Each command module (:mod:`lgraph.cli.main`, :mod:`lgraph.cli.sweep`, ...) takes these from
here, so no command module imports another's private names.

Examples
--------
>>> from lgraph.cli.common import CLIError, writable
>>> try:
...     writable("/no/such/folder/out.csv", "--out")
... except CLIError as exc:
...     print(str(exc).split(";")[0])
--out '/no/such/folder/out.csv': folder '/no/such/folder' does not exist
"""

from __future__ import annotations

import errno
from pathlib import Path

from lgraph.errors import LGraphError

__all__ = ["LIMITS", "CLIError", "cannot_write", "check_points", "how_to_fix", "writable",
           "write_text"]

#: Bounds on the work one command may ask for: output times per simulation (``--points``) and
#: the points of one sweep (a grid's product, or ``--samples``).
LIMITS = {"points": 1_000_000, "sweep_points": 1_000_000}


class CLIError(LGraphError):
    """A command-line usage problem (unknown input name, bad NAME=VALUE...)."""


def check_points(points: int) -> None:
    """Refuse a ``--points`` count below 2 or above ``LIMITS["points"]``."""
    if points < 2:
        raise CLIError(f"--points must be at least 2, got {points}")
    if points > LIMITS["points"]:
        raise CLIError(f"--points must be at most {LIMITS['points']} "
                       f"(lgraph.cli.common.LIMITS['points']), got {points}")


def writable(path: str | None, option: str) -> None:
    """Refuse an output path whose folder does not exist before any work is done."""
    if path is None:
        return
    folder = Path(path).parent
    if not folder.is_dir():
        raise CLIError(f"{option} {path!r}: folder {str(folder)!r} does not exist; create it "
                       "or write elsewhere")
    if Path(path).is_dir():
        raise CLIError(f"{option} {path!r} is a folder; give a file name")


#: What to do about an OS error, by its ``errno`` (the user's environment, not lgraph).
_FIXES = {
    errno.EROFS: "the file system is read-only: write to a folder on another one",
    errno.EACCES: "no permission: write to a folder you can write, or change its permissions",
    errno.EPERM: "not permitted: write to a folder you can write",
    errno.ENOSPC: "the disk is full: free space, or write to another disk",
    errno.EDQUOT: "the disk quota is used up: free space, or write to another disk",
    errno.ENOENT: "a folder on the way does not exist: create it, or write elsewhere",
    errno.ENOTDIR: "a part of the path is a file, not a folder: correct the path",
    errno.EISDIR: "it is a folder: give a file name",
    errno.EEXIST: "a file of that name is in the way: remove it, or choose another name",
}


def how_to_fix(exc: OSError) -> str:
    """What the user can do about ``exc`` (an error of the file system or the network)."""
    return _FIXES.get(exc.errno, "check the path and the disk, or write elsewhere")


def cannot_write(option: str, path: str, exc: OSError) -> CLIError:
    """The :class:`CLIError` for an OS error while writing ``path`` (given with ``option``):
    the option, the path, the reason and what to do."""
    return CLIError(f"{option} {path!r}: cannot write: {exc.strerror or exc}; {how_to_fix(exc)}")


def write_text(path: str, text: str, option: str) -> None:
    """Write ``text`` to ``path`` (UTF-8); an OS error becomes a :class:`CLIError` naming the
    option, the reason and the fix."""
    try:
        with open(path, "w", encoding="utf-8") as f:
            f.write(text)
    except OSError as exc:
        raise cannot_write(option, path, exc) from None
