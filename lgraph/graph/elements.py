"""Elements of a linear graph and their edges.

A one-port element is one oriented edge ``a -> b`` of one domain: across = v_a - v_b, the through
variable flows from ``a`` to ``b`` inside the element, power in = across * through.

Each element has a :class:`~lgraph.kinds.Kind` (``A``, ``T``, ``D``, ``across_source``,
``through_source``, ``transformer``, ``gyrator``); the kind states the elemental law and the
meaning of the element's value (C, L, R, the source value, the ratio N or the modulus G).

Two-ports have one edge per port; each port's through variable enters at its first node, so
power flows in at both ports and the ideal two-port is lossless (across1 through1 + across2
through2 = 0).
"""

from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass, field

import sympy as sp

from lgraph.constraints import Constraint
from lgraph.domains import DOMAINS, REFERENCE, Domain, reference_node
from lgraph.expressions.inverse import invert_law
from lgraph.expressions.parser import ACROSS, THROUGH, ValueProblem, parse_value
from lgraph.expressions.units import element_value_unit
from lgraph.kinds import KINDS, ONE_PORT_KINDS, TWO_PORT_KINDS, Kind

__all__ = ["KINDS", "ONE_PORT_KINDS", "TWO_PORT_KINDS", "Edge", "Element", "Kind",
           "make_element"]

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
#: Kinds whose value must be positive, and those whose value must not be zero.
_POSITIVE = (Kind.A, Kind.T, Kind.D)
_NONZERO = (Kind.TRANSFORMER, Kind.GYRATOR)


def _as_kind(obj, kind) -> None:
    """Store ``kind`` on a frozen dataclass as a :class:`Kind` (a kind string is accepted)."""
    k = Kind.parse(kind)
    if k is None:
        raise ValueError(f"unknown element kind {kind!r}; use one of {', '.join(KINDS)}")
    object.__setattr__(obj, "kind", k)


@dataclass(frozen=True)
class Edge:
    """One oriented edge of the graph (a one-port, or one port of a two-port).

    Attributes
    ----------
    id : str
        ``"R1"`` for a one-port, ``"X1.1"`` / ``"X1.2"`` for the ports of a two-port.
    element : str
        Owning element's name.
    kind : Kind
        The element's kind (a ``str`` enumeration: compares equal to ``"A"``, ``"D"``...).
    port : int or None
        1 or 2 for a two-port, ``None`` otherwise.
    domain : Domain
    a, b : str
        Internal node keys (reference nodes are ``"ground@<domain>"``).
    across, through : sympy.Symbol
        The edge's variables, e.g. ``P_C1`` / ``Q_C1`` or ``P_X1_1`` / ``Q_X1_1``.
    """

    id: str
    element: str
    kind: str
    port: int | None
    domain: Domain
    a: str
    b: str
    across: sp.Symbol
    through: sp.Symbol

    def __post_init__(self):
        _as_kind(self, self.kind)


@dataclass(frozen=True)
class Element:
    """An element of a linear graph (use :class:`lgraph.LinearGraph` to create them).

    Attributes
    ----------
    name : str
    kind : Kind
        One of :data:`KINDS` (a ``str`` enumeration: ``el.kind == "A"`` holds for an A-type).
    edges : tuple of Edge
        One edge, or two for a two-port.
    value : sympy.Expr or None
        C, L, R, the source value, the ratio or the modulus (``across``/``through`` replaced by
        the element's own variables).
    law : sympy.Expr or None
        D-type impedance: across as a function of ``through`` (own variables substituted).
    admittance : sympy.Expr or None
        D-type admittance: through as a function of ``across``.
    info : dict
        Free-form provenance (e.g. the component class that made the element).
    constraints : tuple of Constraint
        Range constraints on a symbolic value (a capacitance must be positive), checked when
        its symbols get numbers (see :mod:`lgraph.constraints`).
    """

    name: str
    kind: str
    edges: tuple[Edge, ...]
    value: sp.Expr | None = None
    law: sp.Expr | None = None
    admittance: sp.Expr | None = None
    info: dict = field(default_factory=dict, compare=False)
    constraints: tuple[Constraint, ...] = field(default=(), compare=False)

    def __post_init__(self):
        _as_kind(self, self.kind)

    @property
    def edge(self) -> Edge:
        """The single edge of a one-port."""
        return self.edges[0]

    @property
    def is_two_port(self) -> bool:
        """True for transformers and gyrators."""
        return len(self.edges) == 2

    @property
    def law_form(self) -> str | None:
        """Which forms of a D-type's law are known: ``"impedance"`` (across = g(through)
        only), ``"admittance"`` (through = h(across) only) or ``"both"`` (a linear R, or a law
        given or derived in both forms); ``None`` for the other kinds."""
        if self.kind is not Kind.D:
            return None
        if self.value is not None or (self.law is not None and self.admittance is not None):
            return "both"
        return "impedance" if self.law is not None else "admittance"


def _node_key(node: object, domain: str) -> str:
    name = str(node)
    return reference_node(domain) if name == REFERENCE else name


