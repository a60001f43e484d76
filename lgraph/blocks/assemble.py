"""Assembly of a diagram into closed-loop state equations, and the algebraic-loop check.

Every signal element is a symbol: a block input ``pd.e`` is defined as the signal driving it, a
block output ``pd.u`` as its expression, a plant input ``i_sv`` as the block output driving it,
a derivative symbol (``pd.e_dot``, a plant's ``F_in_dot``) as the *total* time derivative of its
signal. Resolving a symbol substitutes these definitions down to *base* symbols: states, the
plant's algebraic unknowns, parameters, time, and the inputs of the compiled loop (numeric
sources, held outputs of discrete blocks, outputs of Python blocks, exposed inputs). A total
derivative is ``dE/dt = sum_x dE/dx x' + dE/dt|explicit + sum_w dE/dw w'`` with ``x'`` the
resolved right-hand sides and ``w'`` the exact derivatives of numeric sources.

Block outputs are *kept*: a symbolic block's output ``pd.u`` stays a symbol in every use and
becomes a named intermediate (:class:`~lgraph.equations.intermediates.Definition`) of the closed
loop,
``pd.u = <its expression>``, in dependency order. The equations stay the size of the plant's
plus the controller's (a controller output is not copied into every use of the valve current),
and the compiled code computes each output once. An output that resolves to a bare symbol or
number (a constant, a pass-through) is substituted instead. Derivatives see through the kept
outputs (the chain rule by substitution, :func:`substitute`).

Resolution records which symbol needed which (a networkx digraph): states and a delay break the
chain, so a cycle in that graph is a loop without dynamics or delay, an *algebraic loop*; the
check reports each strongly connected component with the blocks on it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import sympy as sp

from lgraph.blocks.base import Block, BlockError, Exogenous, Port, SymbolicBlock
from lgraph.blocks.diagram import Diagram, Plant
from lgraph.blocks.signal_units import signal_units
from lgraph.blocks.substitution import substitute
from lgraph.equations.intermediates import Definition
from lgraph.equations.state_equations import AlgebraicBlock, Output, State, StateEquations
from lgraph.equations.state_equations import t as T

if TYPE_CHECKING:  # pragma: no cover
    import networkx as nx

__all__ = ["Assembly", "ExoInput", "ShellBlock", "assemble", "substitute"]


@dataclass
class ExoInput:
    """An input of the compiled closed loop and what feeds it.

    ``kind``: ``"signal"`` (a numeric source; ``signal`` set), ``"external"`` (exposed, given at
    simulation), ``"held"`` (output of a discrete block), ``"python"`` (output of a
    :class:`~lgraph.blocks.FunctionBlock`).
    """

    symbol: sp.Symbol
    kind: str
    block: str | None = None
    signal: Any = None


@dataclass
class ShellBlock:
    """A discrete or Python block evaluated outside the compiled code."""

    block: Block
    inputs: list[sp.Symbol]  # probe symbols, ports concatenated
    outputs: list[sp.Symbol]


@dataclass
class Assembly:
    equations: StateEquations  # continuous closed loop, for inspection and compilation
    numeric: StateEquations  # the same plus probe pseudo-states (when shell blocks exist)
    exo: dict[sp.Symbol, ExoInput]
    shell: list[ShellBlock]
    initial: dict[str, sp.Expr]  # block state name -> initial value
    graph: nx.DiGraph
    owner: dict[Any, str]
    probes: list[sp.Symbol] = field(default_factory=list)
    #: Outputs of numeric sources that no signal uses: evaluated on the result grid only.
    extra_signals: dict[sp.Symbol, Any] = field(default_factory=dict)
    #: SI unit of block port elements and closed-loop inputs, where known
    #: (:mod:`lgraph.blocks.signal_units`).
    units: dict[str, str] = field(default_factory=dict)


def _node_name(n) -> str:
    if isinstance(n, tuple):
        return f"d{n[1]}/dt" if n[0] == "rhs" else f"{n[0]} {n[1]}"
    return str(n)


class _Resolver:
    def __init__(self):
        import networkx as nx  # here, not at the top: importing lgraph.blocks needs none

        self.defs: dict[sp.Symbol, sp.Expr] = {}
        self.deriv_of: dict[sp.Symbol, sp.Symbol] = {}
        self.rhs: dict[sp.Symbol, sp.Expr] = {}
        self.exo: dict[sp.Symbol, ExoInput] = {}
        self.exo_src: dict[sp.Symbol, Exogenous] = {}
        self.unused: dict[sp.Symbol, tuple[Exogenous, str]] = {}  # registered when referenced
        self.zblock: dict[sp.Symbol, int] = {}
        self.residuals: list[AlgebraicBlock] = []
        self.owner: dict[Any, str] = {}
        self.graph = nx.DiGraph()
        self.memo: dict[Any, sp.Expr] = {}
        self.zmemo: dict[int, tuple[sp.Expr, ...]] = {}
        self.stack: list[Any] = []
        self.problems: list[str] = []
        self.input_derivatives: dict[sp.Symbol, sp.Symbol] = {}
        self.kept: set[sp.Symbol] = set()  # block outputs kept as named intermediates
        self.definitions: dict[sp.Symbol, sp.Expr] = {}  # in dependency order
        self.full_memo: dict[sp.Symbol, sp.Expr] = {}
        self.sub_memo: dict[sp.Expr, sp.Expr] = {}

    def full(self, e: sp.Expr) -> sp.Expr:
        """``e`` with every kept block output substituted (none left)."""
        rep = {}
        for f in e.free_symbols:
            if f in self.definitions:
                if f not in self.full_memo:
                    self.full_memo[f] = self.full(self.definitions[f])
                rep[f] = self.full_memo[f]
        return substitute(e, rep, self.sub_memo) if rep else e

    # ---------------------------------------------------------------- resolution
    def value(self, s: sp.Symbol) -> sp.Expr:
        if s in self.memo:
            return self.memo[s]
        if s in self.stack:
            return s  # a cycle; reported from the graph
        if s in self.defs:
            self.stack.append(s)
            out = self.expand(self.defs[s], s)
        elif s in self.deriv_of:
            self.stack.append(s)
            out = self.ddt(self.deriv_of[s], s)
        else:
            return s
        self.stack.pop()
        if s in self.kept and not out.is_Atom and s not in self.stack:
            self.definitions[s] = out
            out = s
        self.memo[s] = out
        return out

    def expand(self, e: sp.Expr, node: Any) -> sp.Expr:
        rep = {}
        # in name order: the order of the definitions (and so the compiled code and its
        # cache key) must not depend on the process's string hashing
        for f in sorted(e.free_symbols, key=str):
            if f in self.defs or f in self.deriv_of:
                rep[f] = self.value(f)
                self.graph.add_edge(f, node)
            elif f in self.zblock:
                k = self.zblock[f]
                if node != ("zblock", k):  # a block's residuals use its own unknowns
                    self.z_residuals(k)
                    self.graph.add_edge(f, node)
            elif f in self.exo and self.exo[f].kind in ("held", "python"):
                self.graph.add_edge(f, node)
            elif f in self.unused:
                self.add_exo(*self.unused.pop(f))
        return substitute(e, rep) if rep else e

    def rhs_value(self, x: sp.Symbol) -> sp.Expr:
        key = ("rhs", x)
        if key in self.memo:
            return self.memo[key]
        if key in self.stack:
            return sp.S.Zero
        self.stack.append(key)
        out = self.expand(self.rhs[x], key)
        self.stack.pop()
        self.memo[key] = out
        return out

    def z_residuals(self, k: int) -> tuple[sp.Expr, ...]:
        if k not in self.zmemo:
            self.zmemo[k] = ()  # guard against re-entry
            blk, node = self.residuals[k], ("zblock", k)
            for z in blk.unknowns:
                self.graph.add_edge(node, z)
            self.zmemo[k] = tuple(self.expand(r, node) for r in blk.residuals)
        return self.zmemo[k]

    def ddt(self, sig: sp.Symbol, node: Any) -> sp.Expr:
        """Total time derivative of signal ``sig``."""
        E = self.full(self.value(sig))
        self.graph.add_edge(sig, node)
        out = sp.diff(E, T)
        who = self.owner.get(node, "?")
        for f in sorted(E.free_symbols, key=lambda s: s.name):
            if f in self.rhs:
                self.graph.add_edge(("rhs", f), node)
                out += sp.diff(E, f) * self.rhs_value(f)
            elif f in self.zblock:
                self.problems.append(
                    f"{node} (of {who}) needs the time derivative of {sig}, which depends on "
                    f"the algebraic unknown {f}: no exact derivative exists; measure a state, or "
                    "filter the derivative (tau=...)")
            elif f in self.exo:
                d = self.exo_derivative(f, node, sig)
                if d is not None:
                    out += sp.diff(E, f) * d
        return out

    def exo_derivative(self, f: sp.Symbol, node: Any, sig: sp.Symbol) -> sp.Expr | None:
        info = self.exo[f]
        who = self.owner.get(node, "?")
        if info.kind == "signal":
            d = self.exo_src[f].derivative()
            if d is None:
                self.problems.append(f"{node} (of {who}) needs the derivative of {f}, which its "
                                     "source does not provide")
                return None
            self.add_exo(d, info.block)
            return d.symbol
        if info.kind == "external":
            dot = sp.Symbol(f"{f.name}_dot")
            self.input_derivatives[f] = dot
            return dot
        what = "a held discrete output" if info.kind == "held" else "a Python block's output"
        self.problems.append(
            f"{node} (of {who}) needs the time derivative of {sig}, which depends on {f}, "
            f"{what} without a derivative; filter the derivative (tau=...), or make the "
            "consumer discrete too")
        return None

    def add_exo(self, exo: Exogenous, block: str | None) -> None:
        self.unused.pop(exo.symbol, None)
        if exo.symbol not in self.exo:
            self.exo[exo.symbol] = ExoInput(exo.symbol, "signal", block, exo.signal)
            self.exo_src[exo.symbol] = exo
            self.owner[exo.symbol] = block or "?"


class _Collector:
    """Registers every node of a diagram with the resolver: definitions, states, outputs."""

    def __init__(self, d: Diagram):
        self.d, self.R = d, _Resolver()
        self.problems: list[str] = []
        self.states: list[State] = []
        self.initial: dict[str, sp.Expr] = {}
        self.outputs: list[Output] = []
        self.shell: list[ShellBlock] = []
        self.extra_outputs: list[sp.Symbol] = []  # numeric source outputs, not in the model
        self.plant_symbols: dict[str, str] = {}
        self.graph_symbols: set[str] = set()
        self.constraints: list = []  # the plants' range constraints
        self.units: dict[sp.Symbol, str] = {}
        self.exposed = {(p.owner.name, p.name): n for p, n in d.exposed.items()}
        self.port_units, unit_problems = signal_units(d)
        self.problems += unit_problems
        self.signal_units = {n: self.port_units[(p.owner.name, p.name)]
                             for p, n in d.exposed.items()
                             if (p.owner.name, p.name) in self.port_units}
        for blk in d.blocks.values():
            for p in (*blk.input_ports, *blk.output_ports):
                if (u := self.port_units.get((blk.name, p.name))):
                    self.signal_units.update(dict.fromkeys(p.element_names(), u))
        for p in d.unconnected():
            what = "plant input" if isinstance(p.owner, Plant) else "input"
            self.problems.append(
                f"{what} {p.path} is not connected; connect a signal to it "
                f"(diagram.connect(source, '{p.path}')) or expose it "
                f"(diagram.expose('{p.path}'))")
        for pl in d.plants.values():
            self.plant(pl)
        for blk in d.blocks.values():
            if isinstance(blk, SymbolicBlock):
                self.symbolic(blk)
            else:
                self.shell_block(blk)
            for par in getattr(blk, "parameters", ()):
                if par.name in self.plant_symbols:
                    self.problems.append(
                        f"block {blk.name!r} uses {par.name} as a parameter, but it is a "
                        f"variable of plant {self.plant_symbols[par.name]!r}; wire it to an "
                        "input instead (or rename the parameter)")

    def input(self, node: str, port: Port, i: int, sym: sp.Symbol) -> None:
        """Define input element ``sym``: its driver's expression, or an exposed input."""
        self.R.owner[sym] = node
        src = self.d.driver(port)
        if src is not None:
            self.R.defs[sym] = (src.owner.expressions[src.name] if isinstance(src.owner, Plant)
                                else sp.Symbol(src.element_names()[i]))
            return
        nm = self.exposed.get((node, port.name))
        if nm is not None:
            ext = sp.Symbol(nm)
            self.R.exo[ext] = ExoInput(ext, "external", node)
            self.R.owner[ext] = node
            if ext != sym:
                self.R.defs[sym] = ext

    def plant(self, pl: Plant) -> None:
        R, eqs = self.R, pl.equations
        for s in (*eqs.state_symbols, *eqs.inputs, *eqs.algebraic_symbols,
                  *(o.symbol for o in eqs.outputs)):
            other = self.plant_symbols.setdefault(s.name, pl.name)
            if other != pl.name:
                self.problems.append(f"plants {other!r} and {pl.name!r} both use the variable "
                                     f"{s.name}; rename elements of one graph")
        self.graph_symbols |= set(eqs.graph_symbols)
        self.constraints += list(eqs.constraints)
        self.states += list(eqs.states)
        for s, f in zip(eqs.state_symbols, eqs.rhs, strict=True):
            R.rhs[s] = f
            R.owner[("rhs", s)] = pl.name
        for u in eqs.inputs:
            self.input(pl.name, pl.port(u.name), 0, u)
        for u, ud in eqs.input_derivatives.items():
            R.deriv_of[ud] = u
            R.owner[ud] = pl.name
        for blk in eqs.algebraic:
            k = len(R.residuals)
            R.residuals.append(blk)
            R.owner[("zblock", k)] = pl.name
            for z in blk.unknowns:
                R.zblock[z] = k
                R.owner[z] = pl.name
        self.outputs += list(eqs.outputs)
        for name in pl.derived:
            self.outputs.append(Output(sp.Symbol(f"{pl.name}.{name}"), pl.name, "signal", None,
                                       pl.expressions[name], pl.port(name).unit))

    def symbolic(self, blk: SymbolicBlock) -> None:
        R = self.R
        self.problems += blk.check()
        for s, f, x0 in zip(blk.states, blk.rhs, blk.initial, strict=True):
            self.states.append(State(s, blk.name, "block", "signal", ""))
            R.rhs[s] = f
            R.owner[("rhs", s)] = blk.name
            self.initial[s.name] = x0
        for exo in blk.exogenous.values():
            R.unused[exo.symbol] = (exo, blk.name)
        for p in blk.input_ports:
            syms, dots = blk.input_symbols(p.name), blk.input_derivative_symbols(p.name)
            for i, (sym, dot) in enumerate(zip(syms, dots, strict=True)):
                R.owner[dot] = blk.name
                R.deriv_of[dot] = sym
                self.input(blk.name, p, i, sym)
        for p in blk.output_ports:
            for n, e in zip(p.element_names(), blk.outputs.get(p.name, ()), strict=False):
                sym = sp.Symbol(n)
                R.owner[sym] = blk.name
                if e == sym:  # a numeric source's own signal
                    self.extra_outputs.append(sym)
                    continue
                R.defs[sym] = e
                R.kept.add(sym)
                unit = self.signal_units.get(n, "")
                self.units[sym] = unit
                self.outputs.append(Output(sym, blk.name, "signal", None, sym, unit))

    def shell_block(self, blk: Block) -> None:
        R = self.R
        ins = []
        for p in blk.input_ports:
            for i, n in enumerate(p.element_names()):
                ins.append(sp.Symbol(n))
                self.input(blk.name, p, i, ins[-1])
        kind = "held" if blk.kind == "discrete" else "python"
        outs = [sp.Symbol(n) for p in blk.output_ports for n in p.element_names()]
        for sym in outs:
            R.exo[sym] = ExoInput(sym, kind, blk.name)
            R.owner[sym] = blk.name
        ft = blk.feedthrough()
        for p in blk.output_ports:  # feedthrough edges for the loop check
            for q in blk.input_ports:
                if q.name in ft.get(p.name, set()):
                    for a in q.element_names():
                        for b in p.element_names():
                            R.graph.add_edge(sp.Symbol(a), sp.Symbol(b))
        self.shell.append(ShellBlock(blk, ins, outs))


