"""A disk cache of the code generated for closed loops, shared between processes.

Generating the code of a closed loop (symbolic derivatives, common subexpressions, Python
source) takes seconds; :meth:`ClosedLoop.compile` stores what it generated (the compiled
spec: generated sources and the symbolic tables the model needs) under a key made from the
*content* of the equations it compiled (every expression, symbol and unit, in sympy's exact
``srepr``), the compile options, and the versions of lgraph (with a hash of the source files
of the code generator), sympy and Python. Another process that builds the same closed loop
loads it in a fraction of a second; any change of the diagram, a parameter's name, an option
or lgraph itself gives another key.

Security: the entries are pickles, and loading a pickle can run code, so they are kept only in
a folder private to the user, ``$LGRAPH_CACHE_DIR/closedloop`` (default
``~/.cache/lgraph/closedloop``), created with mode 0700 and files 0600, reached and read only
through checked descriptors and authenticated with the user's cache key
(:mod:`lgraph.cachedir`, ``docs/security.md``). A folder that fails the check is not used
(nothing is loaded or stored; a warning is given once), and an entry that is not the user's
own, not private, not authenticated or cannot be loaded is ignored and replaced. Set
``LGRAPH_CLOSEDLOOP_CACHE=0`` to switch the cache off, or pass ``cache=False`` to ``compile``;
deleting the folder is always safe.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import platform
from pathlib import Path

import sympy as sp

from lgraph import cachedir
from lgraph import memo as store
from lgraph.equations.state_equations import StateEquations
from lgraph.numerics.compile import _spec_cache, spec_key
from lgraph.numerics.spec import Spec
from lgraph.version import __version__

__all__ = ["ENV", "cache_folder", "clear", "key", "load_spec", "store_spec"]

#: ``LGRAPH_CLOSEDLOOP_CACHE=0`` switches the cache off.
ENV = "LGRAPH_CLOSEDLOOP_CACHE"


def cache_folder() -> Path:
    """``$LGRAPH_CACHE_DIR/closedloop`` (default ``~/.cache/lgraph/closedloop``)."""
    return cachedir.folder("closedloop")


def _enabled() -> bool:
    return store.enabled()


@functools.cache
def _fingerprint() -> str:
    """Versions and the source of everything that shapes a compiled spec."""
    h = hashlib.sha256()
    h.update(f"{__version__} {sp.__version__} {platform.python_version()}".encode())
    root = Path(__file__).resolve().parent.parent  # the lgraph package
    files = [*sorted((root / "numerics").glob("*.py")), *sorted((root / "equations").glob("*.py")),
             root / "expressions" / "functions.py"]
    for f in files:
        h.update(str(f.relative_to(root)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def key(eqs: StateEquations, *, regularize: bool, transition: float | None) -> str:
    """The cache key of compiling ``eqs`` with these options."""
    h = hashlib.sha256(_fingerprint().encode())

    def put(*items):
        for it in items:
            h.update(sp.srepr(it).encode() if isinstance(it, sp.Basic) else repr(it).encode())
            h.update(b"\0")

    put(eqs.name, bool(regularize), float(transition) if regularize else None)
    for s in eqs.states:
        put(s.symbol, s.element, s.variable, s.domain, s.unit)
    for e in eqs.rhs:
        put(e)
    put(tuple(eqs.inputs), tuple(sorted(eqs.input_derivatives.items(), key=str)),
        tuple(eqs.parameters), eqs.time)
    for b in eqs.algebraic:
        put(tuple(b.unknowns), tuple(b.residuals), tuple(b.elements))
    for o in eqs.outputs:
        put(o.symbol, o.element, o.variable, o.port, o.expr, o.unit)
    for d in eqs.definitions:
        put(d.symbol, d.expr)
    for c in eqs.constraints:
        put(repr(c))
    return h.hexdigest()[:32]


def _folder() -> cachedir.Folder | None:
    return cachedir.open_folder("closedloop", "closed-loop cache")


def _spec_key(eqs: StateEquations, regularize: bool, transition: float | None) -> tuple:
    # the key under which lgraph.numerics.compile keeps specs on the equations object
    return spec_key(eqs, regularize=regularize, transition=transition)


def load_spec(eqs: StateEquations, *, regularize: bool, transition: float) -> bool:
    """Attach the cached spec of ``eqs`` (if any) so that compiling it reuses the code;
    True on a hit."""
    if not _enabled():
        return False
    cache = _spec_cache(eqs)
    sk = _spec_key(eqs, regularize, transition)
    if sk in cache:
        return True
    folder = _folder()
    if folder is None:
        return False
    k = key(eqs, regularize=regularize, transition=transition)
    with folder:
        spec = store.read(folder, f"{k}.pickle", k)  # authenticated, through the checked fd
    if not isinstance(spec, Spec):
        return False
    cache[sk] = dataclasses.replace(spec, equations=eqs)  # the caller's equations object
    eqs.__dict__["_lgraph_closedloop_cached"] = True
    return True


def store_spec(eqs: StateEquations, *, regularize: bool, transition: float) -> None:
    """Write the spec compiled for ``eqs`` to the cache (unless it came from there)."""
    if not _enabled() or eqs.__dict__.get("_lgraph_closedloop_cached"):
        return
    spec = _spec_cache(eqs).get(_spec_key(eqs, regularize, transition))
    folder = _folder() if spec is not None else None
    if folder is None:
        return
    k = key(eqs, regularize=regularize, transition=transition)
    with folder:
        store.write(folder, f"{k}.pickle", k, spec)
    eqs.__dict__["_lgraph_closedloop_cached"] = True


def clear() -> int:
    """Delete every cached closed loop; returns how many entries were removed."""
    if not cache_folder().is_dir():
        return 0
    folder = _folder()
    if folder is None:
        return 0
    with folder:
        return sum(folder.remove(n) for n in folder.names() if n.endswith(".pickle"))

