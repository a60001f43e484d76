"""The numba backend: the right-hand side compiled to machine code (optional extra ``fast``).

``compile(equations, parameters, backend="numba")`` makes :func:`simulate` evaluate the
right-hand side with a numba-compiled version of the generated code, compiled at the first
simulation of the model (the numba flavour in :mod:`lgraph.numerics.codegen`: parameters,
hoisted constants and warm starts are arrays, results go into an output array, and where the
Python code would call a fallback solver or report a non-finite value the compiled code
returns a status). A nonzero status hands that one call to
the Python code, which runs the bracketing fallback or raises the usual error, so
results and messages are those of the Python backend. The analytic Jacobian the integrators
call is compiled the same way (:func:`jit_jac`: on the servo's closed loops it cost as much as
all right-hand-side calls together when it ran as Python); the output grid and steady states
stay in Python (they are called far less often). A model compiled sparse (the linear split)
has a numba flavour of its own, the matrices as data and the remainder in this flavour
(:mod:`lgraph.numerics.jit_split`), compiled and cached here the same way.

The generated source is written once to ``$LGRAPH_CACHE_DIR`` (default ``~/.cache/lgraph``;
an empty value means the default) under a name made from its hash, so numba's on-disk cache
turns the compile time (seconds for a servo model) into a load time (a fraction of a second)
in later processes.

The cache must be private to the user: numba's cache files are pickles, and whoever can write
them can run code in the process that loads them. lgraph reaches the folder by a descriptor-
relative walk that refuses a chain another user can write (:mod:`lgraph.cachedir`), creates it
with mode 0700 (and its files 0600), makes a folder it owns private, reads the generated module
back through the checked descriptor and executes that text (no import by path:
:func:`_load_checked`), and does not use a folder that fails the walk or cannot be written (it
then compiles in memory, without a disk cache, and warns once). Cache files that cannot be
loaded (corrupted, truncated) are deleted and the function is compiled again.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import math
import os
import sys
import threading
import types
from pathlib import Path
from typing import Any

import numpy as np

from lgraph import cachedir
from lgraph.numerics import printer, roots
from lgraph.numerics.codegen import MAXIT, RRES, RTOL
from lgraph.numerics.errors import CompileError
from lgraph.progress import slow

__all__ = ["ENV", "auto_backend", "available", "cache_dir", "jit_jac", "jit_jac_or_none",
           "jit_rhs", "missing", "namespace"]

#: Environment variable that fixes what ``backend="auto"`` means ("python" or "numba").
ENV = "LGRAPH_BACKEND"

_REGISTERED = False
_LOCK = threading.Lock()


def available() -> bool:
    """True if numba is installed (cheap: it is imported only when a model is compiled; a
    numba that fails to import then raises a CompileError, and ``"auto"`` uses Python)."""
    return importlib.util.find_spec("numba") is not None


def missing() -> CompileError:
    """The error for backend "numba" without numba."""
    return CompileError(
        "backend='numba' needs numba: pip install 'lgraph-dynamics[fast]' (or numba), or use "
        "backend='python'"
    )


def auto_backend() -> str:
    """What ``backend="auto"`` resolves to: ``$LGRAPH_BACKEND`` if set, else ``"python"``.

    Chosen by expected cost. numba's right-hand side is about 1.5 times faster on the servo,
    but using it costs about 1 s to import numba and 1-2 s to load a cached compilation (about
    10 s to compile one), measured on a shared 2-core machine: the 10-state servo simulated
    for 0.5 s took 1.8 s in Python, 4.0 s with numba from its cache and 13.6 s with a cold
    cache; 10 s simulated, 2.4 s against 3.5 s; the 80-state water-hammer line 8.7 s against
    12.4 s. A single run of a model of this size never repays the fixed cost, so numba is
    used when asked for: ``backend="numba"`` (sweeps, long or repeated runs) or
    ``LGRAPH_BACKEND=numba``.

    Examples
    --------
    >>> auto_backend() in ("python", "numba")
    True
    """
    env = os.environ.get(ENV, "").strip().lower()
    if env:
        if env not in ("python", "numba"):
            raise CompileError(f"{ENV}={env!r}: use 'python' or 'numba' (or unset it)")
        return env
    return "python"


def cache_dir() -> Path:
    """Where generated modules and numba's cache live (:func:`lgraph.cachedir.folder`
    ``("numba")``: ``$LGRAPH_CACHE_DIR/numba``, else under ``$XDG_CACHE_HOME`` or
    ``~/.cache/lgraph``)."""
    return cachedir.folder("numba")


def _lsolve_jit(a, b):
    """Solve the small dense system ``a x = b`` (lists) by Gaussian elimination with partial
    pivoting; a singular matrix gives NaN, so the Newton loop fails and Python takes over."""
    n = len(b)
    m = np.empty((n, n + 1))
    for i in range(n):
        for j in range(n):
            m[i, j] = a[i][j]
        m[i, n] = b[i]
    for k in range(n):
        p = k
        for i in range(k + 1, n):
            if abs(m[i, k]) > abs(m[p, k]):
                p = i
        if m[p, k] == 0.0:
            return np.full(n, np.nan)
        if p != k:
            for j in range(n + 1):
                m[k, j], m[p, j] = m[p, j], m[k, j]
        for i in range(k + 1, n):
            f = m[i, k] / m[k, k]
            for j in range(k, n + 1):
                m[i, j] -= f * m[k, j]
    x = np.empty(n)
    for i in range(n - 1, -1, -1):
        acc = m[i, n]
        for j in range(i + 1, n):
            acc -= m[i, j] * x[j]
        x[i] = acc / m[i, i]
    return x


def _lsolve_m_jit(a, m):
    """Solve ``a X = m`` (nested lists, ``m`` n x k) and return ``X`` flattened row-major;
    NaN where ``a`` is singular (the finite check hands the call to Python)."""
    n = len(a)
    k = len(m[0])
    x = np.empty(n * k)
    col = np.empty(n)
    for j in range(k):
        for i in range(n):
            col[i] = m[i][j]
        s = _lsolve_jit(a, col)
        for i in range(n):
            x[i * k + j] = s[i]
    return x


def namespace() -> dict[str, Any]:
    """Globals of a generated numba module: math functions, helpers that numba compiles when
    they are called from compiled code, and the Newton constants."""
    global _REGISTERED
    from numba.extending import register_jitable

    if not _REGISTERED:
        for fn in (printer._sign, printer._heaviside, printer._ssqrt, printer._ssq, printer._rss,
                   printer._rss_slope, roots._phi, roots._kink_signs, roots._one_law,
                   roots.two_root, _lsolve_jit, _lsolve_m_jit, printer._ranged,
                   *printer.INLINE_AS_CALLS.values(), *printer.CHECKED.values()):
            register_jitable(fn)
        _REGISTERED = True
    ns = dict(printer.runtime_helpers())
    ns.update(printer.INLINE_AS_CALLS)
    ns.update(_two_root=roots.two_root, _lsolve=_lsolve_jit, _lsolve_m=_lsolve_m_jit, _RRES=RRES,
              _RTOL=RTOL, _nan=math.nan, _inf=math.inf)
    ns.update(printer.CHECKED)
    return ns


_HEADER = (
    "# generated by lgraph (numba flavour of a model's right-hand side); safe to delete\n"
    "# helpers and versions: {fingerprint}\n"
    "from lgraph.numerics.jit import namespace as _namespace\n"
    "globals().update(_namespace())\n\n"
)


@functools.cache
def _fingerprint() -> str:
    """Hash of everything a compiled module depends on besides its own text: numba freezes
    the helpers it calls and the globals it reads, and its cache does not see their changes."""
    import numba

    from lgraph.numerics import codegen, steps, warmcode
    from lgraph.numerics.flavours import base, numba_jit

    h = hashlib.sha256()
    for mod in (printer, roots, codegen, steps, base, numba_jit, warmcode,
                sys.modules[__name__]):
        h.update(Path(mod.__file__).read_bytes())
    h.update(f"{numba.__version__} {RRES} {RTOL} {MAXIT}".encode())
    return h.hexdigest()[:16]


def _load(source: str, name: str):
    """The generated source as a module whose file is in the cache folder (numba caches only
    functions that live in files), or an in-memory module (no disk cache) where the cache
    cannot be used; returns ``(module, in_file)``."""
    text = _HEADER.format(fingerprint=_fingerprint()) + source
    digest = hashlib.sha256(text.encode()).hexdigest()[:24]
    mod_name = f"lgraph_jit_{digest}"
    module = _load_checked(text, mod_name)
    if module is not None:
        return module, True
    module = types.ModuleType(mod_name)
    exec(compile(text, f"<lgraph jit {name}>", "exec"), module.__dict__)
    return module, False


def _load_checked(text: str, mod_name: str):
    """Put ``text`` at ``<numba cache>/<mod_name>.py`` and execute it as a module, or None.

    The folder chain is walked and checked (:func:`lgraph.cachedir.open_folder`), the file is
    read back through the checked descriptor and must hold exactly ``text``, and the module is
    executed from that text (compiled with the checked path as its file name, so numba finds
    its cache next to it): nothing is imported by path. numba then reads and writes its own
    cache files in ``__pycache__`` by path; that folder was checked to be the user's own
    (0700) in a chain no other user can write, entries of this module planted while it was
    not private are deleted, and a folder numba could not write (it would cache elsewhere)
    is not used."""
    folder = cachedir.open_folder("numba", "numba cache")
    if folder is None:
        return None
    data = text.encode()
    with folder:
        pycache = folder.sub("__pycache__")
        if pycache is None:
            return None
        with pycache:
            if not pycache.writable():
                return None
            pycache.sweep(mod_name + ".")
        fname = f"{mod_name}.py"
        if folder.read(fname) != data:
            # unique temporary file, then an atomic rename: threads and processes see the
            # old or the whole new file
            if not folder.write(fname, data) or folder.read(fname) != data:
                return None
        path = str(folder.path / fname)
    module = types.ModuleType(mod_name)
    module.__file__ = path
    sys.modules[mod_name] = module
    exec(compile(text, path, "exec"), module.__dict__)
    return module


def _drop_entries(prefix: str) -> None:
    """Delete numba's cache entries starting with ``prefix``, through the checked folders."""
    folder = cachedir.open_folder("numba", "numba cache")
    if folder is None:
        return
    with folder:
        pycache = folder.sub("__pycache__")
    if pycache is None:
        return
    with pycache:
        for name in pycache.names():
            if name.startswith(prefix):
                pycache.remove(name)


