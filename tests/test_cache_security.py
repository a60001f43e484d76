"""The disk caches cannot be raced or tricked into running someone else's code (issue 27).

Every cache goes through :mod:`lgraph.cachedir`: a descriptor-relative walk of the folder chain,
``fstat`` checks of what was opened, authenticated entries. The tests run as root here, so
"another user" is simulated with ``os.chown`` to a uid that is not ours, and a read-only file
system with a read-only bind mount in a private mount namespace (``unshare -m``) where that is
possible (root ignores file modes, so ``chmod 0500`` is tested only for other users).
"""

import json
import os
import shutil
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import pytest
import sympy as sp

from lgraph import cachedir
from lgraph import memo as store

ROOT = Path(__file__).resolve().parent.parent
OTHER = 54321  # a uid that is not ours
posix = pytest.mark.skipif(not hasattr(os, "getuid") or os.open not in os.supports_dir_fd,
                           reason="POSIX descriptor-relative opens")
needs_chown = pytest.mark.skipif(not hasattr(os, "getuid") or os.getuid() != 0,
                                 reason="simulating another user needs chown (root)")
pytestmark = posix


class Payload:
    """Unpickling this creates the marker file: it must never happen."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


@pytest.fixture
def cache(tmp_path, monkeypatch):
    root = tmp_path / "cache"
    monkeypatch.setenv("LGRAPH_CACHE_DIR", str(root))
    monkeypatch.delenv(store.ENV, raising=False)
    return root


def _runtime_warnings(record):
    return [str(w.message) for w in record if issubclass(w.category, RuntimeWarning)]


def _square(calls):
    x = sp.Symbol("x")

    def make():
        calls.append(1)
        return (x + 1) ** 2
    return make


# ------------------------------------------------------------------ the chain walk
@needs_chown
def test_foreign_world_writable_cache_root_is_refused_with_one_warning(cache):
    cache.mkdir()
    os.chown(cache, OTHER, OTHER)
    cache.chmod(0o777)
    calls = []
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        for _ in range(3):
            assert store.remember("foreign root", ("a",), _square(calls)) == \
                (sp.Symbol("x") + 1) ** 2
    got = _runtime_warnings(record)
    assert len(got) == 1 and "owned by another user" in got[0] and str(cache) in got[0]
    assert calls == [1, 1, 1]  # worked without the cache
    assert list(cache.iterdir()) == []  # nothing stored in someone else's folder
    assert cache.stat().st_mode & 0o777 == 0o777  # and nothing changed there


@needs_chown
@pytest.mark.parametrize("mode, owner, ok", [
    (0o777, 0, False),        # writable by others, not sticky
    (0o1777, OTHER, False),   # sticky but owned by another user: they may rename our folder
    (0o1777, 0, True),        # like /tmp: owned by root, sticky
    (0o775, 0, False),        # group-writable
    (0o755, OTHER, False),    # owned by another user
])
def test_an_ancestor_another_user_can_write_is_refused(tmp_path, monkeypatch, mode, owner, ok):
    above = tmp_path / "above"
    above.mkdir()
    os.chown(above, owner, OTHER)  # a group that is not ours alone (see test_cache_walk)
    above.chmod(mode)
    monkeypatch.setenv("LGRAPH_CACHE_DIR", str(above / "cache"))
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        f = cachedir.open_folder("derived", "test cache")
    if ok:
        assert f is not None and not _runtime_warnings(record)
        f.close()
    else:
        assert f is None
        (msg,) = _runtime_warnings(record)
        assert str(above) in msg and "LGRAPH_CACHE_DIR" in msg


def test_a_symbolic_link_in_the_cache_is_never_followed(cache, tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir(mode=0o700)
    cache.mkdir(mode=0o700)
    (cache / "derived").symlink_to(elsewhere)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        assert cachedir.open_folder("derived", "test cache") is None
    (msg,) = _runtime_warnings(record)
    assert "symbolic link" in msg or "cannot be opened" in msg
    # a link to the root itself, made by the user, is resolved once and then walked
    link = tmp_path / "link"
    link.symlink_to(cache)
    os.environ["LGRAPH_CACHE_DIR"] = str(link)
    with cachedir.open_folder("other", "test cache") as f:
        assert f.store("e", b"1") and (cache / "other" / "e").is_file()


@needs_chown
def test_foreign_or_linked_entries_and_foreign_cache_folders_are_not_used(cache, tmp_path):
    with cachedir.open_folder("derived", "test cache") as f:
        assert f.store("good", b"payload")
        assert f.load("good") == b"payload"
        os.chown(cache / "derived" / "good", OTHER, OTHER)  # now someone else's file
        assert f.load("good") is None
        (tmp_path / "target").write_bytes((cache / "derived" / "good").read_bytes())
        (cache / "derived" / "linked").symlink_to(tmp_path / "target")
        assert f.load("linked") is None and f.read("linked") is None
    os.chown(cache / "derived", OTHER, OTHER)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        assert cachedir.open_folder("derived", "test cache") is None
    assert "owned by another user" in _runtime_warnings(record)[0]


@needs_chown
def test_a_foreign_key_switches_the_pickle_caches_off(cache):
    cache.mkdir(mode=0o700)
    (cache / cachedir.KEY).write_bytes(b"k" * 32)
    os.chown(cache / cachedir.KEY, OTHER, OTHER)
    (cache / cachedir.KEY).chmod(0o600)
    calls = []
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        store.remember("foreign key", ("a",), _square(calls))
        store.remember("foreign key", ("a",), _square(calls))
    assert calls == [1, 1]
    (msg,) = _runtime_warnings(record)
    assert "cache key" in msg and "delete it" in msg


def test_the_key_is_private_random_and_made_once(cache):
    with cachedir.open_folder("a") as f:
        k1 = f.key()
    with cachedir.open_folder("b") as f:
        k2 = f.key()
    key = cache / cachedir.KEY
    assert k1 == k2 == key.read_bytes() and len(k1) == 32
    assert key.stat().st_mode & 0o777 == 0o600
    assert not [p for p in cache.iterdir() if p.name.startswith(".tmp-")]


# ------------------------------------------------------------------ authenticated entries
def test_one_changed_byte_of_a_closed_loop_entry_is_refused_and_recomputed(cache):
    sys.path.insert(0, str(ROOT / "tests"))
    try:
        from test_blocks_named import pd_loop
    finally:
        sys.path.remove(str(ROOT / "tests"))
    x = [0.1, -0.2, 0.3]

    def run():
        d, vals = pd_loop()
        m = d.build().compile(vals, backend="python")  # m.cached: the spec came from disk
        return m, list(m.model.rhs(0.3, x))

    cl, want = run()
    assert not cl.cached
    (entry,) = (cache / "closedloop").glob("*.pickle")
    good = entry.read_bytes()
    at = good.index(b"return [_f0, _f1, _f2]") + len(b"return [_f0, _f1, _f")
    bad = good[:at] + b"0" + good[at + 1:]  # one byte: the third derivative becomes the first
    assert sum(a != b for a, b in zip(good, bad, strict=True)) == 1

    # the control: signed with the user's key, the changed entry is used and gives a wrong
    # result (so the byte matters: an unauthenticated cache would have returned this)
    header = len(b"lgraph-cache-1\n") + 32
    with cachedir.open_folder("closedloop") as f:
        assert f.store(entry.name, bad[header:])
    cl, forged = run()
    assert cl.cached and forged[2] == forged[0] != want[2]

    # the attack: the same byte changed in the stored file, without the key
    entry.write_bytes(bad)
    entry.chmod(0o600)
    cl, got = run()
    assert not cl.cached and got == want  # refused, compiled afresh
    with cachedir.open_folder("closedloop") as f:  # and replaced by a valid entry
        assert entry.read_bytes() != bad and f.load(entry.name) is not None
    cl, again = run()
    assert cl.cached and again == want


def test_a_changed_memo_entry_is_a_miss_and_is_replaced(cache, tmp_path):
    calls = []
    out = store.remember("tamper", ("a",), _square(calls))
    (entry,) = (cache / "derived").glob("*.pickle")
    data = bytearray(entry.read_bytes())
    data[-3] ^= 0x01
    entry.write_bytes(bytes(data))
    assert store.remember("tamper", ("a",), _square(calls)) == out and calls == [1, 1]
    assert store.remember("tamper", ("a",), _square(calls)) == out and calls == [1, 1]
    # an old-format entry (a bare pickle, however private) is never unpickled
    marker = tmp_path / "ran"
    entry.write_bytes(store.dumps(Payload(marker)))
    entry.chmod(0o600)
    assert store.remember("tamper", ("a",), _square(calls)) == out
    assert not marker.exists() and calls == [1, 1, 1]


# ------------------------------------------------------------------ races
RACER = textwrap.dedent("""
    import os, shutil, sys, time
    parent, real, evil, hold, template, uid, stop = sys.argv[1:8]
    uid = int(uid)

    def put(src, dst):  # move src to dst; whatever the victim made at dst meanwhile goes
        try:
            os.rename(src, dst)
        except OSError:
            os.rename(dst, os.path.join(parent, f"junk-{time.time_ns()}"))
            os.rename(src, dst)

    def replant():  # the victim may have replaced or removed a planted file
        for name in os.listdir(template):
            src, dst = os.path.join(template, name), os.path.join(evil, name)
            if os.path.isdir(src):
                continue
            with open(src, "rb") as fh:
                want = fh.read()
            try:
                with open(dst, "rb") as fh:
                    if fh.read() == want:
                        continue
            except OSError:
                pass
            tmp = dst + ".planting"
            with open(tmp, "wb") as fh:
                fh.write(want)
            os.chmod(tmp, 0o600)
            if uid >= 0:
                os.chown(tmp, uid, uid)
            os.rename(tmp, dst)

    end = time.time() + 120
    n = 0
    while not os.path.exists(stop) and time.time() < end:
        try:
            replant()
            put(real, hold)   # the checked folder out of the way
            put(evil, real)   # the attacker's folder in its place
            put(real, evil)
            put(hold, real)
            n += 1
            if n == 1:
                open(stop + ".ready", "w").close()
        except OSError:
            if os.path.exists(hold) and not os.path.exists(real):
                try:
                    os.rename(hold, real)
                except OSError:
                    pass
    print(n)