def _shown(v: sp.Expr) -> str:
    """``v`` as a message shows it; a large one cut short (sympy sorts the terms of a sum to
    print it, which costs more than deriving with it)."""
    from lgraph.expressions.builder import measure

    n = measure(v)[0]
    return str(v) if n <= 500 else f"(an expression of {n} nodes)"


def make_element(
    name: object,
    kind: object,
    domain: object,
    nodes: object,
    value: object = None,
    *,
    law: object = None,
    admittance: object = None,
    info: dict | None = None,
) -> tuple[Element | None, list[str]]:
    """Build an element, returning it and the list of its problems (all of them).

    Returns ``(None, problems)`` when the element cannot be built. See
    :meth:`lgraph.LinearGraph.add_element` for the meaning of the arguments.
    """
    problems: list[str] = []
    kind_given = kind
    label = f"element {name!r}"
    if not isinstance(name, str) or not _NAME.match(name):
        problems.append(
            f"{label}: a name must start with a letter and use only letters, digits and '_'"
        )
    kind = Kind.parse(kind)
    if kind is None:
        problems.append(f"{label}: unknown kind {kind_given!r}; use one of {', '.join(KINDS)}")
        return None, problems
    two = kind.is_two_port
    domains = _read_domains(label, domain, two, problems)
    ports = _read_nodes(label, nodes, two, problems)
    if problems:
        return None, problems

    edges = []
    for i, (dom, (a, b)) in enumerate(zip(domains, ports, strict=True)):
        suffix = f"_{i + 1}" if two else ""
        eid = f"{name}.{i + 1}" if two else name
        ka, kb = _node_key(a, dom.name), _node_key(b, dom.name)
        if ka == kb:
            problems.append(
                f"{label}: both terminals{f' of port {i + 1}' if two else ''} are node {a!r}; "
                "an element must join two different nodes"
            )
        edges.append(Edge(eid, name, kind, i + 1 if two else None, dom, ka, kb,
                          sp.Symbol(f"{dom.across}_{name}{suffix}"),
                          sp.Symbol(f"{dom.through}_{name}{suffix}")))

    own = {ACROSS: edges[0].across, THROUGH: edges[0].through} if not two else {}
    exprs: dict[str, sp.Expr | None] = {}
    for key, raw in (("value", value), ("law", law), ("admittance", admittance)):
        if raw is None:
            exprs[key] = None
            continue
        try:
            e = parse_value(raw, unit=None if two or key != "value" else
                            element_value_unit(kind, domains[0].name))
        except ValueProblem as exc:
            problems.append(f"{label}: {key}: {exc}")
            continue
        if two and e.free_symbols & {ACROSS, THROUGH}:
            problems.append(f"{label}: a two-port {key} cannot use 'across'/'through'; "
                            "name the port variables instead, e.g. "
                            f"{edges[0].across} or {edges[1].through}")
        exprs[key] = e.xreplace(own)
    _check_values(label, kind, exprs, value, law, admittance, problems)
    if kind.is_source and exprs.get("value") is not None:
        own_vars = {edges[0].across, edges[0].through} & exprs["value"].free_symbols
        if own_vars:
            problems.append(f"{label}: the source value uses the source's own variable "
                            f"{', '.join(sorted(map(str, own_vars)))}; a source value is "
                            "given from outside (a symbol, a number, an expression of time, "
                            "inputs or other elements' variables), so rename the symbol")
    if kind is Kind.D and exprs.get("law") is not None and exprs.get("admittance") is not None:
        mismatch = law_mismatch(exprs["law"], exprs["admittance"], edges[0].across,
                                edges[0].through)
        if mismatch:
            problems.append(f"{label}: law and admittance are not inverses of each other "
                            f"({mismatch}); give only one of them, or make them agree")
    if problems:
        return None, problems
    constraints = []
    v = exprs.get("value")
    if (kind in _POSITIVE or kind in _NONZERO) and v is not None and not v.is_number:
        constraints.append(Constraint(v, "positive" if kind in _POSITIVE else "nonzero",
                                      f"{label}: {kind.value_name} {_shown(v)}", str(name)))
    info = dict(info or {})
    if kind is Kind.D:
        _derive_inverse(edges[0], exprs, info)
    return Element(name, kind, tuple(edges), exprs.get("value"), exprs.get("law"),
                   exprs.get("admittance"), info, tuple(constraints)), []


def _derive_inverse(edge: Edge, exprs: dict, info: dict) -> None:
    """A D-type's missing law or admittance, when the given one inverts exactly (in place:
    ``exprs`` gets it, ``info["derived"]`` says which)."""
    if (exprs["law"] is None) == (exprs["admittance"] is None):
        return
    a, f = edge.across, edge.through
    if exprs["law"] is not None:
        inv = invert_law(exprs["law"], f, a)
        if inv is not None:
            exprs["admittance"] = inv
            info["derived"] = "admittance (exact inverse of law)"
    else:
        inv = invert_law(exprs["admittance"], a, f)
        if inv is not None:
            exprs["law"] = inv
            info["derived"] = "law (exact inverse of admittance)"


#: Sample values of the own variable and of other symbols for :func:`law_mismatch`.
_SAMPLES = (0.37, -1.3, 2.9, -0.061)
_OTHERS = (0.7, 1.9, 1.3, 0.45, 2.2, 0.83, 1.6)


