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

from pathlib import Path

from lgraph.errors import LGraphError

__all__ = ["LIMITS", "CLIError", "check_points", "writable", "write_text"]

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


def write_text(path: str, text: str, option: str) -> None:
    """Write ``text`` to ``path`` (UTF-8); an OS error becomes a :class:`CLIError` naming the
    option and the reason."""
    try:
        with open(path, "w", encoding="utf-8") as f:
            f.write(text)
    except OSError as exc:
        raise CLIError(f"{option} {path!r}: cannot write: {exc.strerror}") from None
