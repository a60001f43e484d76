"""The layer rule of ``docs/architecture.md`` ("Layers"), as code: which wing a module belongs
to, every import of every module (read from its syntax tree, nothing is imported), and the
violations of the rule. ``tests/test_layers.py`` holds the rule against the package and
against a copy with a planted upward import.

Run it to see the import structure: ``python tests/layers.py`` prints the layers, the upward
imports through front doors and any violation.
"""

from __future__ import annotations

import ast
import os
from dataclasses import dataclass
from pathlib import Path

#: The wings, lowest first. A module-level import goes to its own wing or a lower one.
LAYERS = ("foundation", "expressions", "display", "equations", "graph", "formulation", "io",
          "numerics", "blocks", "sweeps", "export", "cli", "face")

#: Top-level modules of the foundation (everything else at the top level is a wing).
FOUNDATION = {"errors", "kinds", "domains", "constraints", "progress", "collector", "cachedir",
              "memo", "version", "_legacy"}

#: Imports inside a function that may go up: the front doors, each a reviewed decision.
#: (module, function or method qualname) -> why the door is there.
FRONT_DOORS: dict[tuple[str, str], str] = {
    ("lgraph.graph.linear_graph", "LinearGraph.normal_tree"):
        "the builder's one-call path to its normal tree (formulation wing)",
    ("lgraph.graph.linear_graph", "LinearGraph.formulate"):
        "the builder's one-call path to its state equations (formulation wing)",
    ("lgraph.graph.linear_graph", "LinearGraph.to_netlist"):
        "a graph writes itself as a netlist (io wing)",
}


@dataclass(frozen=True)
class Import:
    """One import statement's target as seen from ``module``."""

    module: str          # the importing module
    target: str          # the imported module (``from X import y``: X, or X.y if y is a module)
    names: tuple[str, ...]
    where: str           # "module", "function" or "typecheck"
    scope: str           # qualname of the enclosing function ("" at module level)
    line: int


def module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def wing(module: str) -> str:
    """The wing of ``lgraph.x...`` (``"face"`` for the package itself)."""
    parts = module.split(".")
    if parts[0] != "lgraph":
        return "outside"
    if len(parts) == 1:
        return "face"
    if parts[1] == "__main__":
        return "cli"
    if parts[1] in FOUNDATION:
        return "foundation"
    return parts[1] if parts[1] in LAYERS else "unknown"


def level(module: str) -> int:
    w = wing(module)
    return LAYERS.index(w) if w in LAYERS else -1


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports_of(path: Path, root: Path, modules: set[str]) -> list[Import]:
    """Every import in one file, with where it stands."""
    module = module_name(path, root)
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    out: list[Import] = []

    def visit(node: ast.AST, where: str, scope: list[str]) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                inner = "function" if not isinstance(child, ast.ClassDef) else where
                visit(child, inner, [*scope, child.name])
                continue
            if isinstance(child, ast.Lambda):
                visit(child, "function", scope)
                continue
            if (isinstance(child, ast.If) and where == "module"
                    and "TYPE_CHECKING" in ast.unparse(child.test)):
                for b in child.body:
                    visit(ast.Module(body=[b], type_ignores=[]), "typecheck", scope)
                for b in child.orelse:
                    visit(ast.Module(body=[b], type_ignores=[]), where, scope)
                continue
            if isinstance(child, ast.ImportFrom):
                target = _resolve(module, path.name == "__init__.py", child)
                names = tuple(a.name for a in child.names)
                subs = [f"{target}.{n}" for n in names if f"{target}.{n}" in modules]
                for t in subs or [target]:
                    out.append(Import(module, t, names, where, ".".join(scope), child.lineno))
                if subs and len(subs) < len(names):
                    out.append(Import(module, target, names, where, ".".join(scope),
                                      child.lineno))
            elif isinstance(child, ast.Import):
                for a in child.names:
                    out.append(Import(module, a.name, (), where, ".".join(scope),
                                      child.lineno))
            visit(child, where, scope)

    visit(tree, "module", [])
    return out


def all_imports(root: Path) -> list[Import]:
    """Every import of every module under ``root`` (the ``lgraph`` folder)."""
    # os.walk does not follow symbolic links: a checkout that links components/ into lgraph/
    # (a git worktree set up for development) is scanned as the clone is
    files = sorted(Path(d) / n for d, _, names in os.walk(root) for n in names if n.endswith(".py"))
    modules = {module_name(f, root) for f in files}
    out: list[Import] = []
    for f in files:
        out.extend(imports_of(f, root, modules))
    return out


def _is_private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def violations(root: Path, front_doors: dict[tuple[str, str], str] | None = None) -> list[str]:
    """Every breach of the layer rule under ``root``, one line each (empty: the rule holds)."""
    doors = FRONT_DOORS if front_doors is None else front_doors
    out = []
    for imp in all_imports(root):
        if not imp.target.startswith("lgraph"):
            continue
        here = f"{imp.module}:{imp.line}"
        tw = wing(imp.target)
        if imp.target.split(".")[:2] in (["lgraph", "components"], ["lgraph", "systems"]):
            out.append(f"{here}: the core imports {imp.target} (components and systems reach "
                       "the core through entry points only)")
            continue
        if tw in ("unknown",) or wing(imp.module) == "unknown":
            out.append(f"{here}: {imp.module} or {imp.target} is in no wing (add it to one)")
            continue
        if imp.where == "typecheck":
            continue
        up = level(imp.target) > level(imp.module)
        if up and imp.where == "module":
            out.append(f"{here}: module-level import of {imp.target} ({tw}) from the "
                       f"{wing(imp.module)} wing goes up")
        elif up and imp.where == "function" and (imp.module, imp.scope) not in doors:
            out.append(f"{here}: {imp.scope} imports {imp.target} ({tw}) from the "
                       f"{wing(imp.module)} wing: upward imports inside a function only "
                       "through a listed front door (tests/layers.py FRONT_DOORS)")
        if tw != wing(imp.module) and wing(imp.module) != "face":
            private = [n for n in imp.names if _is_private(n)]
            if private:
                out.append(f"{here}: imports the private name(s) {', '.join(private)} of "
                           f"{imp.target} from another wing")
    return out


def module_graph(root: Path):
    """The module-level import graph (networkx DiGraph) of ``root``'s modules."""
    import networkx as nx

    g = nx.DiGraph()
    for imp in all_imports(root):
        if imp.where == "module" and imp.target.startswith("lgraph"):
            g.add_edge(imp.module, imp.target)
    return g


if __name__ == "__main__":
    root = Path(__file__).resolve().parents[1] / "lgraph"
    for line in violations(root) or ["the layer rule holds"]:
        print(line)