def assemble(d: Diagram) -> Assembly:
    """Assemble the closed loop of diagram ``d`` (see the module notes)."""
    c = _Collector(d)
    R, states = c.R, c.states
    rhs = [R.rhs_value(s.symbol) for s in states]
    outputs = []
    for o in c.outputs:
        R.owner.setdefault(("out", o.symbol), o.element)
        outputs.append(replace(o, expr=R.expand(o.expr, ("out", o.symbol))))
    probes = [s for sb in c.shell for s in sb.inputs]
    probe_exprs = [R.value(s) for s in probes]
    algebraic = [AlgebraicBlock(b.unknowns, R.z_residuals(k), b.elements)
                 for k, b in enumerate(R.residuals)]
    problems = c.problems + R.problems + _loops(R.graph, R.owner)
    if problems:
        raise BlockError(_unique(problems))
    definitions = tuple(
        Definition(s, e, c.units.get(s, ""), f"output of block {R.owner[s]!r}", R.owner[s])
        for s, e in R.definitions.items())
    algebraic = _sort_blocks(algebraic, _unknowns_used(definitions, algebraic))

    inputs = list(R.exo)
    probe_outputs = [Output(s, R.owner[s], "signal", None, e, c.signal_units.get(s.name, ""))
                     for s, e in zip(probes, probe_exprs, strict=True)]
    known = {T, *(s.symbol for s in states), *inputs, *R.input_derivatives.values(),
             *(z for b in algebraic for z in b.unknowns)}
    params: set[sp.Symbol] = set()
    known |= {d.symbol for d in definitions}
    for e in [*rhs, *(o.expr for o in outputs), *probe_exprs, *(d.expr for d in definitions),
              *(r for b in algebraic for r in b.residuals)]:
        params |= {f for f in e.free_symbols if f not in known}
    block_params = {p.name for b in d.blocks.values() for p in getattr(b, "parameters", ())}
    eqs = StateEquations(
        name=d.name,
        states=tuple(states),
        rhs=tuple(rhs),
        inputs=tuple(inputs),
        input_derivatives=dict(R.input_derivatives),
        parameters=tuple(sorted(params, key=lambda s: s.name)),
        algebraic=tuple(algebraic),
        outputs=tuple([*outputs, *probe_outputs]),
        graph_symbols=frozenset(c.graph_symbols | block_params),
        definitions=definitions,
        input_units={s.name: c.signal_units[s.name] for s in inputs if s.name in c.signal_units},
        # the plants' range constraints (a chamber volume stays positive), in closed-loop terms
        constraints=tuple(replace(k, expr=R.expand(k.expr, ("constraint", i)))
                          for i, k in enumerate(c.constraints)),
    )
    numeric = eqs
    if probes:
        pseudo = [State(sp.Symbol(f"probe:{s.name}"), R.owner[s], "probe", "signal", "")
                  for s in probes]
        numeric = replace(eqs, states=(*eqs.states, *pseudo), rhs=(*eqs.rhs, *probe_exprs))
    signals = {s: R.unused[s][0].signal for s in c.extra_outputs if s in R.unused}
    return Assembly(eqs, numeric, dict(R.exo), c.shell, c.initial, R.graph, R.owner, probes,
                    signals, c.signal_units)