def jit_rhs(spec):
    """The numba-compiled ``rhs(t, x, u, P, K, W, F) -> status`` of a model spec (cached;
    one compilation per spec even when threads ask at once; a failure is remembered)."""
    return _cached(spec, "rhs")


def jit_jac(spec):
    """The numba-compiled Jacobian ``jac(t, x, u, P, K, W, J) -> status`` of a model spec
    (``J`` a C-contiguous n x n float64 array, filled with ``dx'/dx``; a nonzero status hands
    the call to the Python Jacobian); cached like :func:`jit_rhs`. A split model's kernels
    take its matrices too (:mod:`lgraph.numerics.jit_split`)."""
    return _cached(spec, "jac")


def jit_jac_or_none(spec):
    """:func:`jit_jac`, or None with a warning (once per spec) where numba cannot compile
    the Jacobian: the right-hand side stays compiled and the Python Jacobian is used."""
    try:
        return jit_jac(spec)
    except CompileError as exc:
        if not spec.cache.get("jit_jac_warned"):
            spec.cache["jit_jac_warned"] = True
            import warnings

            warnings.warn(f"{exc}; {spec.name!r} uses the Python Jacobian", RuntimeWarning,
                          stacklevel=3)
        return None


def _cached(spec, which: str):
    key = f"jit_{which}"
    hit = spec.cache.get(key)
    if hit is None:
        with _LOCK:
            hit = spec.cache.get(key)
            if hit is None:
                try:
                    hit = _compile(spec) if which == "rhs" else _compile(spec, which)
                except CompileError as exc:
                    hit = exc
                spec.cache[key] = hit
    if isinstance(hit, CompileError):
        raise hit
    return hit