""")


def _race(parent: Path, kind: str, plant, victim, rounds: int, uid: int):
    """Run ``victim()`` ``rounds`` times while a second process swaps the folder
    ``parent/kind`` with a planted one (``plant(evil_folder)`` fills it; the racer plants its
    files again, owned by ``uid`` when not -1, whenever the victim replaced them) and back."""
    real, evil, hold, stop = (parent / kind, parent / "evil", parent / "hold",
                              parent.parent / "stop")
    template = parent.parent / "template"
    evil.mkdir(mode=0o700)
    plant(evil)
    shutil.copytree(evil, template)
    if uid >= 0:
        for p in (evil, *evil.iterdir()):
            os.chown(p, uid, uid)
    racer = subprocess.Popen([sys.executable, "-c", RACER, str(parent), str(real), str(evil),
                              str(hold), str(template), str(uid), str(stop)],
                             stdout=subprocess.PIPE, text=True)
    try:
        for _ in range(3000):  # until the racer has swapped once (at most 30 s)
            if Path(str(stop) + ".ready").exists() or racer.poll() is not None:
                break
            time.sleep(0.01)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # refusals warn; they are expected
            for _ in range(rounds):
                victim()
    finally:
        stop.touch()
        swaps = int(racer.communicate(timeout=60)[0].strip() or 0)
    return swaps


@needs_chown
@pytest.mark.parametrize("owner", ["other", "us"])
def test_memo_race_swapping_the_folder_never_runs_a_planted_pickle(cache, tmp_path, owner):
    calls = []
    want = store.remember("race", ("a",), _square(calls))
    (entry,) = (cache / "derived").glob("*.pickle")
    marker = tmp_path / "ran"

    def plant(evil):
        f = evil / entry.name
        f.write_bytes(store.dumps(Payload(marker)))
        f.chmod(0o600)

    # "other": the attacker's folder and file; "us": as if the planted folder and file passed
    # every owner check (only the entry's authentication code stands before the unpickler)
    results = []
    swaps = _race(cache, "derived", plant,
                  lambda: results.append(store.remember("race", ("a",), _square(calls))), 400,
                  OTHER if owner == "other" else -1)
    assert swaps > 10, "the racer did not run"
    assert len(calls) > 1, "the victim never met the planted folder (the window was not hit)"
    assert not marker.exists()
    assert all(r == want for r in results)


@needs_chown
@pytest.mark.parametrize("owner", ["other", "us"])
def test_numba_module_race_never_imports_a_planted_module(cache, tmp_path, owner, monkeypatch):
    from lgraph.numerics import jit

    pytest.importorskip("numba")
    src = "def rhs(t, x, u, P, K, W, F):\n    return 7\n"
    _, in_file = jit._load(src, "race")
    assert in_file
    (entry,) = (cache / "numba").glob("lgraph_jit_*.py")
    marker = tmp_path / "ran"

    def plant(evil):
        (evil / "__pycache__").mkdir(mode=0o700)
        f = evil / entry.name
        f.write_text(f"open({str(marker)!r}, 'w').close()\n" + entry.read_text())
        f.chmod(0o600)

    got, met = [], []  # met: loads that met the planted folder (refused it or rewrote it)
    write = cachedir.Folder.write

    def counted(self, name, data):
        met.append(name)
        return write(self, name, data)
    monkeypatch.setattr(cachedir.Folder, "write", lambda self, name, data: counted(
        self, name, data) if name.endswith(".py") else write(self, name, data))

    def victim():
        m, in_file = jit._load(src, "race")
        if not in_file:
            met.append("refused")
        got.append(m.rhs(0, None, None, None, None, None, None))

    swaps = _race(cache, "numba", plant, victim, 300, OTHER if owner == "other" else -1)
    assert swaps > 10, "the racer did not run"
    assert met, "the victim never met the planted folder (the window was not hit)"
    assert not marker.exists()
    assert got == [7] * 300


@pytest.mark.slow
def test_numba_modules_are_executed_from_the_checked_text_and_numba_still_caches(cache):
    """The generated module is executed from the text read through the checked descriptor
    (its ``__file__`` is the checked path), and numba's ``cache=True`` still writes its cache
    next to it and loads it in a later process."""
    pytest.importorskip("numba")
    child = textwrap.dedent("""
        import json, numpy as np
        from lgraph.numerics import jit
        import numba
        src = "def rhs(t, x, u, P, K, W, F):\\n    F[0] = 2.0 * x[0]\\n    return 0\\n"
        module, in_file = jit._load(src, "cached")
        fn = numba.njit(cache=in_file)(module.rhs)
        out = np.zeros(1)
        fn(0.0, np.ones(1), np.ones(1), np.ones(1), np.ones(1), np.ones(1), out)
        print(json.dumps({"file": module.__file__, "in_file": in_file, "out": out[0],
                          "hits": sum(fn.stats.cache_hits.values())}))
    """)
    env = dict(os.environ, PYTHONPATH=str(ROOT))

    def run():
        r = subprocess.run([sys.executable, "-c", child], env=env, capture_output=True,
                           text=True, check=True, cwd=ROOT)
        return json.loads(r.stdout.strip().splitlines()[-1])

    first, second = run(), run()
    assert first["in_file"] and first["file"].startswith(str(cache / "numba"))
    assert Path(first["file"]).is_file()
    assert first["out"] == second["out"] == 2.0
    assert first["hits"] == 0 and second["hits"] == 1  # numba's own cache, loaded
    assert list((cache / "numba" / "__pycache__").glob("lgraph_jit_*.nbi"))


@needs_chown
@pytest.mark.needs_extra("numba")
def test_planted_numba_cache_files_are_deleted(cache):
    from lgraph.numerics import jit

    src = "def rhs(t, x, u, P, K, W, F):\n    return 1\n"
    module, _ = jit._load(src, "sweep")
    pyc = cache / "numba" / "__pycache__"
    planted = pyc / f"{module.__name__}.rhs-1.py311.nbi"
    planted.write_bytes(b"planted")
    os.chown(planted, OTHER, OTHER)
    linked = pyc / f"{module.__name__}.rhs-2.py311.nbi"
    linked.symlink_to(planted)
    mine = pyc / f"{module.__name__}.rhs-1.py311.nbc"
    mine.write_bytes(b"mine")
    mine.chmod(0o664)  # numba's own file under umask 002: kept (the folder is 0700)
    jit._load(src, "sweep")
    assert not planted.exists() and not linked.is_symlink() and mine.exists()


# ------------------------------------------------------------------ read-only caches
def _read_only_mount_works() -> bool:
    if not shutil.which("unshare") or not hasattr(os, "getuid") or os.getuid() != 0:
        return False
    r = subprocess.run(["unshare", "-m", "--propagation", "private", "true"],
                       capture_output=True)
    return r.returncode == 0


def _run_read_only(folder: Path, code: str, env: dict) -> subprocess.CompletedProcess:
    """Run ``code`` in a Python subprocess that sees ``folder`` as a read-only file system
    (a read-only bind mount in a private mount namespace)."""
    script = (f"mount --bind {folder} {folder} && mount -o remount,bind,ro {folder} && "
              f"exec {sys.executable} -W always::RuntimeWarning -c \"$0\"")
    return subprocess.run(["unshare", "-m", "--propagation", "private", "sh", "-c", script,
                           code], env=env, capture_output=True, text=True, cwd=ROOT,
                          timeout=600)


READ_ONLY = textwrap.dedent("""
    import sys, json
    sys.path.insert(0, "tests")
    import sympy as sp
    from lgraph import memo
    from test_blocks_named import pd_loop
    x = sp.Symbol("x")
    assert memo.remember("ro", ("old",), lambda: 1 / 0) == (x + 1) ** 2  # stored: loaded
    assert memo.remember("ro", ("new",), lambda: x + 2) == x + 2        # new: derived
    assert memo.remember("ro", ("new",), lambda: x + 2) == x + 2
    d, vals = pd_loop()
    cl = d.build()
    m = cl.compile(vals, backend="python")  # stored: loaded
    assert m.cached
    cl = d.build()
    m = cl.compile(vals, backend="python", transition=2e3)  # new: compiled, not stored
    assert not m.cached
    print(json.dumps(list(m.model.rhs(0.3, [0.1, -0.2, 0.3]))))