def _unique(items: list[str]) -> list[str]:
    return list(dict.fromkeys(items))


def _loops(g: nx.DiGraph, owner: dict[Any, str]) -> list[str]:
    """One problem per algebraic loop (strongly connected component with a cycle)."""
    import networkx as nx

    out = []
    for comp in nx.strongly_connected_components(g):
        if len(comp) == 1:
            (n,) = comp
            if not g.has_edge(n, n):
                continue
        sub = g.subgraph(comp)
        cycle = [u for u, _ in nx.find_cycle(sub)]
        start = min(range(len(cycle)), key=lambda i: str(cycle[i]))
        cycle = cycle[start:] + cycle[:start]
        blocks = []
        for n in [*cycle, cycle[0]]:
            b = owner.get(n, "?")
            if not blocks or blocks[-1] != b:
                blocks.append(b)
        others = sorted({owner.get(n, "?") for n in comp} - set(blocks))
        out.append(
            "algebraic loop (a loop without dynamics or delay) through blocks "
            + " -> ".join(blocks)
            + f"; signals {' -> '.join(_node_name(n) for n in [*cycle, cycle[0]])}"
            + (f"; other blocks in the same loop: {', '.join(others)}" if others else "")
            + ". Break it with a block that has dynamics (LowPass, Integrator) or a delay "
            "(UnitDelay), or make a block on it discrete without direct feedthrough"
        )
    return sorted(out)


