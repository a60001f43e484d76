"""The one place that decides where lgraph's disk caches live, and whether a folder is safe.

Every disk cache of lgraph (numba modules, closed-loop code, the derived-data memo) is a
subfolder of one root:

- ``$LGRAPH_CACHE_DIR`` when set (and not blank);
- else ``$XDG_CACHE_HOME/lgraph`` when ``XDG_CACHE_HOME`` is set to an absolute path (the
  XDG base directory specification ignores a relative one);
- else ``~/.cache/lgraph``.

Cache entries are code or pickles, and loading either can run code, so a cache is reached only
through :func:`open_folder`, which never trusts a path between a check and a use:

- it walks the folder chain from ``/`` with descriptor-relative opens (``O_NOFOLLOW``,
  ``dir_fd=``), so what is checked is what is used. Every ancestor must be owned by the user or
  by root and writable by nobody else, except a root-owned sticky folder such as ``/tmp``
  (there nobody can rename or remove what the user owns). The cache root and the cache folder
  must be the user's own with mode 0700 (a folder the user owns is made 0700; a missing one is
  created 0700);
- files are opened with ``O_NOFOLLOW`` relative to the checked folder, and the opened
  descriptor is checked (``fstat``: a regular file of the user's, mode 0600) before its bytes
  are read; what is loaded is exactly those bytes;
- files are written to an ``O_CREAT | O_EXCL | O_NOFOLLOW`` temporary file in the checked folder
  and renamed into place relative to it;
- entries of the pickle caches are authenticated (:meth:`Folder.load`, :meth:`Folder.store`):
  an HMAC-SHA256 over the entry's name and bytes with a per-user random key kept in the cache
  root (``key``, created 0600 on first use). An entry whose code does not match is a miss,
  never unpickled, and is replaced.

A folder that fails these rules is not used, with one warning per folder, and lgraph works
without that cache; so does a cache it cannot write (a read-only file system): one warning,
nothing written. See ``docs/security.md``.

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

import errno
import hashlib
import hmac
import os
import stat
import warnings
from pathlib import Path

__all__ = ["ENV", "KEY", "Folder", "folder", "open_folder", "private", "root"]

#: The environment variable that moves every cache.
ENV = "LGRAPH_CACHE_DIR"

#: The name of the per-user HMAC key in the cache root.
KEY = "key"

_MAGIC = b"lgraph-cache-1\n"
_DIGEST = hashlib.sha256().digest_size
_DIR = os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | getattr(os, "O_NOFOLLOW", 0)
_FILE = os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0)
_NEW = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
_READ_ONLY = (errno.EROFS, errno.EACCES, errno.EPERM)

_WARNED: set[tuple[str, str]] = set()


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


def _uid() -> int | None:
    return os.getuid() if hasattr(os, "getuid") else None


class _Refused(Exception):
    """A folder of the chain that must not be used (the message says why)."""


def _check_ancestor(st: os.stat_result, shown: str) -> None:
    uid = _uid()
    if uid is None:
        return
    if st.st_uid not in (0, uid):
        raise _Refused(f"{shown!r} above it is owned by another user")
    if st.st_mode & 0o022 and not (st.st_mode & stat.S_ISVTX and st.st_uid == 0):
        raise _Refused(f"{shown!r} above it can be written by other users")


def _check_own(fd: int, st: os.stat_result, shown: str) -> None:
    uid = _uid()
    if uid is None:
        return
    if st.st_uid != uid:
        raise _Refused("it is owned by another user")
    if st.st_mode & 0o077:
        if st.st_mode & stat.S_ISVTX:
            raise _Refused("it is a shared (sticky) folder")
        try:
            os.fchmod(fd, 0o700)
        except OSError as exc:
            raise _Refused(f"it is readable or writable by others ({exc.strerror})") from exc


def _enter(parent: int, name: str, create: bool) -> int:
    """Open the folder ``name`` in ``parent`` without following a link (created if missing)."""
    try:
        return os.open(name, _DIR, dir_fd=parent)
    except FileNotFoundError:
        if not create:
            raise
    try:
        os.mkdir(name, 0o700, dir_fd=parent)
    except FileExistsError:
        pass  # made by another process meanwhile: checked like any other
    return os.open(name, _DIR, dir_fd=parent)


def _walk(path: Path) -> int:
    """A descriptor of the folder ``path``, walked from ``/`` (symbolic links resolved first,
    then none followed): its ancestors must pass :func:`_check_ancestor`, the folder itself
    :func:`_check_own`."""
    parts = Path(os.path.realpath(os.path.abspath(path))).parts
    own_from = len(parts) - 1
    fd = os.open(parts[0], _DIR)
    try:
        _check_ancestor(os.fstat(fd), parts[0])
        for i, name in enumerate(parts[1:], start=1):
            shown = str(Path(*parts[: i + 1]))
            try:
                nfd = _enter(fd, name, create=True)
            except OSError as exc:
                if exc.errno in (errno.ELOOP, errno.ENOTDIR):
                    raise _Refused(f"{shown!r} is a symbolic link or not a folder") from exc
                raise
            os.close(fd)
            fd = nfd
            st = os.fstat(fd)
            if i < own_from:
                _check_ancestor(st, shown)
            else:
                _check_own(fd, st, shown)
        return fd
    except BaseException:
        os.close(fd)
        raise


class Folder:
    """One cache folder, opened and checked (see the module): a descriptor and its path.

    Use it as a context manager; every file operation is relative to the checked descriptor.

    Examples
    --------
    >>> import os, tempfile
    >>> old = os.environ.get(ENV)
    >>> os.environ[ENV] = tempfile.mkdtemp()
    >>> with open_folder("example", "example cache") as f:
    ...     f.store("a", b"data")
    ...     f.load("a")
    True
    b'data'
    >>> if old is None:
    ...     del os.environ[ENV]
    ... else:
    ...     os.environ[ENV] = old
    """

    def __init__(self, root_fd: int, fd: int, path: Path, kind: str, what: str):
        self.root_fd, self.fd, self.path, self.kind, self.what = root_fd, fd, path, kind, what
        self._key: bytes | None = None

    def __enter__(self) -> Folder:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Close the descriptors (the folder object is unusable afterwards)."""
        for fd in {self.fd, self.root_fd}:
            if fd >= 0:
                os.close(fd)
        self.fd = self.root_fd = -1

    def read(self, name: str) -> bytes | None:
        """The bytes of the file ``name``, read through a descriptor checked to be a regular
        file of the user's with mode 0600; None if absent or not such a file."""
        return _read(self.fd, name)

    def write(self, name: str, data: bytes) -> bool:
        """Put ``data`` at ``name`` atomically (mode 0600); False, with one warning per folder
        for a read-only cache, if it cannot be written."""
        try:
            _write(self.fd, name, data)
        except OSError as exc:
            if exc.errno in _READ_ONLY or exc.errno == errno.ENOSPC:
                _warn(self.path, self.what, f"it cannot be written ({exc.strerror})",
                      "working without storing in it", fix="a writable folder of yours")
            return False
        return True

    def writable(self) -> bool:
        """True if a file can be created here (False, with one warning, if not)."""
        return self.write(f".probe-{os.getpid()}", b"") and self.remove(f".probe-{os.getpid()}")

    def remove(self, name: str) -> bool:
        """Delete the entry ``name`` (never following a link); False if that fails."""
        try:
            os.unlink(name, dir_fd=self.fd)
        except FileNotFoundError:
            return True
        except OSError:
            return False
        return True

    def names(self) -> list[str]:
        """The names of the entries of the folder."""
        return os.listdir(self.fd)

    def sub(self, name: str) -> Folder | None:
        """The subfolder ``name`` (created 0700; must be the user's own), or None with a
        warning. Its descriptors are independent of this folder's."""
        shown = self.path / name
        try:
            fd = _enter(self.fd, name, create=True)
        except OSError as exc:
            return _refuse(shown, self.what, _why(exc))
        try:
            _check_own(fd, os.fstat(fd), str(shown))
        except _Refused as exc:
            os.close(fd)
            return _refuse(shown, self.what, str(exc))
        return Folder(os.dup(self.root_fd), fd, shown, self.kind, self.what)

    def sweep(self, prefix: str) -> None:
        """Delete entries starting with ``prefix`` that are not regular files of the user's
        (planted while the folder was not private). Their mode is not judged: in a folder
        only the user can enter, a file made under ``umask 002`` is still the user's alone."""
        uid = _uid()
        for n in self.names():
            if not n.startswith(prefix):
                continue
            try:
                st = os.stat(n, dir_fd=self.fd, follow_symlinks=False)
            except OSError:
                continue
            if not stat.S_ISREG(st.st_mode) or (uid is not None and st.st_uid != uid):
                self.remove(n)

    # ------------------------------------------------------------ authenticated entries
    def key(self) -> bytes | None:
        """The per-user HMAC key of the cache root (made on first use), or None."""
        if self._key is None:
            try:
                self._key = _key(self.root_fd)
            except OSError as exc:
                _warn(self.path.parent / KEY, "cache key", _why(exc),
                      "working without the cache")
                return None
            if self._key is None:
                _warn(self.path.parent / KEY, "cache key",
                      "it is not a private 32-byte file of yours (delete it to get a new one)",
                      "working without the cache")
        return self._key

    def _mac(self, key: bytes, name: str, payload: bytes) -> bytes:
        return hmac.new(key, f"{self.kind}/{name}\0".encode() + payload, "sha256").digest()

    def load(self, name: str) -> bytes | None:
        """The payload stored at ``name`` by :meth:`store`, or None (absent, not a private
        file, or its code does not match: such an entry is deleted)."""
        data = self.read(name)
        key = self.key() if data is not None else None
        if data is None or key is None:
            return None
        head, mac, payload = data[:len(_MAGIC)], data[len(_MAGIC):len(_MAGIC) + _DIGEST], \
            data[len(_MAGIC) + _DIGEST:]
        if head != _MAGIC or not hmac.compare_digest(mac, self._mac(key, name, payload)):
            self.remove(name)
            return None
        return payload

    def store(self, name: str, payload: bytes) -> bool:
        """Store ``payload`` at ``name`` with its code (see :meth:`load`); False if that
        cannot be done."""
        key = self.key()
        if key is None:
            return False
        return self.write(name, _MAGIC + self._mac(key, name, payload) + payload)