@slow(lambda spec, which="rhs": f"compiling the "
      f"{'Jacobian' if which == 'jac' else 'right-hand side'} of {spec.name!r} with numba "
      "(cached on disk afterwards)")
def _compile(spec, which: str = "rhs"):
    if not available():
        raise missing()
    try:
        import numba
    except Exception as exc:  # installed but broken (e.g. built for another NumPy)
        raise CompileError(f"numba is installed but does not import ({exc}); use "
                           "backend='python' or repair the installation") from exc

    loaded = spec.cache.get("jit_module")
    if loaded is None:
        loaded = spec.cache["jit_module"] = _load(spec.jit_source, spec.name)
    module, in_file = loaded
    fn_py = getattr(module, which, None)
    if fn_py is None:  # pragma: no cover - every model has both
        raise CompileError(f"{spec.name!r} has no numba flavour of {which}")
    if spec.split:  # the kernels of a split model take its matrices as arrays
        from lgraph.numerics.jit_split import signature

        sig = signature(numba, which)
    else:
        any_ = numba.float64[:]  # states, inputs may be strided (scipy's numerical Jacobian)
        vec = numba.float64[::1]
        out = numba.float64[:, ::1] if which == "jac" else vec
        sig = numba.int64(numba.float64, any_, any_, vec, vec, vec, out)
    try:
        try:
            fn = numba.njit(sig, cache=in_file, error_model="python")(fn_py)
        except Exception:
            if not in_file:
                raise
            # a cache entry that cannot be loaded (corrupted, truncated, foreign): drop this
            # function's entries and compile afresh
            _drop_entries(f"{module.__name__}.{which}-")
            fn = numba.njit(sig, cache=True, error_model="python")(fn_py)
    except Exception as exc:  # pragma: no cover - depends on numba's coverage of the code
        what = "Jacobian" if which == "jac" else "right-hand side"
        raise CompileError(
            f"numba cannot compile the {what} of {spec.name!r}: {exc}; "
            "use backend='python'"
        ) from exc
    return fn