def law_mismatch(law: sp.Expr, admittance: sp.Expr, across: sp.Symbol,
                 through: sp.Symbol) -> str | None:
    """Where ``admittance(law(through)) != through`` at sample points (other symbols set to
    positive sample values), as a phrase; ``None`` if they agree wherever both are real.

    Examples
    --------
    >>> a, f, k = sp.symbols("a f k")
    >>> law_mismatch(k*f, a/k, a, f) is None
    True
    >>> law_mismatch(k*f, 2*a/k, a, f)
    'at f = 0.37 with k = 0.7: the law gives a = 0.259, the admittance gives back f = 0.74'
    """
    own = {across: ACROSS, through: THROUGH}
    hit = _mismatch(law.xreplace(own), admittance.xreplace(own))  # same laws: one check
    if hit is None:
        return None
    f, with_, a, back = hit
    return (f"at {through} = {f:g}{' with ' + with_ if with_ else ''}: the law gives "
            f"{across} = {a:.3g}, the admittance gives back {through} = {back:.3g}")


@functools.lru_cache(maxsize=512)
def _mismatch(law: sp.Expr, admittance: sp.Expr):
    others = sorted((law.free_symbols | admittance.free_symbols) - {ACROSS, THROUGH}, key=str)
    env = {s: sp.Float(_OTHERS[i % len(_OTHERS)] * (1 + i // len(_OTHERS)))
           for i, s in enumerate(others)}
    for f in _SAMPLES:
        try:
            a = complex(law.xreplace({**env, THROUGH: sp.Float(f)}).evalf())
            if a.imag or not math.isfinite(a.real):
                continue
            back = complex(admittance.xreplace({**env, ACROSS: sp.Float(a.real)}).evalf())
        except (TypeError, ValueError, OverflowError, ZeroDivisionError):
            continue
        if back.imag or not math.isfinite(back.real):
            continue
        if abs(back.real - f) > 1e-6 * max(1.0, abs(f)):
            with_ = ", ".join(f"{s} = {float(v):g}" for s, v in env.items())
            return f, with_, a.real, back.real
    return None


def _read_domains(label, domain, two, problems) -> list[Domain]:
    raw = list(domain) if two and isinstance(domain, list | tuple) else [domain] * (2 if two else 1)
    if not two and isinstance(domain, list | tuple):
        problems.append(f"{label}: a one-port has one domain, got {domain!r}")
        return []
    if len(raw) != (2 if two else 1):
        problems.append(f"{label}: a two-port needs one domain or two, got {domain!r}")
        return []
    out = []
    for d in raw:
        dom = DOMAINS.get(d) if isinstance(d, str) else None
        if dom is None:
            problems.append(f"{label}: unknown domain {d!r}; use one of {', '.join(DOMAINS)}")
        else:
            out.append(dom)
    return out


def _read_nodes(label, nodes, two, problems) -> list[tuple[object, object]]:
    def pair(p):
        if isinstance(p, list | tuple) and len(p) == 2 and all(
            isinstance(n, str | int) and not isinstance(n, bool) for n in p
        ):
            return (str(p[0]), str(p[1]))
        return None

    def bad_node(n):
        return "@" in n or not n.strip()

    if two:
        ok = isinstance(nodes, list | tuple) and len(nodes) == 2
        ports = [pair(p) for p in nodes] if ok else [None]
    else:
        ports = [pair(nodes)]
    if any(p is None for p in ports):
        shape = '[["a1", "b1"], ["a2", "b2"]]' if two else '["a", "b"]'
        problems.append(f"{label}: nodes must be {shape}, got {nodes!r}")
        return []
    odd = sorted({n for p in ports for n in p if bad_node(n)})
    if odd:
        problems.append(f"{label}: node name(s) {', '.join(map(repr, odd))} not allowed; a node "
                        "name is not empty and has no '@' ('ground' is the reference node)")
        return []
    return ports


def _check_values(label, kind, exprs, value, law, admittance, problems) -> None:
    v = exprs.get("value")
    if kind is Kind.D:
        raw_given = [k for k, r in (("value", value), ("law", law), ("admittance", admittance))
                     if r is not None]
        if not raw_given:
            problems.append(f"{label}: a D-type needs value (R), law (across = g(through)) or "
                            "admittance (through = h(across))")
        if value is not None and (law is not None or admittance is not None):
            problems.append(f"{label}: give either value (linear R) or law/admittance, not both")
    else:
        if law is not None or admittance is not None:
            problems.append(f"{label}: law/admittance are only for D-types; {kind} takes value")
        if value is None:
            problems.append(f"{label}: missing value ({kind.value_name})")
    if v is None or not v.is_number:
        return
    what = kind.value_name
    if kind in _POSITIVE and not (v > 0):
        problems.append(f"{label}: {what} must be positive, got {v}; "
                        f"a zero or negative {what} is not physical")
    if kind in _NONZERO and v.is_zero:  # (sympy: Float(0.0) == 0 is False)
        problems.append(f"{label}: {what} must not be zero")
