"""How the cache walk treats symbolic links, loose folders, private groups and odd systems
(review of issue 27). The tests run as root: "another user" is a chown to a uid not ours."""

import grp
import os
import warnings
from pathlib import Path

import pytest
import sympy as sp

from lgraph import cachedir
from lgraph import memo as store

OTHER = 54321  # a uid (and gid) that is not ours
posix = pytest.mark.skipif(not hasattr(os, "getuid") or os.open not in os.supports_dir_fd,
                           reason="POSIX descriptor-relative opens")
needs_root = pytest.mark.skipif(not hasattr(os, "getuid") or os.getuid() != 0,
                                reason="simulating another user needs chown (root)")
pytestmark = posix
SRC = "def rhs(t, x, u, P, K, W, F):\n    return 3\n"


@pytest.fixture(autouse=True)
def _fresh_warnings(monkeypatch):
    monkeypatch.setattr(cachedir, "_WARNED", set())
    monkeypatch.delenv(store.ENV, raising=False)


def _warned(record):
    return [str(w.message) for w in record if issubclass(w.category, RuntimeWarning)]


def _remember_three_times():
    calls = []

    def make():
        calls.append(1)
        return sp.Symbol("x") + 1
    for _ in range(3):
        assert store.remember("walk", ("a",), make) == sp.Symbol("x") + 1
    return calls


# ------------------------------------------------------------------ symbolic links
@needs_root
@pytest.mark.parametrize("below", ["", "sub"])  # the link is the cache root, or above it
def test_a_symbolic_link_another_user_owns_is_refused(tmp_path, monkeypatch, below):
    real = tmp_path / "real"
    real.mkdir(mode=0o700)
    link = tmp_path / "link"
    link.symlink_to(real)
    os.lchown(link, OTHER, OTHER)  # they can re-point it at any time
    monkeypatch.setenv("LGRAPH_CACHE_DIR", str(link / below))
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        calls = _remember_three_times()
    (msg,) = _warned(record)
    assert "symbolic link owned by another user" in msg and str(link) in msg
    assert calls == [1, 1, 1] and list(real.iterdir()) == []  # worked without the cache


@needs_root
@pytest.mark.needs_extra("numba")
def test_numba_compiles_in_memory_behind_a_foreign_link(tmp_path, monkeypatch):
    from lgraph.numerics import jit

    (tmp_path / "real").mkdir(mode=0o700)
    link = tmp_path / "link"
    link.symlink_to(tmp_path / "real")
    os.lchown(link, OTHER, OTHER)
    monkeypatch.setenv("LGRAPH_CACHE_DIR", str(link))
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        module, in_file = jit._load(SRC, "foreign link")
    assert not in_file and module.rhs(0, None, None, None, None, None, None) == 3
    assert len(_warned(record)) == 1


@pytest.mark.needs_extra("numba")
@pytest.mark.parametrize("relative", [False, True])
def test_a_link_of_ours_is_followed_and_the_checked_path_has_no_link(tmp_path, monkeypatch,
                                                                     relative):
    from lgraph.numerics import jit

    real = tmp_path / "a" / "real"
    real.mkdir(parents=True, mode=0o700)
    real.chmod(0o700)
    (tmp_path / "b").mkdir(mode=0o700)
    hop = tmp_path / "b" / "hop"  # a link to a folder holding a link
    hop.symlink_to(Path("..") / "a" if relative else tmp_path / "a")
    link = tmp_path / "link"
    link.symlink_to(Path("b") / "hop" / "real" if relative else hop / "real")
    monkeypatch.setenv("LGRAPH_CACHE_DIR", str(link))
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        with cachedir.open_folder("derived", "test cache") as f:
            assert str(f.path) == os.path.realpath(f.path) == str(real.resolve() / "derived")
        module, in_file = jit._load(SRC, "own link")
    assert not _warned(record)
    assert in_file and module.__file__ == os.path.realpath(module.__file__)
    assert module.__file__.startswith(str(real.resolve() / "numba"))


def test_a_loop_of_links_is_refused(tmp_path, monkeypatch):
    (tmp_path / "a").symlink_to(tmp_path / "b")
    (tmp_path / "b").symlink_to(tmp_path / "a")
    monkeypatch.setenv("LGRAPH_CACHE_DIR", str(tmp_path / "a"))
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        assert cachedir.open_folder("derived", "test cache") is None
    (msg,) = _warned(record)
    assert "more than 40 links" in msg


# ------------------------------------------------------------------ loose folders
def test_a_loose_cache_root_is_refused_and_left_alone(tmp_path, monkeypatch):
    home = tmp_path / "home"
    home.mkdir()
    home.chmod(0o755)  # like $HOME
    monkeypatch.setenv("LGRAPH_CACHE_DIR", str(home))
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        calls = _remember_three_times()
    (msg,) = _warned(record)
    assert f"chmod 700 {home}" in msg and "LGRAPH_CACHE_DIR" in msg
    assert calls == [1, 1, 1] and list(home.iterdir()) == []
    assert home.stat().st_mode & 0o777 == 0o755  # never changed


