"""Reading ``[[subsystem]]`` definitions (before any instance is expanded): names, ports,
parameters with defaults or required, the elements and displacements they hold, and the checks
that need no instance (every parameter used, no node name that flattening would merge, no
subsystem that uses itself). :mod:`lgraph.io.subsystems` expands the instances
(``docs/netlist.md``, "Subsystems").

Examples
--------
>>> found = []
>>> subs = _read([{"name": "RC", "ports": ["a"], "parameters": {"R": 1.0},
...                "element": [{"name": "R", "kind": "D", "domain": "electrical",
...                             "nodes": ["a", "b"], "value": "R"}]}], found.append)
>>> sorted(subs), found
(['RC'], [])
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from lgraph.domains import REFERENCE

__all__ = ["INSTANCE_KEYS", "SUBSYSTEM_KEYS", "Bad", "Subsystem"]

SUBSYSTEM_KEYS = {"name", "description", "ports", "parameters", "required", "element",
                  "displacement"}
INSTANCE_KEYS = {"name", "subsystem", "nodes", "description"}
_DISPLACEMENT_KEYS = {"name", "domain", "nodes", "description"}
_NOT_PARAMETERS = {"name", "kind", "domain", "nodes", "description"}  # fields never substituted
_IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
_RESERVED = {"t", "pi", "across", "through", REFERENCE}

Bad = Callable[..., None]


@dataclass
class Subsystem:
    """A ``[[subsystem]]`` definition as read (before any instance is expanded)."""

    name: str
    ports: list[str]
    defaults: dict[str, Any]  # name -> default as written (required ones absent)
    order: list[str]  # every parameter, in order
    elements: list[Any]
    displacements: list[Any]
    description: str = ""
    uses: set[str] = field(default_factory=set)


def _read(raw: Any, bad: Bad) -> dict[str, Subsystem]:
    """The ``[[subsystem]]`` definitions by name; each with a problem is reported (all of its
    problems) and left out."""
    if not isinstance(raw, list):
        bad("[[subsystem]] must be an array of tables")
        return {}
    out: dict[str, Subsystem] = {}
    for i, spec in enumerate(raw):
        if not isinstance(spec, Mapping) or not isinstance(spec.get("name"), str):
            bad(f"subsystem #{i + 1} must be a table with a name")
            continue
        found: list[str] = []
        sub = _definition(spec, out, found)
        for msg in found:
            bad(msg)
        if sub is not None:
            out[sub.name] = sub
    return out


def _definition(spec: Mapping[str, Any], known: Mapping[str, Subsystem],
                found: list[str]) -> Subsystem | None:
    """One subsystem definition, its problems appended to ``found``; None if it cannot be
    used (a wrong ``subsystem`` field of an element is reported, the definition kept)."""
    bad = found.append
    name = spec["name"]
    where = f"subsystem {name!r}"
    if not _IDENT.fullmatch(name):
        bad(f"{where}: the name must be letters, digits and '_', starting with a letter")
    if name in known:
        bad(f"{where} is defined twice; give each subsystem its own name")
    for k in sorted(set(spec) - SUBSYSTEM_KEYS):
        bad(f"{where}: unknown key {k!r}; allowed: {', '.join(sorted(SUBSYSTEM_KEYS))}")
    ports = _ports(where, spec.get("ports", []), bad)
    params, order = _parameter_order(where, spec, bad)
    elements = spec.get("element", [])
    disps = spec.get("displacement", [])
    if not isinstance(elements, list) or not elements:
        bad(f"{where}: needs at least one [[subsystem.element]]")
        elements = []
    if not isinstance(disps, list):
        bad(f"{where}: [[subsystem.displacement]] must be an array of tables")
        disps = []
    _check_uses(where, params, order, elements, disps, bad)
    if found:
        return None
    sub = Subsystem(name, list(ports), dict(params), order, elements, disps,
                    str(spec.get("description", "")))
    sub.uses = {e["subsystem"] for e in elements
                if isinstance(e, Mapping) and isinstance(e.get("subsystem"), str)}
    for e in elements:
        if isinstance(e, Mapping) and "subsystem" in e and not isinstance(e["subsystem"], str):
            bad(f"{where}: element {e.get('name')!r}: subsystem must be a subsystem's "
                f"name, got {e['subsystem']!r}")
    return sub


def _ports(where: str, ports: Any, bad: Bad) -> list[str]:
    if not isinstance(ports, list) or not all(isinstance(p, str) for p in ports):
        bad(f"{where}: ports must be a list of node names, got {ports!r}")
        return []
    for p in ports:
        if p == REFERENCE or "@" in p or "." in p or not p:
            bad(f"{where}: port {p!r} is not allowed ('ground' is everywhere the "
                "reference node; ports have no '@' or '.')")
    if len(set(ports)) != len(ports):
        bad(f"{where}: a port is listed twice in {ports!r}")
    return ports


def _parameter_order(where: str, spec: Mapping[str, Any],
                     bad: Bad) -> tuple[Mapping[str, Any], list[str]]:
    """The parameters with defaults and the order of all (defaults first, then required)."""
    params = spec.get("parameters", {})
    required = spec.get("required", [])
    if not isinstance(params, Mapping):
        bad(f"{where}: parameters must be a table of name = default")
        params = {}
    if not isinstance(required, list) or not all(isinstance(r, str) for r in required):
        bad(f"{where}: required must be a list of parameter names")
        required = []
    order = [*map(str, params), *required]
    for p in order:
        if not _IDENT.fullmatch(p) or p in _RESERVED or p in INSTANCE_KEYS | {"kind"}:
            bad(f"{where}: {p!r} cannot be a parameter name (names are identifiers; "
                f"{', '.join(sorted(_RESERVED | INSTANCE_KEYS | {'kind'}))} are taken)")
    for p in sorted({p for p in order if order.count(p) > 1}):
        bad(f"{where}: parameter {p!r} is both given a default and listed as required")
    return params, order


def _check_uses(where: str, params: Mapping[str, Any], order: list[str], elements: list[Any],
                disps: list[Any], bad: Bad) -> None:
    """Every parameter used, node names that cannot collide, displacements named apart."""
    tokens = {t for e in elements if isinstance(e, Mapping) for k, v in e.items()
              if k not in _NOT_PARAMETERS | {"subsystem"} for t in _tokens(v)}
    for p in order:
        if p not in tokens and not any(p in _tokens(params.get(q)) for q in order if q != p):
            bad(f"{where}: parameter {p!r} is not used by any of its elements; remove it "
                "or fix its name")
    for msg in _dotted_nodes(where, elements, disps):
        bad(msg)
    for d in disps:
        if isinstance(d, Mapping) and d.get("name") in order:
            bad(f"{where}: displacement {d['name']!r} has the name of one of its "
                "parameters; rename one of them")


def _dotted_nodes(where: str, elements: list[Any], disps: Any) -> list[str]:
    """Internal node names with a '.': flattened, ``b.m`` of this subsystem and node ``m`` of
    its instance ``b`` would both be ``<instance>.b.m`` (one node where two were meant)."""
    instances = {e.get("name"): e.get("subsystem") for e in elements
                 if isinstance(e, Mapping) and "subsystem" in e}
    out = []
    tables = [("element", e) for e in elements] + [
        ("displacement", d) for d in (disps if isinstance(disps, list) else [])]
    for what, e in tables:
        if not isinstance(e, Mapping):
            continue
        for n in sorted(x for x in _leaves(e.get("nodes")) if "." in x):
            head, _, tail = n.partition(".")
            clash = (f"the node {tail!r} of its instance {head!r} (subsystem "
                     f"{instances[head]!r})" if head in instances else
                     f"a node {tail!r} of an instance named {head!r}")
            out.append(f"{where}: {what} {e.get('name')!r}: node {n!r} has a '.', which "
                       f"separates an instance from its nodes once flattened: it would be the "
                       f"same node as {clash}; rename it without '.' (e.g. "
                       f"{n.replace('.', '_')!r})")
    return out


def _cycles(subs: dict[str, Subsystem], bad: Bad) -> bool:
    """Report every subsystem that uses itself, directly or through others."""
    import networkx as nx

    g = nx.DiGraph()
    g.add_nodes_from(subs)
    g.add_edges_from((s.name, u) for s in subs.values() for u in s.uses if u in subs)
    found = False
    # one cycle per strongly connected component (enumerating every cycle could take
    # exponential time on a hostile file)
    for comp in sorted(sorted(c) for c in nx.strongly_connected_components(g)
                        if len(c) > 1 or g.has_edge(next(iter(c)), next(iter(c)))):
        found = True
        sg, u0 = g.subgraph(comp), comp[0]  # a shortest cycle through the first name
        cyc = min(([u0, *nx.shortest_path(sg, v, u0)[:-1]] for v in sorted(sg.successors(u0))),
                  key=len)
        path = " -> ".join(f"{n!r}" for n in [*cyc, cyc[0]])
        bad(f"subsystem {cyc[0]!r} uses itself ({path}); a subsystem cannot contain itself")
    return found


def _sizes(subs: dict[str, Subsystem]) -> dict[str, int]:
    """Flattened element count of each subsystem (no cycles)."""
    memo: dict[str, int] = {}

    def size(n: str) -> int:
        if n not in memo:
            memo[n] = sum(size(e["subsystem"]) if isinstance(e, Mapping) and isinstance(
                e.get("subsystem"), str) and e["subsystem"] in subs else 1
                for e in subs[n].elements)
        return memo[n]

    for n in subs:
        size(n)
    return memo


def _tokens(v: Any) -> set[str]:
    """The names written in a field (strings, nested lists and tables)."""
    return {t for leaf in _leaves(v) for t in _IDENT.findall(leaf)}


def _leaves(v: Any) -> set[str]:
    if isinstance(v, Mapping):
        return set().union(*(_leaves(x) for x in v.values())) if v else set()
    if isinstance(v, list | tuple):
        return set().union(*(_leaves(x) for x in v)) if v else set()
    return {str(v)} if isinstance(v, str) else set()
