"""A user's own ``components/`` or ``systems/`` folder in the working directory.

Python imports a top-level package from the current folder first; lgraph must refuse with the
folder that shadows its library and how to fix it, instead of failing with
``No module named 'components.hydraulic'`` (or silently importing the user's code).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

NETLIST = """
[[element]]
name = "Ps"
kind = "hydraulic.PressureSource"
nodes = ["s", "ground"]
p = "P_s"

[[element]]
name = "O"
kind = "hydraulic.LaminarResistance"
nodes = ["s", "ground"]
R = 1e9
"""


def run(cwd: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=120)


@pytest.fixture
def folder(tmp_path):
    (tmp_path / "n.toml").write_text(NETLIST)
    return tmp_path


def test_netlist_loads_without_a_shadowing_folder(folder):
    r = run(folder, "-c", "from lgraph import netlist; print(netlist.load('n.toml').name)")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "n"


@pytest.mark.parametrize("init", [True, False], ids=["package", "namespace"])
def test_own_components_folder_is_named_in_the_error(folder, init):
    own = folder / "components"
    own.mkdir()
    if init:
        (own / "__init__.py").write_text("MARK = 'the user package'\n")
    code = "from lgraph import netlist; netlist.load('n.toml')"
    r = run(folder, "-c", code)
    shadowed = run(folder, "-c", "import components, sys; "
                   "sys.exit(0 if str(components.__path__[0]).startswith(sys.argv[1]) else 1)",
                   str(folder))
    if shadowed.returncode != 0:
        pytest.skip("this installation imports lgraph's components first")
    assert r.returncode != 0
    assert "No module named" not in r.stderr
    assert f"the folder '{own.resolve()}' shadows lgraph's package 'components'" in r.stderr
    assert "Rename your folder" in r.stderr
    cli = run(folder, "-m", "lgraph", "equations", "n.toml")
    assert cli.returncode == 2, cli.stderr
    assert "shadows lgraph's package 'components'" in cli.stderr
    assert "internal error" not in cli.stderr


def test_own_systems_folder_is_named_in_the_error(folder):
    own = folder / "systems"
    own.mkdir()
    (own / "__init__.py").write_text("")
    r = run(folder, "-m", "lgraph", "equations", "servo")
    assert r.returncode == 2, r.stderr
    assert f"the folder '{own.resolve()}' shadows lgraph's package 'systems'" in r.stderr