def open_folder(kind: str, what: str = "cache") -> Folder | None:
    """The checked folder ``root() / kind`` (see the module), or None, with one warning per
    folder, when it is not safe to use or cannot be made. ``what`` names the cache in the
    warning.

    Examples
    --------
    >>> import os, tempfile
    >>> old = os.environ.get(ENV)
    >>> os.environ[ENV] = tempfile.mkdtemp()
    >>> with open_folder("example") as f:
    ...     oct(os.fstat(f.fd).st_mode & 0o777)
    '0o700'
    >>> if old is None:
    ...     del os.environ[ENV]
    ... else:
    ...     os.environ[ENV] = old
    """
    if os.open not in os.supports_dir_fd:
        return None  # no descriptor-relative opens (Windows): no disk cache
    top = Path(os.path.abspath(root()))
    try:
        rfd = _walk(top)
    except _Refused as exc:
        return _refuse(top, what, str(exc))
    except OSError as exc:
        return _refuse(top, what, _why(exc))
    parent = Folder(rfd, os.dup(rfd), top, kind, what)
    try:
        return parent.sub(kind)
    finally:
        parent.close()


def private(path: Path, what: str = "cache") -> bool:
    """True if ``path`` is safe to keep code in: the walk of :func:`open_folder` with ``path``
    itself as the private folder (created 0700, made 0700 if the user owns it). False, with
    one warning per folder, if not. ``what`` names the cache in the warning.

    Examples
    --------
    >>> import tempfile
    >>> private(Path(tempfile.mkdtemp()) / "x")
    True
    """
    if os.open not in os.supports_dir_fd:
        return False
    path = Path(os.path.abspath(path))
    try:
        os.close(_walk(path))
    except _Refused as exc:
        return _refuse(path, what, str(exc)) is not None
    except OSError as exc:
        return _refuse(path, what, _why(exc)) is not None
    return True


