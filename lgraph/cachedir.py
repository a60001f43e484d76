"""The one place that decides where lgraph's disk caches live, and whether a folder is safe.

Every disk cache of lgraph (numba modules, closed-loop code, the derived-data memo) is a
subfolder of one root:

- ``$LGRAPH_CACHE_DIR`` when set (and not blank);
- else ``$XDG_CACHE_HOME/lgraph`` when ``XDG_CACHE_HOME`` is set to an absolute path (the
  XDG base directory specification ignores a relative one);
- else ``~/.cache/lgraph``.

Cache entries are code or pickles, and loading either can run code, so a folder is used only
when it is private to the user (:func:`private`): created with mode 0700, owned by the user,
writable by nobody else (see ``docs/security.md``).

Examples
--------
>>> import os
>>> old = os.environ.pop("LGRAPH_CACHE_DIR", None)
>>> os.environ["XDG_CACHE_HOME"] = "/tmp/xdg-example"
>>> str(folder("numba"))
'/tmp/xdg-example/lgraph/numba'
>>> del os.environ["XDG_CACHE_HOME"]
>>> if old is not None:
...     os.environ["LGRAPH_CACHE_DIR"] = old
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

__all__ = ["ENV", "folder", "private", "root"]

#: The environment variable that moves every cache.
ENV = "LGRAPH_CACHE_DIR"

_WARNED: set[str] = set()


def root() -> Path:
    """The root of lgraph's caches (see the module)."""
    env = os.environ.get(ENV, "").strip()
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME", "").strip()
    if xdg and Path(xdg).is_absolute():
        return Path(xdg) / "lgraph"
    return Path.home() / ".cache" / "lgraph"


def folder(kind: str) -> Path:
    """``root() / kind``: the folder of one cache (``"numba"``, ``"closedloop"``, ...)."""
    return root() / kind


def private(path: Path, what: str = "cache") -> bool:
    """Create ``path`` (mode 0700) or make it private; False, with one warning per folder,
    if it is not safe to load code from it (owned by someone else, or writable by others and
    not ours to fix). ``what`` names the cache in the warning.

    Raises
    ------
    OSError
        If the folder cannot be created.
    """
    path.mkdir(mode=0o700, parents=True, exist_ok=True)
    st = path.stat()
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        return _unsafe(path, what, "it is owned by another user")
    if st.st_mode & 0o077:
        try:
            os.chmod(path, 0o700)
        except OSError:
            return _unsafe(path, what, "it is readable or writable by others")
    return True


def _unsafe(path: Path, what: str, why: str) -> bool:
    if str(path) not in _WARNED:
        _WARNED.add(str(path))
        warnings.warn(f"lgraph: not using the {what} {str(path)!r}: {why}; set {ENV} to a "
                      "folder only you can write (working without the cache)",
                      RuntimeWarning, stacklevel=3)
    return False