""")


@pytest.mark.slow
@pytest.mark.skipif(not _read_only_mount_works(), reason="needs a private mount namespace")
def test_a_read_only_cache_is_used_without_writing_with_one_warning(cache):
    assert store.remember("ro", ("old",), lambda: (sp.Symbol("x") + 1) ** 2)
    sys.path.insert(0, str(ROOT / "tests"))
    try:
        from test_blocks_named import pd_loop
    finally:
        sys.path.remove(str(ROOT / "tests"))
    d, vals = pd_loop()
    d.build().compile(vals, backend="python")  # an existing closed-loop cache
    before = sorted(p.name for p in cache.rglob("*"))
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = _run_read_only(cache, READ_ONLY, env)
    assert r.returncode == 0, r.stderr
    warned = [line for line in r.stderr.splitlines() if "RuntimeWarning" in line]
    assert len(warned) == 2, r.stderr  # one per cache folder (derived, closedloop)
    assert all("Read-only file system" in w for w in warned)
    assert sorted(p.name for p in cache.rglob("*")) == before  # nothing written
    want = list(d.build().compile(vals, backend="python", transition=2e3, cache=False)
                .model.rhs(0.3, [0.1, -0.2, 0.3]))
    assert json.loads(r.stdout.strip().splitlines()[-1]) == want


@pytest.mark.slow
@pytest.mark.skipif(not _read_only_mount_works(), reason="needs a private mount namespace")
def test_numba_backend_on_a_read_only_cache_runs_in_memory_with_one_warning(cache, tmp_path):
    pytest.importorskip("numba")
    example = ROOT / "examples" / "line_tank.toml"
    common = ["-m", "lgraph", "simulate", str(example), "--t-end", "0.01", "--input",
              "P_s=7e6"]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    ref = tmp_path / "ref.csv"
    subprocess.run([sys.executable, *common, "--backend", "python", "--output", str(ref)],
                   env=env, check=True, cwd=ROOT, capture_output=True)
    subprocess.run([sys.executable, *common, "--backend", "numba", "--output",
                    str(tmp_path / "warm.csv")], env=env, check=True, cwd=ROOT,
                   capture_output=True)  # an existing numba cache
    out = tmp_path / "out.csv"
    code = ("import sys; sys.argv = ['lgraph', *sys.argv[1:]]; "
            "from lgraph.cli.main import main; sys.exit(main())")
    script = (f"mount --bind {cache} {cache} && mount -o remount,bind,ro {cache} && "
              f"exec {sys.executable} -W always::RuntimeWarning -c \"$0\" \"$@\"")
    r = subprocess.run(["unshare", "-m", "--propagation", "private", "sh", "-c", script, code,
                        *common[2:], "--backend", "numba", "--output", str(out)],
                       env=env, capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert r.returncode == 0, r.stderr
    warned = [line for line in r.stderr.splitlines() if "RuntimeWarning" in line]
    assert len(warned) == 1 and "numba cache" in warned[0], r.stderr
    assert out.read_text() == ref.read_text()


@pytest.mark.skipif(not hasattr(os, "getuid") or os.getuid() == 0,
                    reason="root ignores file modes (the read-only mount tests cover root)")
def test_a_cache_folder_made_read_only_is_used_without_writing(cache):
    calls = []
    store.remember("ro chmod", ("old",), _square(calls))
    (cache / "derived").chmod(0o500)
    try:
        with warnings.catch_warnings(record=True) as record:
            warnings.simplefilter("always")
            store.remember("ro chmod", ("old",), _square(calls))
            store.remember("ro chmod", ("new",), _square(calls))
            store.remember("ro chmod", ("new",), _square(calls))
        assert calls == [1, 1, 1]
        assert len(_runtime_warnings(record)) == 1
    finally:
        (cache / "derived").chmod(0o700)
