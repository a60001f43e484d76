"""The one place that decides where lgraph's disk caches live, and whether a folder is safe.

Every disk cache of lgraph (numba modules, closed-loop code, the derived-data memo) is a
subfolder of one root:

- ``$LGRAPH_CACHE_DIR`` when set (and not blank);
- else ``$XDG_CACHE_HOME/lgraph`` when ``XDG_CACHE_HOME`` is set to an absolute path (the
  XDG base directory specification ignores a relative one);
- else ``~/.cache/lgraph``.

Cache entries are code or pickles, and loading either can run code, so a cache is reached only
through :func:`open_folder`, which never trusts a path between a check and a use:

- it walks the folder chain from ``/`` one component at a time with descriptor-relative
  opens (``O_NOFOLLOW``, ``dir_fd=``), so what is checked is what is used. A symbolic link on
  the way is followed by the walk itself, only if the user or root owns it (its folder has
  passed the check), and its target is walked and checked in turn; the path kept is the
  resolved one, with no link in it. Every ancestor must be owned by the user or by root and
  writable by nobody else, except a root-owned sticky folder such as ``/tmp`` (there nobody
  can rename or remove what the user owns) and a folder of the user's that only the user's
  private group can also write (``umask 002``). The cache root and the cache folders must be
  the user's own with mode 0700: missing ones are created 0700, lgraph's own cache folders
  are made 0700, and a looser cache root (or ``/``) is refused, never changed;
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


def _private_group(gid: int) -> bool:
    """True for the user's private group (umask 002 systems: a group named like the user,
    the user's primary group, with no other members)."""
    try:
        import grp
        import pwd

        user = pwd.getpwuid(os.getuid()).pw_name
        group = grp.getgrgid(gid)
    except (ImportError, KeyError, OSError):
        return False
    return gid == os.getgid() and group.gr_name == user and set(group.gr_mem) <= {user}


def _check_ancestor(st: os.stat_result, shown: str) -> None:
    uid = _uid()
    if uid is None:
        return
    if st.st_uid not in (0, uid):
        raise _Refused(f"{shown!r} above it is owned by another user")
    loose = st.st_mode & 0o022
    if loose == 0o020 and st.st_uid == uid and _private_group(st.st_gid):
        return  # group-writable, but the group is the user alone (umask 002)
    if loose and not (st.st_mode & stat.S_ISVTX and st.st_uid == 0):
        raise _Refused(f"{shown!r} above it can be written by other users")


def _check_own(fd: int, st: os.stat_result, shown: str, fix: bool) -> None:
    """The folder must be the user's with mode 0700; a looser one is made 0700 only when
    ``fix`` (a folder lgraph made or one of its own cache folders), else refused."""
    uid = _uid()
    if uid is None:
        return
    if st.st_uid != uid:
        raise _Refused("it is owned by another user")
    if st.st_mode & 0o077:
        if st.st_mode & stat.S_ISVTX:
            raise _Refused("it is a shared (sticky) folder")
        if not fix:
            raise _Refused(f"it can be read or written by other users (run `chmod 700 "
                           f"{shown}` or choose another {ENV})")
        try:
            os.fchmod(fd, 0o700)
        except OSError as exc:
            raise _Refused(f"it is readable or writable by others ({exc.strerror})") from exc


def _enter(parent: int, name: str, create: bool) -> int:
    """Open the folder ``name`` in ``parent`` without following a link (created if missing)."""
    return _enter_new(parent, name, create)[0]


def _enter_new(parent: int, name: str, create: bool) -> tuple[int, bool]:
    """:func:`_enter`, and whether this call created the folder."""
    try:
        return os.open(name, _DIR, dir_fd=parent), False
    except FileNotFoundError:
        if not create:
            raise
    made = True
    try:
        os.mkdir(name, 0o700, dir_fd=parent)
    except FileExistsError:
        made = False  # made by another process meanwhile: checked like any other
    return os.open(name, _DIR, dir_fd=parent), made


#: How many symbolic links a configured path may go through.
MAX_LINKS = 40


def _link(parent: int, name: str, shown: str) -> str | None:
    """The target of ``name`` in the checked folder ``parent`` if it is a symbolic link the
    user or root owns; None if it is not a link; refused if it is someone else's link."""
    try:
        st = os.stat(name, dir_fd=parent, follow_symlinks=False)
    except FileNotFoundError:
        return None
    if not stat.S_ISLNK(st.st_mode):
        return None
    uid = _uid()
    if uid is not None and st.st_uid not in (0, uid):
        raise _Refused(f"{shown!r} is a symbolic link owned by another user")
    return os.readlink(name, dir_fd=parent)


