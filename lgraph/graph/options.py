"""What a user tells a graph's formulation besides its elements: names, tree preferences and
named intermediates (a mixin of :class:`lgraph.LinearGraph`)."""

from __future__ import annotations

from collections.abc import Mapping

import sympy as sp

from lgraph.equations.intermediates import Definition
from lgraph.errors import ElementError
from lgraph.kinds import PREFERABLE_KINDS

__all__ = ["FormulationOptions"]


class FormulationOptions:
    """Methods of :class:`lgraph.LinearGraph` that shape its derived equations.

    ``LinearGraph.__init__`` creates the state they use: ``_names`` (variable names),
    ``_preference`` (tree preferences), ``_definitions`` and ``_keep`` (named intermediates).
    """

    name: str
    _elements: dict
    _displacements: dict
    _names: dict[str, str]
    _preference: dict[str, bool]
    _definitions: dict[str, Definition]
    _keep: list[str]

    def name_variables(self, mapping: Mapping[str, str]) -> None:
        """Give states, algebraic unknowns and element variables the names of one's model.

        The names are applied to the derived equations by :meth:`formulate` (see
        :meth:`lgraph.StateEquations.rename`, which checks them: an unknown variable or a name
        that clashes with a parameter, an input or another variable is refused there, all
        problems at once). Later calls add to (or override) earlier ones.

        Parameters
        ----------
        mapping : mapping
            Variable name as derived (e.g. ``"P_cyl_C1"``) -> new name (e.g. ``"P_1"``).

        Raises
        ------
        lgraph.equations.naming.NamingError
            If a new name is not an identifier or is reserved (``t``, ``time``).

        Examples
        --------
        >>> from lgraph import LinearGraph
        >>> g = LinearGraph("tank")
        >>> _ = g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
        >>> _ = g.add_D("R1", "hydraulic", ("s", "n"), "R")
        >>> _ = g.add_A("C1", "hydraulic", ("n", "ground"), "C")
        >>> g.name_variables({"P_C1": "P_1", "Q_R1": "Q_in"})
        >>> g.formulate().states[0].name
        'P_1'
        """
        from lgraph.equations.naming import NamingError, check_new_name

        problems = [f"graph {self.name!r}: cannot rename {k!r} to {v!r}: {bad}"
                    for k, v in dict(mapping).items()
                    if (bad := check_new_name(v)) is not None]
        if problems:
            raise NamingError(problems)
        self._names.update({str(k): v for k, v in dict(mapping).items()})

    @property
    def variable_names(self) -> dict[str, str]:
        """Names given with :meth:`name_variables` (derived name -> new name)."""
        return dict(self._names)

    def define(self, name: str, expr: object, *, unit: str = "",
               description: str = "") -> sp.Symbol:
        """Declare a named intermediate ``name = expr`` that element values and laws may use.

        The symbol stays in the derived equations (printed once as ``name = expr``) instead of
        being expanded in every use; :meth:`lgraph.StateEquations.expand` substitutes it, and
        compiled code computes it once per evaluation.

        Parameters
        ----------
        name : str
            An identifier not used by any element, displacement or other definition.
        expr : number, str or sympy.Expr
            Its value, in parameters, inputs, time, displacements and earlier definitions (not
            element variables: those depend on the normal tree; use :meth:`keep` for them).
            Strings go through :func:`lgraph.parse_value`.
        unit, description : str
            SI unit and a one-line description, carried into the equations.

        Returns
        -------
        sympy.Symbol
            The intermediate's symbol, to use in element values.

        Raises
        ------
        ElementError
            If the name is invalid or taken, or the expression cannot be read.

        Examples
        --------
        >>> import lgraph
        >>> from lgraph import LinearGraph
        >>> g = LinearGraph("valve")
        >>> G = g.define("G_PA", "G_0 + K_m*i_sv", unit="m^3/(s Pa^0.5)",
        ...              description="land conductance P->A")
        >>> _ = g.add_across_source("Ps", "hydraulic", ("p", "ground"), "P_s")
        >>> _ = g.add_D("R1", "hydraulic", ("p", "a"), admittance=G * lgraph.across)
        >>> _ = g.add_A("C1", "hydraulic", ("a", "ground"), "C")
        >>> g.declare_inputs("i_sv")
        >>> eqs = g.formulate()
        >>> eqs.rhs
        (G_PA*(-P_C1 + P_s)/C,)
        >>> eqs.definition("G_PA").expr
        G_0 + K_m*i_sv
        """
        from lgraph.expressions.parser import ValueProblem, parse_value
        from lgraph.graph.linear_graph import name_clashes

        problems = []
        if not isinstance(name, str) or not name.isidentifier() or name in ("t", "time"):
            problems.append(f"definition {name!r}: the name must be an identifier (not t)")
        elif name in self._elements or name in self._displacements or name in self._definitions:
            problems.append(f"definition {name!r}: the name is already used")
        else:
            problems += name_clashes(self, [name], "definition")
        try:
            value = parse_value(expr)
        except ValueProblem as exc:
            problems.append(f"definition {name!r}: {exc}")
            value = None
        if problems:
            raise ElementError(problems)
        d = Definition(sp.Symbol(name), value, str(unit), str(description))
        self._definitions[name] = d
        return d.symbol

    @property
    def definitions(self) -> tuple[Definition, ...]:
        """Named intermediates declared with :meth:`define`, in order."""
        return tuple(self._definitions.values())

    def keep(self, *variables: str) -> None:
        """Keep these element variables as named intermediates in the derived equations.

        A kept variable (``"Q_SV_R1"``, the flow of orifice ``SV_R1``) is printed once as
        ``Q_SV_R1 = ...`` and used by name wherever the formulation would substitute its
        expression; states and algebraic unknowns are symbols already and need no keeping.
        Unknown names are refused when the graph is formulated.

        Examples
        --------
        >>> from lgraph import LinearGraph
        >>> g = LinearGraph("tank")
        >>> _ = g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
        >>> _ = g.add_D("R1", "hydraulic", ("s", "n"), "R")
        >>> _ = g.add_A("C1", "hydraulic", ("n", "ground"), "C")
        >>> g.keep("Q_R1")
        >>> g.formulate().rhs
        (Q_R1/C,)
        """
        for v in variables:
            if str(v) not in self._keep:
                self._keep.append(str(v))

    @property
    def kept(self) -> tuple[str, ...]:
        """Element variables to keep as named intermediates (see :meth:`keep`)."""
        return tuple(self._keep)

    def prefer_in_tree(self, *names: str) -> None:
        """State that these elements should be branches of the normal tree.

        Among elements the normal-tree rules treat alike (two equivalent resistors, two
        capacitors of which one must be dependent), the preferred ones go into the tree first;
        ties are otherwise broken by name, never by build order. A preference never overrides
        a rule: across sources first, as many A-types as possible, the two-port rules, D-types
        before T-types. Where the rules make a preference impossible, :meth:`normal_tree`
        raises a :class:`FormulationError` naming the element and the branches that already
        join its nodes.

        Parameters
        ----------
        *names : str
            Names of A-, D- or T-type elements already in the graph.

        Raises
        ------
        ElementError
            If a name is not an element of the graph, or is a source or a two-port (their
            placement is fixed by the rules).

        Examples
        --------
        Two resistors in series between a source and a capacitor: one is a branch, the other
        a link (its current is the capacitor's), whichever was added first.

        >>> from lgraph import LinearGraph
        >>> g = LinearGraph()
        >>> _ = g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
        >>> _ = g.add_D("Ra", "hydraulic", ("s", "m"), "R_a")
        >>> _ = g.add_D("Rb", "hydraulic", ("m", "n"), "R_b")
        >>> _ = g.add_A("C", "hydraulic", ("n", "ground"), "C")
        >>> g.normal_tree().branches
        ('Ps', 'Ra', 'C')
        >>> g.prefer_in_tree("Rb")
        >>> g.normal_tree().branches
        ('Ps', 'Rb', 'C')
        """
        self._set_preference(names, True)

    def prefer_as_link(self, *names: str) -> None:
        """State that these elements should be links (the opposite of :meth:`prefer_in_tree`,
        with the same rules and errors)."""
        self._set_preference(names, False)

    def _set_preference(self, names, in_tree: bool) -> None:
        problems = []
        for n in names:
            el = self._elements.get(n)
            if el is None:
                problems.append(f"cannot prefer {n!r}: no element of that name in graph "
                                f"{self.name!r} (add the element first)")
            elif el.kind not in PREFERABLE_KINDS:
                problems.append(f"cannot prefer element {n!r} ({el.kind}): the placement of "
                                "sources and two-ports is fixed by the normal-tree rules; "
                                "state preferences for A-, D- or T-type elements")
        if problems:
            raise ElementError(problems)
        self._preference.update(dict.fromkeys(names, in_tree))

    @property
    def tree_preferences(self) -> dict[str, bool]:
        """Element name -> True (preferred branch) or False (preferred link)."""
        return dict(self._preference)


    def _option_problems(self) -> list[str]:
        """Definitions that use element variables or later definitions; unknown kept names."""
        found = []
        variables = {s for e in self.edges for s in (e.across, e.through)}
        earlier: set[sp.Symbol] = set()
        for d in self._definitions.values():
            bad = sorted(s.name for s in d.expr.free_symbols & variables)
            if bad:
                found.append(f"definition {d.name!r} uses element variables {', '.join(bad)}; "
                             "define intermediates in parameters, inputs, time and "
                             "displacements, or keep element variables with keep()")
            later = sorted(s.name for s in d.expr.free_symbols
                           if s.name in self._definitions and s not in earlier)
            if later:
                found.append(f"definition {d.name!r} uses {', '.join(later)} defined after it "
                             "(or itself); define intermediates in order")
            earlier.add(d.symbol)
        names = {s.name for s in variables}
        found += [f"keep({v!r}): no element variable of that name; element variables are "
                  "P_/Q_, v_/F_, Omega_/T_, V_/I_ + element name"
                  for v in self._keep if v not in names]
        return found