def _read(dir_fd: int, name: str) -> bytes | None:
    try:
        fd = os.open(name, _FILE, dir_fd=dir_fd)
    except OSError:
        return None
    try:
        st = os.fstat(fd)
        uid = _uid()
        if not stat.S_ISREG(st.st_mode) or st.st_mode & 0o077 or (
                uid is not None and st.st_uid != uid):
            return None  # not the user's own private file: never loaded
        chunks = []
        while chunk := os.read(fd, 1 << 20):
            chunks.append(chunk)
        return b"".join(chunks)
    except OSError:
        return None
    finally:
        os.close(fd)


def _write(dir_fd: int, name: str, data: bytes, *, replace: bool = True) -> None:
    tmp = f".tmp-{os.getpid()}-{os.urandom(6).hex()}"
    fd = os.open(tmp, _NEW, 0o600, dir_fd=dir_fd)
    try:
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
        finally:
            os.close(fd)
        if replace:
            os.replace(tmp, name, src_dir_fd=dir_fd, dst_dir_fd=dir_fd)
        else:
            os.link(tmp, name, src_dir_fd=dir_fd, dst_dir_fd=dir_fd, follow_symlinks=False)
    finally:
        try:
            os.unlink(tmp, dir_fd=dir_fd)
        except OSError:
            pass


def _key(root_fd: int) -> bytes | None:
    key = _read(root_fd, KEY)
    if key is None:
        try:
            _write(root_fd, KEY, os.urandom(32), replace=False)  # never replaces a key
        except FileExistsError:
            pass  # made by another process meanwhile (or not a private file: refused below)
        key = _read(root_fd, KEY)
    return key if key is not None and len(key) == 32 else None


def _why(exc: OSError) -> str:
    if exc.errno in _READ_ONLY:
        return f"it cannot be created or written ({exc.strerror})"
    return f"it cannot be opened ({exc.strerror or exc})"


def _refuse(path: Path, what: str, why: str) -> None:
    _warn(path, what, why, "working without the cache")
    return None


def _warn(path: Path, what: str, why: str, then: str,
          fix: str = "a folder only you can write") -> None:
    if (str(path), what) not in _WARNED:
        _WARNED.add((str(path), what))
        warnings.warn(f"lgraph: not using the {what} {str(path)!r}: {why}; set {ENV} to "
                      f"{fix} ({then})", RuntimeWarning, stacklevel=4)
