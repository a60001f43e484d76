"""Generated C compiled into a shared library and loaded, with a private, authenticated cache.

:func:`shared_library` compiles one C text (with the system C compiler, ``cc`` or ``gcc``)
and loads it with :mod:`ctypes`. A library is machine code, and loading one runs it, so what
is loaded is never a file another user could have written:

- the compiler runs in a fresh private temporary folder (``tempfile.mkdtemp``, mode 0700);
- the library's bytes are kept in the cache folder ``clib`` of :mod:`lgraph.cachedir` (the
  checked, private folder chain) as an authenticated entry (:meth:`lgraph.cachedir.Folder.store`:
  an HMAC with the user's key over its name and bytes); an entry whose code does not match
  is a miss, never loaded, and is replaced;
- the bytes are loaded from an anonymous in-memory file (Linux ``memfd_create``, close on
  exec, opened by its ``/proc/self/fd`` path), else from a fresh private temporary folder,
  deleted after loading. Nothing is loaded from a path in the cache;
- an entry is stored only after it loaded; a cached library the loader refuses (a library it
  links moved or was updated) is deleted and compiled again.

The cache key is the SHA-256 of the text, the compiler's path and its flags: a changed text,
compiler or flag is a new entry. Without a usable cache the library is compiled each time.

Examples
--------
>>> lib = shared_library("int lgx_twice(int a) { return 2 * a; }",  # doctest: +SKIP
...                      what="example")
>>> lib.lgx_twice(21)  # doctest: +SKIP
42
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import threading
from collections.abc import Sequence
from pathlib import Path

from lgraph import cachedir
from lgraph.numerics.errors import CompileError

__all__ = ["FLAGS", "find_compiler", "shared_library"]

#: The flags of every library compiled here (before the libraries it links).
FLAGS = ("-std=c99", "-O2", "-fPIC", "-shared")

_LOCK = threading.Lock()
_LOADED: dict[str, ctypes.CDLL] = {}
_FDS: list[int] = []


def find_compiler(compiler: str | None = "auto") -> str | None:
    """The C compiler to use: ``"auto"`` finds ``cc``, else ``gcc`` on the PATH (a name or a
    path is looked up as given); None: none.

    Examples
    --------
    >>> find_compiler(None) is None
    True
    """
    if compiler is None:
        return None
    if compiler == "auto":
        return shutil.which("cc") or shutil.which("gcc")
    return shutil.which(compiler)


def shared_library(text: str, *, what: str, libraries: Sequence[str] = ()) -> ctypes.CDLL:
    """``text`` compiled into a shared library and loaded (once per process and text; from
    the cache when it holds the library).

    Parameters
    ----------
    text : str
        The C source.
    what : str
        What it is, for error messages (a model's name).
    libraries : sequence of str
        Libraries to link (``"sundials_cvode"`` links ``-lsundials_cvode``).

    Returns
    -------
    ctypes.CDLL

    Raises
    ------
    CompileError
        No C compiler, or the compiler's messages (their first lines) where it fails.
    """
    cc = find_compiler()
    if cc is None:
        raise CompileError(f"no C compiler (cc or gcc) was found on the PATH for {what}; "
                           "install one (Debian: apt install gcc)")
    flags = [*FLAGS, *(f"-l{lib}" for lib in libraries), "-lm"]
    key = hashlib.sha256("\0".join([text, cc, *flags]).encode()).hexdigest()[:32]
    with _LOCK:
        lib = _LOADED.get(key)
        if lib is None:
            data = _cached(key)
            if data is not None:
                try:
                    lib = _load(data, key)
                except OSError:  # e.g. a library it links was moved or updated: build again
                    _drop(key)
            if lib is None:
                data = _compile(text, cc, flags, what)
                try:
                    lib = _load(data, key)
                except OSError as exc:
                    raise CompileError(f"{what} was compiled but cannot be loaded: {exc} (are "
                                       "the libraries it links on the loader's path, "
                                       "LD_LIBRARY_PATH?)") from exc
                _store(key, data)  # only what loaded
            _LOADED[key] = lib
    return lib


def _compile(text: str, cc: str, flags: list[str], what: str) -> bytes:
    with tempfile.TemporaryDirectory(prefix="lgraph-c-") as tmp:
        src, out = Path(tmp) / "model.c", Path(tmp) / "model.so"
        src.write_text(text)
        r = subprocess.run([cc, *flags[:len(FLAGS)], str(src), "-o", str(out),
                            *flags[len(FLAGS):]], capture_output=True, text=True,
                           check=False)
        if r.returncode != 0:
            lines = (r.stderr or r.stdout).strip().splitlines()
            first = next((ln for ln in lines if "error" in ln), lines[0] if lines else "")
            raise CompileError(f"{cc} could not compile {what}: {first.strip()}\n"
                               + "\n".join(lines[:12]))
        return out.read_bytes()


def _cached(key: str) -> bytes | None:
    folder = cachedir.open_folder("clib", "C library cache")
    if folder is None:
        return None
    with folder:
        return folder.load(f"{key}.so")


def _drop(key: str) -> None:
    folder = cachedir.open_folder("clib", "C library cache")
    if folder is not None:
        with folder:
            folder.remove(f"{key}.so")


def _store(key: str, data: bytes) -> None:
    folder = cachedir.open_folder("clib", "C library cache")
    if folder is not None:
        with folder:
            folder.store(f"{key}.so", data)


def _load(data: bytes, key: str) -> ctypes.CDLL:
    """Load the library's bytes from an anonymous file (or, where that cannot be had, a
    private temporary folder); OSError if the loader refuses it (a library it links is
    missing)."""
    memfd = getattr(os, "memfd_create", None)
    if memfd is not None and sys.platform.startswith("linux"):
        try:
            fd = memfd(f"lgraph-{key[:12]}", getattr(os, "MFD_CLOEXEC", 1))
        except OSError:  # no memfd here (a sandbox): the folder below
            fd = -1
        if fd >= 0:
            try:
                view = memoryview(data)
                while view:
                    view = view[os.write(fd, view):]
                lib = ctypes.CDLL(f"/proc/self/fd/{fd}")
            except OSError:  # no /proc, or a missing dependency: the folder below tells
                os.close(fd)
            else:
                # kept open: the loader knows a library by its path, and a closed
                # descriptor's number (hence path) could name another library later
                _FDS.append(fd)
                return lib
    with tempfile.TemporaryDirectory(prefix="lgraph-so-") as tmp:
        path = Path(tmp) / f"lgraph-{key[:12]}.so"
        path.write_bytes(data)
        return ctypes.CDLL(str(path))
