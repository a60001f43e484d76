"""The house in wings: the layer rule of ``docs/architecture.md`` holds (and is caught when
broken), there is no import circle at module level, the package face is lazy, and the old
module paths still import the same modules."""

from __future__ import annotations

import importlib
import shutil
import subprocess
import sys
from pathlib import Path

import networkx as nx
import pytest

import lgraph
from lgraph import _legacy

sys.path.insert(0, str(Path(__file__).resolve().parent))
import layers

ROOT = Path(lgraph.__file__).resolve().parent


def test_the_layer_rule_holds():
    assert layers.violations(ROOT) == []


def test_every_module_is_in_a_wing():
    files = sorted(ROOT.rglob("*.py"))
    assert files
    for f in files:
        assert layers.wing(layers.module_name(f, ROOT)) in layers.LAYERS, f


def _planted(tmp_path: Path, rel: str, code: str, *, at_top: bool) -> Path:
    copy = tmp_path / "lgraph"
    shutil.copytree(ROOT, copy, symlinks=True,
                    ignore=shutil.ignore_patterns("__pycache__"))
    target = copy / rel
    text = target.read_text()
    if at_top:
        text = text.replace("from __future__ import annotations\n",
                            f"from __future__ import annotations\n\n{code}\n", 1)
    else:
        text += f"\n\ndef _planted():\n    {code}\n"
    target.write_text(text)
    return copy


@pytest.mark.parametrize(("rel", "code", "at_top", "says"), [
    ("expressions/parser.py", "from lgraph.numerics.model import NumericModel", True,
     "module-level import of lgraph.numerics.model (numerics) from the expressions wing"),
    ("graph/elements.py", "from lgraph.io.netlist import loads", False,
     "_planted imports lgraph.io.netlist (io) from the graph wing"),
    ("numerics/model.py", "from lgraph.equations.matrices import _as_rows", True,
     "imports the private name(s) _as_rows of lgraph.equations.matrices from another wing"),
    ("io/netlist.py", "from lgraph.components.hydraulic import Orifice", False,
     "the core imports lgraph.components.hydraulic"),
    ("errors.py", "from lgraph.graph.linear_graph import LinearGraph", True,
     "module-level import of lgraph.graph.linear_graph (graph) from the foundation wing"),
])
def test_a_planted_breach_is_caught(tmp_path, rel, code, at_top, says):
    found = layers.violations(_planted(tmp_path, rel, code, at_top=at_top))
    assert len(found) == 1 and says in found[0], found


def test_front_doors_are_all_in_use():
    used = {(i.module, i.scope) for i in layers.all_imports(ROOT)
            if i.where == "function" and layers.level(i.target) > layers.level(i.module)}
    assert set(layers.FRONT_DOORS) == used


def test_no_import_circle_at_module_level():
    g = layers.module_graph(ROOT)
    assert g.number_of_edges() > 100
    assert list(nx.simple_cycles(g)) == []


def _loaded(code: str) -> list[str]:
    probe = (f"{code}\nimport sys\n"
             "print('\\n'.join(sorted(sys.modules)))")
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                       timeout=120, cwd=ROOT.parent)
    assert r.returncode == 0, r.stderr
    return r.stdout.split()


HEAVY = ("scipy", "lgraph.numerics", "lgraph.blocks", "lgraph.sweeps", "numba", "matplotlib")


def test_importing_a_component_loads_no_numerics_and_no_scipy():
    mods = _loaded("import lgraph.components.hydraulic")
    assert "lgraph.components.hydraulic" in mods
    assert [m for m in mods if m.startswith(HEAVY)] == []


def test_import_lgraph_and_version_load_nothing_heavy():
    mods = _loaded("import lgraph\nfrom lgraph.cli import main\n"
                   "try:\n    main(['--version'])\nexcept SystemExit:\n    pass")
    assert [m for m in mods if m.startswith((*HEAVY, "sympy", "networkx", "numpy"))] == []


def test_the_face_resolves_every_name_lazily():
    assert sorted(lgraph.__all__) == sorted(lgraph._EXPORTS)
    for name in lgraph.__all__:
        assert getattr(lgraph, name) is not None, name
    assert lgraph.LinearGraph is importlib.import_module("lgraph.graph").LinearGraph
    assert set(lgraph.__all__) <= set(dir(lgraph))
    with pytest.raises(AttributeError, match="no attribute 'nonsense'"):
        _ = lgraph.nonsense


@pytest.mark.parametrize("old", sorted(_legacy.MOVED))
def test_old_module_paths_import_the_same_module(old):
    assert importlib.import_module(old) is importlib.import_module(_legacy.MOVED[old])


def test_old_names_on_the_package_and_old_faces():
    from lgraph import netlist  # an old submodule, now lgraph.io.netlist
    from lgraph.expressions import ValueProblem, parse_value
    from lgraph.graph import LinearGraph

    assert netlist is importlib.import_module("lgraph.io.netlist")
    assert parse_value("2*x") is not None and issubclass(ValueProblem, ValueError)
    assert LinearGraph is lgraph.LinearGraph
