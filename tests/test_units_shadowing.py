"""A user's own ``components/`` or ``systems/`` folder in the working directory.

Python imports a top-level package from the current folder first. lgraph's library installs
inside its own package (``lgraph.components``, ``lgraph.systems``), so a user's folder of
either name is the user's and nothing else: lgraph's netlists and prebuilt systems load as
usual, and ``import components`` gives the user's package.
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


@pytest.mark.slow
@pytest.mark.parametrize("init", [True, False], ids=["package", "namespace"])
def test_own_components_folder_is_the_users_own(folder, init):
    own = folder / "components"
    own.mkdir()
    if init:
        (own / "__init__.py").write_text("MARK = 'the user package'\n")
    code = ("from lgraph.io import netlist; import components, lgraph.components, sys; "
            "print(netlist.load('n.toml').name); "
            "print(str(components.__path__[0]) == sys.argv[1], "
            "str(lgraph.components.__path__[0]) != sys.argv[1])")
    r = run(folder, "-c", code, str(own))
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["n", "True", "True"]
    cli = run(folder, "-m", "lgraph", "equations", "n.toml")
    assert cli.returncode == 0, cli.stderr


def test_own_systems_folder_is_the_users_own(folder):
    own = folder / "systems"
    own.mkdir()
    (own / "__init__.py").write_text("MARK = 'the user package'\n")
    r = run(folder, "-m", "lgraph", "equations", "servo")
    assert r.returncode == 0, r.stderr
    assert "P_1" in r.stdout
    r = run(folder, "-c", "import systems; print(systems.MARK)")
    assert r.stdout.strip() == "the user package"
