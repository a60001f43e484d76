"""The examples gallery shipped with lgraph (netlists ``*.toml`` and scripts ``*.py``).

The files live in the repository's ``examples/`` folder and are installed as the package data of
``lgraph.examples``, so they are available from any install; ``lgraph example NAME`` writes one
into the current folder.

Examples
--------
>>> from lgraph import gallery
>>> "line_tank" in gallery.names()
True
>>> gallery.text("line_tank").startswith("name = ")
True
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from lgraph.errors import LGraphError

__all__ = ["GalleryError", "describe", "filename", "names", "text", "write"]

_SUFFIXES = (".toml", ".py")


class GalleryError(LGraphError):
    """An unknown example name, or an example that cannot be written."""


def _folder():
    return files("lgraph.examples")


def names() -> list[str]:
    """Names of the shipped examples (file names without suffix), sorted."""
    return sorted(p.name.rsplit(".", 1)[0] for p in _folder().iterdir()
                  if p.name.endswith(_SUFFIXES) and not p.name.startswith("_"))


def filename(name: str) -> str:
    """The file name of example ``name`` (``"line_tank"`` -> ``"line_tank.toml"``).

    Raises
    ------
    GalleryError
        If there is no such example (the message lists the available ones).
    """
    if name in names():  # only a listed name: never a path ('../x', '/etc/x', '__init__')
        for suffix in _SUFFIXES:
            if (_folder() / f"{name}{suffix}").is_file():
                return f"{name}{suffix}"
    raise GalleryError(f"no example {name!r}; available examples: {', '.join(names())}")


def text(name: str) -> str:
    """The source text of example ``name``."""
    return (_folder() / filename(name)).read_text(encoding="utf-8")


def describe(name: str) -> str:
    """A one-line description: the netlist's ``name`` or the script docstring's first line."""
    src = text(name)
    if filename(name).endswith(".toml"):
        import tomllib

        return str(tomllib.loads(src).get("name", name))
    import ast

    doc = ast.get_docstring(ast.parse(src)) or ""
    return doc.strip().splitlines()[0] if doc.strip() else name


def write(name: str, folder: str | Path = ".", *, force: bool = False) -> Path:
    """Write example ``name`` into ``folder`` and return the file's path.

    An existing file with the same content is left as it is; one with other content is only
    replaced with ``force=True`` (so a user's edits are never lost silently).

    Raises
    ------
    GalleryError
        Unknown example, missing folder, a different file already there, or a file that
        cannot be read or written (read-only or full file system, no permission).
    """
    src = text(name)
    dest = Path(folder) / filename(name)
    if not dest.parent.is_dir():
        raise GalleryError(f"cannot write {str(dest)!r}: folder {str(dest.parent)!r} does not "
                           "exist; create it first")
    try:
        if dest.exists() and not force:
            # a file that is not UTF-8 text differs (it cannot be the example)
            if dest.read_text(encoding="utf-8", errors="replace") == src:
                return dest
            raise GalleryError(f"{str(dest)!r} exists and differs from example {name!r}; "
                               "use --force (force=True) to overwrite it")
        dest.write_text(src, encoding="utf-8")
    except OSError as exc:
        raise GalleryError(f"cannot write {str(dest)!r}: {exc.strerror or exc}; write into "
                           "another folder (--out FOLDER) that exists and you can write") from None
    return dest
