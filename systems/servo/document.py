"""The Markdown document ``docs/servo-equations.md``, written from the comparison.

Everything in it is computed: the derived equations (LaTeX), the cutset or loop each state
equation comes from (the derivation record), the findings, ``K_sv`` and ``K_sv,o`` derived from
the graph, the nominal operating point and its modes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import sympy as sp

from lgraph.systems.servo.compare import Finding, ModelView
from lgraph.systems.servo.parameters import DERIVED, ServoParameters
from lgraph.systems.servo.printed import NOMENCLATURE, PRINTED

__all__ = ["document"]

_CONVENTIONS = """\
Sign conventions of the derived model (those of the components, see `docs/conventions.md`):
pressures are gauge pressures to the tank; a flow is positive in the direction of its element
(supply line from the pump to the valve inlet P, return line from the valve outlet T to the
tank, land R1 from P to A, R2 from P to B, R3 from B to T, R4 from A to T); `v_p > 0` extends
the rod, so the head chamber (A, `P_1`) grows and the rod chamber (B, `P_2`) shrinks; forces
are positive up the incline and the sensor force `F_Ks` is positive in compression. Each state
equation is the elemental law of its energy store with the flow or force it receives from a
fundamental cutset (for a capacitance or a mass in the normal tree) or the pressure drop of a
fundamental loop (for an inertance or a spring among the links)."""


def _latex_line(line: dict) -> str:
    expr = line.get("derived_expr")
    if not expr:
        return ""
    left, right = expr
    dots = {}
    for d in left.atoms(sp.Derivative):
        base, _, sub = sp.latex(d.expr).partition("_")
        dots[d] = sp.Symbol(rf"\dot{{{base}}}" + (f"_{sub}" if sub else ""))
    return rf"{sp.latex(left.xreplace(dots))} = {sp.latex(right)}"


def _terms_table(f: Finding) -> list[str]:
    """The lines compared term by term (under the operating region): one row per term."""
    rows = [(ln["printed"].split(" = ")[0], t) for ln in f.lines for t in ln.get("terms", ())]
    if not rows:
        return []
    out = ["Term by term (the derived side in the form that holds where the operating region's "
           "inequalities hold, `lgraph.equations.assume.under`; each coefficient of a square "
           "root against the printed one):", "",
           "| line | term | printed coefficient | derived coefficient | agrees |",
           "|---|---|---|---|---|"]
    for left, t in rows:
        out.append(f"| `{left}` | `{t['term']}` | `{t['printed']}` | `{t['derived']}` | "
                   f"{'yes' if t['agrees'] else 'no'} |")
    return [*out, ""]


def _dotted(name: str) -> str:
    """``\\dot{P}_{CL1}`` for ``P_CL1``."""
    base, _, sub = sp.latex(sp.Symbol(name)).partition("_")
    return rf"\dot{{{base}}}" + (f"_{sub}" if sub else "")


def _provenance(eqs, state: str) -> str:
    """The elemental law and the cutset or loop behind one state equation."""
    d = eqs.derivation
    st = next((s for s in eqs.states if s.name == state), None)
    if st is None or d is None:
        return ""
    el = next((e for e in d.elements if e.name == st.element), None)
    if el is None:
        return f"`{state}` is a displacement state: its derivative is the velocity it integrates."
    edge = el.edges[0]
    if st.variable == "across":
        target, table, what = edge.through, d.continuity, "continuity (fundamental cutset)"
    else:
        target, table, what = edge.across, d.compatibility, "compatibility (fundamental loop)"
    rows = [f"${sp.latex(sym)} = {sp.latex(expr)}$" for sym, expr in table if sym == target]
    law = "through = C d(across)/dt" if st.variable == "across" else "across = L d(through)/dt"
    head = f"element `{st.element}` ({el.kind}-type, {law}, value ${sp.latex(el.value)}$)"
    return f"{head}; {what}: " + (", ".join(rows) if rows else "none needed")


def _state_of(eq_number: str) -> str | None:
    eq = next(e for e in PRINTED if e.number == eq_number)
    left = eq.lines[0][0]
    if left.startswith("d(") and left.endswith(")"):
        name = left[2:-1]
        return NOMENCLATURE[name].model if name in NOMENCLATURE else None
    return None


def _modes_section(variant: str, params: ServoParameters) -> list[str]:
    import lgraph
    from lgraph.numerics.modes import modes
    from lgraph.systems.servo.system import SERVO, SERVO_CONSTRAINED

    system = SERVO if variant == "servo" else SERVO_CONSTRAINED
    eqs = system.derive()
    model = lgraph.compile(eqs, system.values(), backend="python")
    nom = system.nominal_point()
    op = lgraph.trim(model, nom.inputs, fix=dict(nom.fix), solve_for=list(nom.solve_for),
                     guess=dict(nom.guess))
    lin = lgraph.linearize(model, op)
    out = ["## Nominal operating point and modes", "",
           "Trimmed with `lgraph.trim` (fixed: "
           + ", ".join(f"{k} = {v:g}" for k, v in nom.fix.items())
           + f"; solved: {', '.join(nom.solve_for)}):", ""]
    out += [f"- bias current `i_sv` = {op.u['i_sv'] * 1e3:.5g} mA "
            f"({100 * op.u['i_sv'] / params.i_N:.3g} % of i_N)"]
    # a value 20 orders below any of the servo's quantities is the round-off of a zero
    out += [f"- `{k}` = {0.0 if abs(v) < 1e-20 else v:.6g}" for k, v in op.x.items()]
    out += ["", "| frequency [Hz] | damping ratio | kind | dominant states (participation) |",
            "|---|---|---|---|"]
    for m in modes(lin.A, lin.states):
        zeta = "-" if math.isnan(m.damping) else f"{m.damping:.3f}"
        dom = ", ".join(f"{s} {100 * p:.0f} %" for s, p in m.dominant)
        out.append(f"| {m.frequency_hz:.4g} | {zeta} | {'pair' if m.oscillatory else 'real'} "
                   f"| {dom} |")
    if variant == "servo":
        x = params.x_0
        k_h = params.beta * (params.A_1**2 / (params.V_01 + params.A_1 * x)
                             + params.A_2**2 / (params.V_02 + params.A_2 * (params.stroke - x)))
        f_h = math.sqrt(k_h / (params.M_p + params.M_L)) / (2 * math.pi)
        out += ["", "Classic hydraulic stiffness check: `k_h = beta (A_1^2/V_1 + A_2^2/V_2)` = "
                f"{k_h:.4g} N/m with the moving mass `M_p + M_L` gives "
                f"{f_h:.4g} Hz for the hydraulic mode (the oscillatory pair above)."]
    return out


def document(variant: str, views: Mapping[str, ModelView], findings: Sequence[Finding],
             params: ServoParameters) -> str:
    """The whole Markdown document for ``variant``."""
    from lgraph.systems.servo.plant import symbolic_equations
    from lgraph.systems.servo.report import COMMAND, derived_gains

    eqs = views["full"].equations
    named = symbolic_equations(variant)
    named_states = {st.name for st in named.states}
    out = [f"# The paper's equations against the derived model ({variant})", "",
           f"Written by `{COMMAND}`" + (f" (variant {variant})" if variant != "servo" else "")
           + "; a test fails when this file is out of date. The printed equations are the "
           "paper's Eqs. (5)-(21), transcribed character for character in "
           "`systems/servo/printed.py`; the derived ones come from the graph built from "
           "components in `systems/servo/plant.py`. Nothing below is typed in: each finding is "
           "what `systems/servo/compare.py` found (a units check of every term, the symbolic "
           "difference, a check at random points of the model, and the smallest change of a "
           "sign, a variable or an inverse that makes the printed line hold).", "",
           _CONVENTIONS, "", "## Summary", "", "| Eq. | status | finding |", "|---|---|---|"]
    for f in findings:
        short = f.reason.split("; ")[0] if f.reason else ""
        out.append(f"| ({f.equation}) | {f.status} | {short.replace('|', '/')} |")
    out += ["", "## Named intermediates of the derived model", "",
            "The derived equations below use these (the valve's land conductances, Eq. 17, and "
            "land flows; `StateEquations.expand()` substitutes them):", ""]
    out += [f"- ${sp.latex(d.symbol)} = {sp.latex(d.expr)}$ ({d.description})"
            for d in named.definitions]
    out += ["", "## Equation by equation", ""]
    for f in findings:
        eq = next(e for e in PRINTED if e.number == f.equation)
        out += [f"### Eq. ({f.equation}): {f.status}", "", "Printed:", "",
                "$$" + eq.latex.replace(r" \\ ", r" \qquad ") + "$$", ""]
        state = _state_of(f.equation)
        if state in named_states:
            derived = [rf"{_dotted(state)} = {sp.latex(named.derivative(state))}"]
        else:
            derived = [d for d in (_latex_line(ln) for ln in f.lines) if d]
        if derived:
            out += ["Derived:", ""] + [f"$${d}$$" for d in derived] + [""]
        if state:
            prov = _provenance(eqs, state)
            if prov:
                out += [f"From the graph: {prov}.", ""]
        if eq.assumptions:
            out += ["Under the paper's assumptions: " + ", ".join(f"`{a}`" for a in
                                                                   eq.assumptions) + ".", ""]
        out += _terms_table(f)
        if f.reason:
            out += ["Finding: " + f.reason + ".", ""]
    gains = derived_gains(views)
    out += ["## The control-oriented model, derived", "",
            "`y = dF_p/dt + A_p v_p` with `F_p = A_1 P_1 - A_2 P_2` differentiated along the "
            "derived equations of the controller's view (`P_p = P_s`, `P_T = 0`, lines removed, "
            "cross-port leakage neglected) is affine in the current on each branch; `K_sv` is "
            "its slope and `K_sv,o` its value at zero current:", ""]
    for tag, g in gains.items():
        out += [f"For `{tag}`:", "", rf"$$K_{{sv}} = {sp.latex(g['K_sv'])}$$", "",
                rf"$$K_{{sv,o}} = {sp.latex(g['K_svo'])}$$", ""]
    out += _modes_section(variant, params)
    out += ["", "## Parameter values", "", "| name | value | unit | source |", "|---|---|---|---|"]
    for row in ServoParameters.describe():
        out.append(f"| `{row['name']}` | {getattr(params, row['name']):.6g} | {row['unit']} | "
                   f"{row['source']} |")
    out += ["", "Derived: " + ", ".join(
        f"`{n}` = {float(getattr(params, n)):.5g}" for n in DERIVED) + "."]
    return "\n".join(out) + "\n"
