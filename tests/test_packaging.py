"""The distribution stands alone: every package and the examples ship in the wheel, with the
license; ``lgraph example`` writes the shipped examples out; nothing points at team folders."""

import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path
from types import SimpleNamespace

import pytest

from lgraph.cli.main import main
from lgraph.io import gallery

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


#: Repository folder -> the import package it installs as (pyproject's package-dir).
HOMES = {"lgraph": "lgraph", "components": "lgraph.components", "systems": "lgraph.systems"}


def _source_packages() -> set[str]:
    out = set()
    for top, home in HOMES.items():
        for init in (ROOT / top).rglob("__init__.py"):
            out.add(".".join([home, *init.parent.relative_to(ROOT / top).parts]))
    return out


def test_package_dir_maps_the_library_folders_under_lgraph():
    mapping = PYPROJECT["tool"]["setuptools"]["package-dir"]
    assert mapping == {"lgraph.examples": "examples", "lgraph.components": "components",
                       "lgraph.systems": "systems"}
    assert PYPROJECT["project"]["name"] != "lgraph"  # taken on the index by another project
    for group in ("lgraph.components", "lgraph.systems", "lgraph.reproductions"):
        for target in PYPROJECT["project"]["entry-points"][group].values():
            assert target.startswith("lgraph."), target


def test_every_package_is_listed():
    listed = set(PYPROJECT["tool"]["setuptools"]["packages"])
    missing = (_source_packages() | {"lgraph.examples"}) - listed
    assert not missing, f"add {sorted(missing)} to [tool.setuptools] packages in pyproject.toml"
    assert listed <= _source_packages() | {"lgraph.examples"}


def test_license_matches_metadata():
    assert PYPROJECT["project"]["license"] == "MIT"
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License") and "lgraph developers" in text


def test_all_extra_covers_the_optional_test_dependencies():
    extras = PYPROJECT["project"]["optional-dependencies"]
    name = PYPROJECT["project"]["name"]
    assert extras["all"] == [f"{name}[plot,control,pandas,fast,progress,fmi]"]
    assert not any(d.startswith("ruff") for d in extras["test"])
    assert any(d.startswith("ruff") for d in extras["dev"])


def test_nothing_points_at_the_team_folder():
    offenders = []
    for p in [ROOT / "README.md", *ROOT.glob("docs/*.md"), *ROOT.glob("lgraph/**/*.py"),
              *ROOT.glob("components/**/*.py"), *ROOT.glob("examples/*")]:
        if p.is_file() and ("../shared" in p.read_text() or "/work/shared" in p.read_text()):
            offenders.append(str(p.relative_to(ROOT)))
    assert offenders == []


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "-w",
                        str(out), str(ROOT)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    (whl,) = out.glob("lgraph_dynamics-*.whl")
    with zipfile.ZipFile(whl) as z:
        return set(z.namelist())


def test_wheel_ships_examples_license_and_packages(wheel):
    for name in gallery.names():
        assert f"lgraph/examples/{gallery.filename(name)}" in wheel
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in wheel)
    for pkg in _source_packages():
        assert pkg.replace(".", "/") + "/__init__.py" in wheel
    assert "lgraph/py.typed" in wheel
    tops = {n.split("/")[0] for n in wheel if not n.split("/")[0].endswith(".dist-info")}
    assert tops == {"lgraph"}, f"the wheel installs top-level {sorted(tops)}"


def test_example_command_writes_and_lists(tmp_path, capsys, monkeypatch):
    # the listing as a user runs it (a fresh process), the rest through main() in this one
    r = subprocess.run([sys.executable, "-m", "lgraph", "example"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "line_tank" in r.stdout
    monkeypatch.chdir(tmp_path)

    def run(*args):
        capsys.readouterr()
        try:
            code = main(["example", *args])
        except SystemExit as exc:  # argparse's usage errors, as the process would exit
            code = exc.code
        out = capsys.readouterr()
        return SimpleNamespace(returncode=code, stdout=out.out, stderr=out.err)

    assert run("line_tank").returncode == 0
    assert (tmp_path / "line_tank.toml").read_text() == (ROOT / "examples" /
                                                         "line_tank.toml").read_text()
    assert run("line_tank").returncode == 0  # same content: nothing to do
    (tmp_path / "line_tank.toml").write_text("# my edits\n")
    r = run("line_tank")
    assert r.returncode == 2 and "--force" in r.stderr
    assert (tmp_path / "line_tank.toml").read_text() == "# my edits\n"
    assert run("line_tank", "--force").returncode == 0
    r = run("no_such")
    assert r.returncode == 2 and "available examples" in r.stderr and "line_tank" in r.stderr
    r = run("line_tank", "--out", "missing/folder")
    assert r.returncode == 2 and "does not exist" in r.stderr
