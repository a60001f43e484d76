"""A private on-disk memo of derived symbolic data (equations, control laws, closed loops).

Deriving a prebuilt system's equations, generating a controller from them and assembling a
closed loop are deterministic but take seconds of sympy work in every new process.
:func:`remember` keeps the result of such a derivation in ``$LGRAPH_CACHE_DIR/derived``
(default ``~/.cache/lgraph/derived``) under a key made from *content*: a name for what is
derived, the arguments that determine it (names, option values, parameter values, as their
``repr``), the versions of lgraph, sympy and Python, and a hash of every source file of lgraph
and of the packages named in ``sources`` (the components and the prebuilt system). Any change
of an argument or of that code gives another key; nothing is keyed by object identity.

Security: the entries are pickles, and loading a pickle can run code, so they follow the rules
of the other caches (:mod:`lgraph.cachedir`, ``docs/security.md``): the folder is reached by a
descriptor-relative walk that refuses a chain another user can write, it is created with mode
0700 and made private, files are written 0600, a folder that fails the walk is not used (a
warning, nothing loaded or stored), and only bytes read through the checked descriptor of the
user's own private file and authenticated with the user's cache key are unpickled. An entry
that fails this or cannot be loaded is deleted and derived again. Set
``LGRAPH_CLOSEDLOOP_CACHE=0`` to switch it off (with the closed-loop cache); deleting the
folder is always safe.

Pickles of sympy expressions are rebuilt node by node with ``evaluate=False`` (the stored
arguments are already canonical), which makes loading a closed loop 30 times cheaper than
sympy's own unpickling (that re-evaluates every ``Add``, ``Mul``, ``Min``...); the result is the
same expression tree (``srepr`` equal, checked in ``tests/test_blocks_store.py``).
"""

from __future__ import annotations

import functools
import hashlib
import io
import os
import pickle
import platform
from collections.abc import Callable, Iterable
from pathlib import Path
from types import ModuleType
from typing import Any, TypeVar

import sympy as sp

from lgraph import cachedir
from lgraph.version import __version__

__all__ = ["ENV", "dumps", "fingerprint", "loads", "read", "remember", "write"]

#: ``LGRAPH_CLOSEDLOOP_CACHE=0`` switches this cache and the closed-loop cache off.
ENV = "LGRAPH_CLOSEDLOOP_CACHE"

T = TypeVar("T")

#: sympy node types rebuilt with ``evaluate=False``: their arguments are their constructor's
_FAST = (sp.Add, sp.Mul, sp.Pow, sp.Function, sp.Min, sp.Max, sp.core.relational.Relational,
         sp.logic.boolalg.BooleanFunction)


def enabled() -> bool:
    """False when ``$LGRAPH_CLOSEDLOOP_CACHE`` is ``0``, ``no``, ``false`` or ``off``."""
    return os.environ.get(ENV, "1").strip().lower() not in ("0", "no", "false", "off")


def _rebuild(func, args):
    return func(*args, evaluate=False)


class _Pickler(pickle.Pickler):
    def reducer_override(self, obj):
        if isinstance(obj, _FAST) and not obj.is_Atom:
            return (_rebuild, (obj.func, obj.args))
        return NotImplemented


def dumps(obj: Any) -> bytes:
    """Pickle ``obj`` with sympy expressions stored for a fast rebuild (see the module)."""
    buf = io.BytesIO()
    _Pickler(buf, protocol=pickle.HIGHEST_PROTOCOL).dump(obj)
    return buf.getvalue()


def loads(data: bytes) -> Any:
    """Unpickle what :func:`dumps` wrote (trusted data only: see the module's security)."""
    return pickle.loads(data)


def _hash_tree(h, folder: Path) -> None:
    for f in sorted(folder.rglob("*.py")):
        h.update(str(f.relative_to(folder)).encode())
        h.update(f.read_bytes())


def fingerprint(*sources: ModuleType | str | Path) -> str:
    """Versions of lgraph, sympy and Python and a hash of the source of lgraph and of the
    ``sources``: packages or modules (their folder's ``.py`` files) or folders."""
    folders = []
    for src in sources:
        if isinstance(src, ModuleType):
            src = Path(src.__file__).parent
        folders.append(str(Path(src).resolve()))
    return _fingerprint(tuple(folders))


@functools.cache
def _fingerprint(folders: tuple[str, ...]) -> str:
    h = hashlib.sha256(
        f"{__version__} {sp.__version__} {platform.python_version()}".encode())
    _hash_tree(h, Path(__file__).resolve().parent)  # the lgraph package
    for f in folders:
        h.update(b"\0")
        _hash_tree(h, Path(f))
    return h.hexdigest()


def folder(kind: str) -> cachedir.Folder | None:
    """The checked folder ``$LGRAPH_CACHE_DIR/<kind>`` (:func:`lgraph.cachedir.open_folder`;
    close it, or use it in a ``with``), or None, with a warning, if it is not safe to use."""
    return cachedir.open_folder(kind, f"{kind} cache")


def read(where: cachedir.Folder, name: str, key: str) -> Any | None:
    """The object stored in ``where`` at ``name`` under ``key``, or None: absent, not the
    user's own private file, not authenticated by the user's cache key, or not loadable (such
    an entry is deleted). Only the bytes read and authenticated through the checked
    descriptor are unpickled."""
    payload = where.load(name)
    if payload is None:
        return None
    try:
        stored_key, obj = loads(payload)
    except Exception:
        where.remove(name)
        return None
    return obj if stored_key == key else None


def write(where: cachedir.Folder, name: str, key: str, obj: Any) -> bool:
    """Store ``obj`` under ``key`` in ``where`` at ``name`` (mode 0600, atomically,
    authenticated); False if it cannot be pickled or written (a read-only cache warns once)."""
    try:
        data = dumps((key, obj))
    except Exception:
        return False
    return where.store(name, data)


def remember(kind: str, arguments: Iterable[Any], make: Callable[[], T], *,
             sources: Iterable[ModuleType | str | Path] = (),
             expect: type | tuple[type, ...] = object) -> T:
    """``make()``, or what an earlier process stored for the same content.

    Parameters
    ----------
    kind : str
        What is derived (``"servo plant"``); part of the key.
    arguments : iterable
        Everything besides the code that determines the result: names, options, parameter
        values; each enters the key as its ``repr`` (so they must be plain values or
        dataclasses of them, never objects whose ``repr`` shows an id).
    make : callable
        Derives the result (a picklable object).
    sources : iterable of modules or folders
        Packages whose source the result depends on besides lgraph's (e.g. the component
        library and the prebuilt system: their folders' ``.py`` files are hashed).
    expect : type or tuple of types
        A loaded object of another type is ignored and derived again.

    Examples
    --------
    >>> import sympy as sp
    >>> x = sp.Symbol("x")
    >>> remember("doctest square", ("x",), lambda: (x + 1) ** 2) == (x + 1) ** 2
    True
    """
    args = tuple(arguments)
    for a in args:
        if " at 0x" in repr(a):
            raise TypeError(f"remember({kind!r}): argument {a!r} is not content (its repr "
                            "shows an object id)")
    if not enabled():
        return make()
    h = hashlib.sha256(fingerprint(*tuple(sources)).encode())
    h.update(repr((kind, args)).encode())
    key = h.hexdigest()[:32]
    name = f"{key}.pickle"
    where = folder("derived")
    if where is None:
        return make()
    with where:
        hit = read(where, name, key)
    if hit is not None and isinstance(hit, expect):
        return hit
    out = make()
    where = folder("derived")  # walked again: make() may take long
    if where is not None:
        with where:
            write(where, name, key, out)
    return out
