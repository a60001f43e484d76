"""Errors of the user's environment (file system, network) exit 2 with what to fix, never 3
("internal error"): a read-only or unwritable output target, an existing target file that
is not UTF-8 text, ``lgraph reproduce --out FILE``, a figure that cannot be written, any
other OS error of a command, and a ``--scheduler`` that cannot be reached.

Tests run as root, which ignores file modes: a read-only target is ``open`` raising
``EROFS`` (monkeypatched) or a path under ``/proc``.
"""

from __future__ import annotations

import builtins
import errno
import sys
import types
from pathlib import Path

import pytest

from lgraph.cli import reproduce
from lgraph.cli.main import main
from lgraph.io import gallery

ROOT = Path(__file__).resolve().parents[1]
TANK = str(ROOT / "examples" / "line_tank.toml")
SIMULATE = ["simulate", TANK, "--input", "P_s=7e6", "--t-end", "0.01", "--points", "11"]


def _read_only(monkeypatch, path: str) -> None:
    """``open(path, "w"...)`` fails as on a read-only file system."""
    real = builtins.open

    def fake(file, mode="r", *args, **kwargs):
        if str(file) == path and any(c in mode for c in "wax+"):
            raise OSError(errno.EROFS, "Read-only file system", str(file))
        return real(file, mode, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", fake)


def test_read_only_output_file(tmp_path, monkeypatch, capsys):
    out = str(tmp_path / "states.csv")
    _read_only(monkeypatch, out)
    assert main([*SIMULATE, "--output", out]) == 2
    err = capsys.readouterr().err
    assert f"--output {out!r}: cannot write: Read-only file system" in err
    assert "write to a folder on another one" in err and "internal error" not in err


def test_proc_file_as_output(capsys):
    assert main([*SIMULATE, "--output", "/proc/version"]) == 2
    err = capsys.readouterr().err
    assert "--output '/proc/version': cannot write" in err and "write elsewhere" in err


def test_example_into_a_folder_that_cannot_be_written(capsys):
    assert main(["example", "line_tank", "--out", "/proc"]) == 2
    err = capsys.readouterr().err
    assert "cannot write '/proc/line_tank.toml'" in err and "--out FOLDER" in err
    assert "internal error" not in err


def test_example_over_a_file_that_is_not_utf8(tmp_path, capsys):
    target = tmp_path / "line_tank.toml"
    target.write_bytes(b"\xff\xfe not text")
    assert main(["example", "line_tank", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert f"{str(target)!r} exists and differs" in err and "--force" in err
    assert target.read_bytes() == b"\xff\xfe not text"
    assert main(["example", "line_tank", "--out", str(tmp_path), "--force"]) == 0
    assert target.read_text(encoding="utf-8") == gallery.text("line_tank")


def test_reproduce_out_is_a_file(tmp_path, monkeypatch, capsys):
    ran = []
    monkeypatch.setattr(reproduce, "figures", lambda: {"figx": lambda *a, **k: ran.append(a)})
    out = tmp_path / "figures.txt"
    out.write_text("mine", encoding="utf-8")
    assert main(["reproduce", "all", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"--out {str(out)!r} is a file, not a folder: give a folder" in err
    assert not ran and out.read_text(encoding="utf-8") == "mine"


def test_reproduce_figure_that_cannot_be_written(tmp_path, monkeypatch, capsys):
    def figure(out, *, progress):
        raise OSError(errno.ENOSPC, "No space left on device", f"{out}/figx.png")

    monkeypatch.setattr(reproduce, "figures", lambda: {"figx": figure})
    assert main(["reproduce", "figx", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert f"--out '{tmp_path}/figx.png': cannot write: No space left on device" in err
    assert "free space" in err and "internal error" not in err


def test_any_os_error_of_a_command_is_the_environment(monkeypatch, capsys):
    from lgraph.io import prebuilt

    def systems():
        raise PermissionError(errno.EACCES, "Permission denied", "/some/plugin/data")

    monkeypatch.setattr(prebuilt, "systems", systems)
    assert main(["systems"]) == 2
    err = capsys.readouterr().err
    assert "'/some/plugin/data': Permission denied; no permission" in err
    assert "not of lgraph" in err and "internal error" not in err


SWEEP = ["sweep", TANK, "--input", "P_s=7e6", "--metric", "final:P_Ctank", "--t-end", "0.01",
         "--points", "11", "--grid", "G_drain=1e-7:3e-7:2"]


def test_unreachable_scheduler_stub(tmp_path, monkeypatch, capsys):
    """dask.distributed's ``Client`` raises ``OSError`` when no scheduler answers (a stub
    here: dask is optional; the real one below when installed)."""
    def client(address, **kwargs):
        raise OSError(f"Timed out trying to connect to {address} after 30 s")

    monkeypatch.setitem(sys.modules, "distributed", types.SimpleNamespace(Client=client))
    monkeypatch.chdir(tmp_path)
    assert main([*SWEEP, "--scheduler", "tcp://nowhere.invalid:8786"]) == 2
    err = capsys.readouterr().err
    assert "--scheduler 'tcp://nowhere.invalid:8786': cannot connect" in err
    assert "drop --scheduler" in err and "internal error" not in err


def test_bad_scheduler_address_real_dask(tmp_path, monkeypatch, capsys):
    pytest.importorskip("distributed")
    import dask

    monkeypatch.chdir(tmp_path)
    with dask.config.set({"distributed.comm.timeouts.connect": "2s"}):
        assert main([*SWEEP, "--scheduler", "tcp://127.0.0.1:9"]) == 2
    err = capsys.readouterr().err
    assert "--scheduler 'tcp://127.0.0.1:9': cannot connect" in err