def _unknowns_used(definitions, blocks) -> dict[sp.Symbol, set[sp.Symbol]]:
    """Kept block output -> the algebraic unknowns it depends on (through earlier ones)."""
    zs = {z for b in blocks for z in b.unknowns}
    out: dict[sp.Symbol, set[sp.Symbol]] = {}
    for d in definitions:
        fs = d.expr.free_symbols
        out[d.symbol] = (fs & zs).union(*(out[f] for f in fs if f in out))
    return out


def _sort_blocks(blocks: list[AlgebraicBlock],
                 through: dict[sp.Symbol, set[sp.Symbol]]) -> list[AlgebraicBlock]:
    """Algebraic blocks in dependency order (controllers may tie a block to a later one);
    ``through``: the unknowns behind each kept block output."""
    import networkx as nx

    index = {z: k for k, b in enumerate(blocks) for z in b.unknowns}
    g = nx.DiGraph()
    g.add_nodes_from(range(len(blocks)))
    for k, b in enumerate(blocks):
        for r in b.residuals:
            used = r.free_symbols
            used = used.union(*(through[f] for f in used if f in through))
            for z in used:
                j = index.get(z)
                if j is not None and j != k:
                    g.add_edge(j, k)
    try:
        order = list(nx.lexicographical_topological_sort(g))
    except nx.NetworkXUnfeasible:
        cyc = nx.find_cycle(g)
        names = [str(z) for j, _ in cyc for z in blocks[j].unknowns]
        raise BlockError(f"the closed loop ties the plant's algebraic unknowns {names} into one "
                         "implicit loop through the controller; add dynamics to the loop") \
            from None
    return [blocks[k] for k in order]