def _walk(path: Path, fix: bool = False) -> tuple[int, Path]:
    """A descriptor of the folder ``path`` and its resolved path, walked from ``/`` one
    component at a time without following a link: a symbolic link on the way is followed by
    the walk itself (its target walked and checked in turn) only if the user or root owns it
    and its folder passed the check. The folders above must pass :func:`_check_ancestor`,
    the folder itself :func:`_check_own` (made 0700 if lgraph created it, or if ``fix``)."""
    todo = list(reversed(Path(os.path.abspath(path)).parts[1:]))
    done: list[str] = []
    links = 0
    fd = os.open("/", _DIR)
    try:
        _check_ancestor(os.fstat(fd), "/")
        while todo:
            name = todo.pop()
            shown = os.path.join("/", *done, name)
            if name in ("", "."):
                continue
            if name == "..":  # walk again from / to the folder above
                todo.extend(reversed(done[:-1]))
                done = []
                os.close(fd)
                fd = os.open("/", _DIR)
                continue
            target = _link(fd, name, shown)
            if target is not None:
                links += 1
                if links > MAX_LINKS:
                    raise _Refused(f"{shown!r} goes through more than {MAX_LINKS} links")
                todo.extend(reversed(Path(target).parts[1:] if os.path.isabs(target)
                                     else Path(target).parts))
                if os.path.isabs(target):
                    done = []
                    os.close(fd)
                    fd = os.open("/", _DIR)
                continue
            try:
                nfd, made = _enter_new(fd, name, create=True)
            except OSError as exc:
                if exc.errno in (errno.ELOOP, errno.ENOTDIR):
                    raise _Refused(f"{shown!r} is a symbolic link or not a folder") from exc
                raise
            os.close(fd)
            fd = nfd
            done.append(name)
            if todo:
                _check_ancestor(os.fstat(fd), shown)
            else:
                _check_own(fd, os.fstat(fd), shown, fix or made)
        if not done:
            raise _Refused("it is '/', which is not a folder of yours")
        return fd, Path("/", *done)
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
        except NotImplementedError:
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
        except (OSError, NotImplementedError):
            return False
        return True

    def names(self) -> list[str]:
        """The names of the entries of the folder (none where that cannot be listed)."""
        try:
            return os.listdir(self.fd)
        except NotImplementedError:
            return []

    def sub(self, name: str) -> Folder | None:
        """The subfolder ``name`` (created 0700; must be the user's own), or None with a
        warning. Its descriptors are independent of this folder's."""
        shown = self.path / name
        try:
            fd = _enter(self.fd, name, create=True)
        except OSError as exc:
            return _refuse(shown, self.what, _why(exc))
        except NotImplementedError as exc:
            return _refuse(shown, self.what, f"this system cannot check it safely ({exc})")
        try:
            _check_own(fd, os.fstat(fd), str(shown), True)  # one of lgraph's own folders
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
            except (OSError, NotImplementedError):
                continue
            if not stat.S_ISREG(st.st_mode) or (uid is not None and st.st_uid != uid):
                self.remove(n)

    # ------------------------------------------------------------ authenticated entries
    def key(self) -> bytes | None:
        """The per-user HMAC key of the cache root (made on first use), or None."""
        if self._key is None:
            try:
                self._key = _key(self.root_fd)
            except (OSError, NotImplementedError) as exc:
                _warn(self.path.parent / KEY, "cache key",
                      _why(exc) if isinstance(exc, OSError) else str(exc),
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
    top = _configured(what)
    if top is None:
        return None
    try:
        rfd, real = _walk(top)
    except _Refused as exc:
        return _refuse(top, what, str(exc))
    except OSError as exc:
        return _refuse(top, what, _why(exc))
    except NotImplementedError as exc:
        return _refuse(top, what, f"this system cannot check it safely ({exc})")
    parent = Folder(rfd, os.dup(rfd), real, kind, what)
    try:
        return parent.sub(kind)
    except NotImplementedError as exc:
        return _refuse(top, what, f"this system cannot check it safely ({exc})")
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
    if not supported(what):
        return False
    path = Path(os.path.abspath(path))
    try:
        os.close(_walk(path, fix=True)[0])
    except _Refused as exc:
        return _refuse(path, what, str(exc)) is not None
    except OSError as exc:
        return _refuse(path, what, _why(exc)) is not None
    except NotImplementedError as exc:
        return _refuse(path, what, f"this system cannot check it safely ({exc})") is not None
    return True


def supported(what: str = "cache") -> bool:
    """True if this system has every descriptor-relative operation the caches use; else
    False, with one warning (Windows: silently), and lgraph works without disk caches."""
    if os.name == "nt" or not hasattr(os, "getuid"):
        return False  # no descriptor-relative opens: no disk cache
    # os.replace is renameat like os.rename, but CPython lists only rename as supporting it
    fns = (os.open, os.mkdir, os.unlink, os.rename, os.link, os.stat, os.readlink)
    missing = [f.__name__ for f in fns if f not in os.supports_dir_fd]
    missing += [n for n in ("O_NOFOLLOW", "O_DIRECTORY") if not hasattr(os, n)]
    if os.listdir not in os.supports_fd:
        missing.append("listdir")
    if missing:
        _warn(Path("<system>"), what, "this system lacks descriptor-relative "
              + ", ".join(missing), "working without disk caches",
              fix="anything: the caches need a POSIX system")
        return False
    return True


def _configured(what: str) -> Path | None:
    """The absolute cache root, or None (with one warning) where there is none."""
    if not supported(what):
        return None
    try:
        return Path(os.path.abspath(root()))
    except (RuntimeError, KeyError, OSError) as exc:
        _warn(Path(os.environ.get(ENV, "") or "~"), what,
              f"the home folder is not known ({exc})", "working without the cache",
              fix="an absolute folder of yours")
        return None


def _read(dir_fd: int, name: str) -> bytes | None:
    try:
        fd = os.open(name, _FILE, dir_fd=dir_fd)
    except (OSError, NotImplementedError):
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
