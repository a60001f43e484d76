"""Writing a :class:`~lgraph.LinearGraph` (or a netlist) back as netlist TOML text.

Every element is written as a primitive element (kind ``A``, ``T``, ``D``, sources, two-ports)
with its value or law, so the file reads back into a graph with the same state equations; an
element made by a component keeps its provenance in its ``description``. Numbers are written
with the shortest decimal that reads back as the same double. Laws are written in the element's
own ``across``/``through`` variables, in the form the element was given (a law derived by exact
inversion is not written twice).

Examples
--------
>>> import lgraph
>>> from lgraph import netlist
>>> g = lgraph.LinearGraph("RC")
>>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
>>> _ = g.add_D("R", "electrical", ("a", "b"), 1000.0)
>>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
>>> text = netlist.dumps(g, parameters={"C": 1e-6})
>>> print(text.splitlines()[0])
format_version = 1
>>> netlist.loads(text).formulate().rhs == g.formulate().subs({"C": 1e-6}).rhs
True
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import sympy as sp
from sympy.printing.str import StrPrinter

from lgraph.domains import REFERENCE
from lgraph.errors import NetlistError
from lgraph.expressions.parser import ACROSS, THROUGH

if TYPE_CHECKING:  # pragma: no cover
    from lgraph.graph.linear_graph import LinearGraph
    from lgraph.io.netlist import Netlist

__all__ = ["FORMAT_VERSION", "dump", "dumps", "expression_text"]

#: The netlist format version written by :func:`dumps` and accepted by the loader.
FORMAT_VERSION = 1


class _Printer(StrPrinter):
    """sympy's string printer, with doubles in shortest round-trip form and no constant that
    the netlist parser would read as a symbol (``E`` is written ``exp(1)``)."""

    def _print_Float(self, expr):
        if expr._prec == 53:
            return repr(float(expr))
        return super()._print_Float(expr)

    def _print_Exp1(self, expr):
        return "exp(1)"

    def _print_NumberSymbol(self, expr):
        raise NetlistError(f"the constant {expr} cannot be written in a netlist; give its value")


def expression_text(expr: sp.Expr) -> str:
    """An expression as netlist text that the netlist parser reads back to the same value."""
    return _Printer().doprint(expr)


def _toml(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise NetlistError(f"cannot write the non-finite number {v!r} in a netlist")
        return repr(v)
    if isinstance(v, str):
        # a JSON string is a TOML basic string, except that TOML also refuses a raw DEL
        return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} in a netlist")  # pragma: no cover


def _value(expr: sp.Expr, own: Mapping[sp.Symbol, sp.Symbol]) -> Any:
    e = expr.xreplace(dict(own))
    if isinstance(e, sp.Integer):
        return int(e)
    if isinstance(e, sp.Float) and e._prec == 53:
        return float(e)
    return expression_text(e)


def _node(key: str) -> str:
    return REFERENCE if key.startswith(f"{REFERENCE}@") else key


def _element_table(el) -> dict[str, Any]:
    doms = [e.domain.name for e in el.edges]
    nodes = [[_node(e.a), _node(e.b)] for e in el.edges]
    out: dict[str, Any] = {
        "name": el.name,
        "kind": el.kind.value,
        "domain": doms[0] if len(set(doms)) == 1 else doms,
        "nodes": nodes if el.is_two_port else nodes[0],
    }
    own = {} if el.is_two_port else {el.edge.across: ACROSS, el.edge.through: THROUGH}
    derived = str(el.info.get("derived", ""))
    if el.value is not None:
        out["value"] = _value(el.value, own)
    if el.law is not None and not derived.startswith("law"):
        out["law"] = _value(el.law, own)
    if el.admittance is not None and not derived.startswith("admittance"):
        out["admittance"] = _value(el.admittance, own)
    if el.info.get("description"):
        out["description"] = str(el.info["description"])
    elif el.info.get("component"):
        out["description"] = (f"from component {el.info['component']} "
                              f"{el.info.get('instance', '')!r}").rstrip()
    return out


def dumps(graph: LinearGraph | Netlist, *, parameters: Mapping[str, float] | None = None,
          description: str | None = None) -> str:
    """The netlist TOML text of a graph (see ``docs/netlist.md``).

    Parameters
    ----------
    graph : LinearGraph or Netlist
        A netlist brings its own ``[parameters]`` and description.
    parameters : mapping, optional
        Numeric values written to ``[parameters]`` (replace a netlist's own).
    description : str, optional

    Returns
    -------
    str
        Text that :func:`lgraph.io.netlist.loads` reads back into a graph with the same
        equations.

    Raises
    ------
    NetlistError
        If a parameter value is not a finite number.
    """
    from lgraph.io.netlist import Netlist

    if isinstance(graph, Netlist):
        parameters = graph.parameters if parameters is None else parameters
        description = graph.description if description is None else description
        graph = graph.graph
    lines = [f"format_version = {FORMAT_VERSION}", f"name = {_toml(graph.name)}"]
    if description:
        lines.append(f"description = {_toml(description)}")
    if graph.declared_inputs:
        lines.append(f"inputs = {_toml(list(graph.declared_inputs))}")
    if graph.kept:
        lines.append(f"keep = {_toml(list(graph.kept))}")
    for key, flag in (("prefer_tree", True), ("prefer_link", False)):
        chosen = [n for n, v in graph.tree_preferences.items() if v is flag]
        if chosen:
            lines.append(f"{key} = {_toml(chosen)}")
    problems = []
    params = {}
    for k, v in (parameters or {}).items():
        try:
            params[str(k)] = float(v)
        except (TypeError, ValueError):
            problems.append(f"parameter {k!r}: {v!r} is not a number")
    if problems:
        raise NetlistError(problems)
    if params:
        lines += ["", "[parameters]", *(f"{k} = {_toml(v)}" for k, v in params.items())]
    for el in graph.elements:
        lines += ["", "[[element]]", *(f"{k} = {_toml(v)}" for k, v in _element_table(el).items())]
    for d in graph.displacements:
        lines += ["", "[[displacement]]", f"name = {_toml(d.name)}", f"domain = {_toml(d.domain)}",
                  f"nodes = {_toml([_node(d.a), _node(d.b)])}"]
    for d in graph.definitions:
        lines += ["", "[[definition]]", f"name = {_toml(d.name)}",
                  f"value = {_toml(_value(d.expr, {}))}"]
        lines += [f"{k} = {_toml(v)}" for k, v in (("unit", d.unit),
                                                   ("description", d.description)) if v]
    if graph.variable_names:
        lines += ["", "[names]", *(f"{k} = {_toml(v)}" for k, v in graph.variable_names.items())]
    return "\n".join(lines) + "\n"


def dump(graph: LinearGraph | Netlist, path: str | Path, *,
         parameters: Mapping[str, float] | None = None, description: str | None = None) -> None:
    """Write :func:`dumps` of ``graph`` to the file ``path`` (same options)."""
    text = dumps(graph, parameters=parameters, description=description)
    Path(path).write_text(text, encoding="utf-8")