def test_cache_folders_of_lgraph_are_made_private(tmp_path, monkeypatch):
    root = tmp_path / "new" / "cache"
    monkeypatch.setenv("LGRAPH_CACHE_DIR", str(root))
    with cachedir.open_folder("derived", "test cache") as f:
        assert f is not None
    (root / "derived").chmod(0o777)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        with cachedir.open_folder("derived", "test cache") as f:
            assert f is not None
    assert not _warned(record)
    assert root.stat().st_mode & 0o777 == (root / "derived").stat().st_mode & 0o777 == 0o700


@needs_root
@pytest.mark.parametrize("gid, members, ok", [
    (0, [], True),             # the user's private group (umask 002 systems)
    (0, ["mallory"], False),   # the same group with another member
    (OTHER, [], False),        # a group that is not the user's
])
def test_a_group_writable_ancestor_is_accepted_only_for_the_private_group(
        tmp_path, monkeypatch, gid, members, ok):
    real = grp.getgrgid
    monkeypatch.setattr(grp, "getgrgid", lambda g: grp.struct_group(
        (real(g).gr_name, "x", g, members)) if g == 0 else real(g))
    above = tmp_path / "dotcache"
    above.mkdir()
    os.chown(above, os.getuid(), gid)
    above.chmod(0o775)
    monkeypatch.setenv("LGRAPH_CACHE_DIR", str(above / "lgraph"))
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        f = cachedir.open_folder("derived", "test cache")
    if ok:
        assert f is not None and not _warned(record)
        f.close()
    else:
        assert f is None
        (msg,) = _warned(record)
        assert "can be written by other users" in msg


# ------------------------------------------------------------------ odd configurations
@pytest.mark.parametrize("where", ["~nosuchuser-lgraph/cache", None])
def test_an_unknown_home_means_no_cache_with_one_warning(monkeypatch, where):
    if where is None:
        monkeypatch.delenv("LGRAPH_CACHE_DIR", raising=False)
        monkeypatch.delenv("XDG_CACHE_HOME", raising=False)

        def no_home(cls=None):
            raise RuntimeError("Could not determine home directory.")
        monkeypatch.setattr(Path, "home", classmethod(no_home))
    else:
        monkeypatch.setenv("LGRAPH_CACHE_DIR", where)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        assert _remember_three_times() == [1, 1, 1]
    (msg,) = _warned(record)
    assert "home folder is not known" in msg


@pytest.mark.parametrize("link", [False, True])
def test_the_file_system_root_is_refused(tmp_path, monkeypatch, link):
    where = "/"
    if link:
        (tmp_path / "slash").symlink_to("/")
        where = str(tmp_path / "slash")
    monkeypatch.setenv("LGRAPH_CACHE_DIR", where)
    kind = f"lgraph-test-{os.getpid()}"
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        assert cachedir.open_folder(kind, "test cache") is None
    assert not Path("/", kind).exists()
    (msg,) = _warned(record)
    assert "it is '/'" in msg


def test_a_system_without_every_descriptor_operation_has_no_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("LGRAPH_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(os, "supports_dir_fd", os.supports_dir_fd - {os.link})
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        assert _remember_three_times() == [1, 1, 1]
    (msg,) = _warned(record)
    assert "link" in msg and not (tmp_path / "cache").exists()


def test_not_implemented_means_no_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("LGRAPH_CACHE_DIR", str(tmp_path / "cache"))

    def unsupported(*args, **kwargs):
        raise NotImplementedError("dir_fd unavailable on this platform")
    monkeypatch.setattr(cachedir, "_walk", unsupported)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        assert cachedir.open_folder("derived", "test cache") is None
        assert not cachedir.private(tmp_path / "x")
    assert len(_warned(record)) == 2


def test_not_implemented_in_a_folder_operation_means_no_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("LGRAPH_CACHE_DIR", str(tmp_path / "cache"))
    f = cachedir.open_folder("derived", "test cache")
    assert f is not None and f.store("a", b"data")

    def unsupported(*args, **kwargs):
        raise NotImplementedError("dir_fd unavailable on this platform")
    with f, warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for name in ("open", "mkdir", "unlink", "replace", "listdir", "stat"):
            monkeypatch.setattr(os, name, unsupported)
        assert f.read("a") is None and f.load("a") is None
        assert not f.write("b", b"x") and not f.store("b", b"x") and not f.remove("a")
        assert f.names() == [] and f.sub("more") is None
        f.sweep("a")
        monkeypatch.undo()


def test_numba_recovery_deletes_entries_through_the_checked_folder(tmp_path, monkeypatch):
    pytest.importorskip("numba")
    from lgraph.numerics import jit

    monkeypatch.setenv("LGRAPH_CACHE_DIR", str(tmp_path))
    src = "def rhs(t, x, u, P, K, W, F):\n    F[0] = 3.0\n    return 0\n"
    module, in_file = jit._load(src, "recover")
    assert in_file
    import numba
    import numpy as np

    numba.njit(cache=True)(module.rhs)(0.0, *[np.ones(1)] * 5, np.zeros(1))
    entries = list((tmp_path / "numba" / "__pycache__").glob(f"{module.__name__}.rhs-*"))
    assert entries
    for f in entries:
        f.write_bytes(b"garbage")

    def unchecked():
        raise AssertionError("the recovery used the unchecked path")
    monkeypatch.setattr(jit, "cache_dir", unchecked)
    assert jit._drop_entries(f"{module.__name__}.rhs-") is None
    assert not any(f.exists() for f in entries)
