"""Contract of every component class: builds, validates, formulates, documents its law and
units, round-trips through the netlist (Python and TOML, through the entry points), and names
the component and the parameter in every error."""

from __future__ import annotations

import inspect
import tomllib
from importlib.metadata import entry_points

import pytest
import sympy as sp

import lgraph.components
from lgraph import ElementError, LinearGraph
from lgraph.io import netlist

CATALOG = lgraph.components.catalog()
CLASSES = list(CATALOG.values())
IDS = list(CATALOG)

#: An invalid value for each constraint / type (every one must be rejected by name).
INVALID = {"positive": [-1.0, 0.0], "nonnegative": [-1.0], "nonzero": [0.0],
           "fraction": [1.5, 0.0]}


def terminated(comp) -> LinearGraph:
    """The component plus a unit resistor from each of its non-ground nodes to ground: a
    well-posed graph for any component (no source loops or cutsets, no dangling nodes)."""
    g = LinearGraph(f"harness {comp.kind}")
    comp.add_to(g)
    seen = set()
    for port in comp.ports:
        node = comp.nodes[port.name]
        if node != "ground" and node not in seen:
            seen.add(node)
            g.add_D(f"Rterm_{len(seen)}", port.domain, (node, "ground"), 1.0)
    return g


def test_catalog_is_the_entry_point_table():
    eps = {ep.name: ep for ep in entry_points(group="lgraph.components")}
    assert set(eps) == set(CATALOG), "pyproject entry points and the catalog differ"
    for kind, ep in eps.items():
        assert ep.load() is CATALOG[kind]
        assert kind.split(".")[0] in ("hydraulic", "translational", "rotational", "electrical")


def test_issue_library_is_complete():
    wanted = {
        "hydraulic": ["PressureSource", "FlowSource", "Tank", "Capacitance", "Chamber",
                      "Inertance", "LaminarResistance", "Orifice", "LinearOrifice",
                      "PolynomialOrifice", "TableOrifice", "Leakage", "CheckValve",
                      "ReliefValve", "Line", "Servovalve", "Cylinder"],
        "translational": ["Mass", "Spring", "Damper", "Friction", "ForceSource", "Gravity",
                          "VelocitySource", "ForceSensor", "Lever"],
        "rotational": ["Inertia", "TorsionSpring", "RotaryDamper", "TorqueSource",
                       "SpeedSource", "Gear", "RackPinion"],
        "electrical": ["Resistor", "Capacitor", "Inductor", "VoltageSource", "CurrentSource",
                       "DCMotor", "Transformer"],
    }
    missing = [f"{d}.{n}" for d, names in wanted.items() for n in names
               if f"{d}.{n}" not in CATALOG]
    assert not missing


@pytest.mark.parametrize("cls", CLASSES, ids=IDS)
def test_builds_validates_and_formulates(cls):
    comp = cls.example("X1")
    g = terminated(comp)
    g.validate()
    eqs = g.formulate()
    ours = [el for el in g.elements if el.info.get("instance") == "X1"]
    assert ours and all(el.info["component"] == cls.kind for el in ours)
    names = {el.name for el in ours}
    # every element variable of the component is an output of the equations
    outs = {o.element for o in eqs.outputs}
    assert names <= outs
    # internal names of macros are prefixed by the macro's name
    if len(ours) > 1:
        assert all(n.startswith("X1_") for n in names)


@pytest.mark.parametrize("cls", CLASSES, ids=IDS)
def test_docstring_states_law_convention_units_and_example(cls):
    doc = inspect.getdoc(cls)
    for section in ("Law\n---", "Sign convention\n---------------", "Parameters\n----------",
                    "Examples\n--------"):
        assert section in doc, f"{cls.kind}: no {section.splitlines()[0]!r} section"
    law = doc.split("Law\n---", 1)[1].split("\n\n", 1)[0]
    assert len(law.strip()) > 20 and "=" in law, f"{cls.kind}: the Law section states no law"
    assert ">>>" in doc.split("Examples\n--------", 1)[1]
    reference = doc.split("Parameters\n----------", 1)[1]
    for p in cls.parameters:
        assert f"\n{p.name} : " in reference
        if p.unit:
            assert p.unit in reference
    # the hand-written part mentions every physical parameter (required or alternative)
    written = doc.split("Ports\n-----", 1)[0]
    alternative = {n for group in cls.alternatives for s in group for n in s}
    for p in cls.parameters:
        if p.type == "real" and (p.required or p.name in alternative):
            assert p.name in written, f"{cls.kind}: docstring never mentions {p.name!r}"
    # Python signature lists the parameters (keyword-only)
    sig = inspect.signature(cls)
    assert [n for n in sig.parameters][2:] == [p.name for p in cls.parameters]


@pytest.mark.parametrize("cls", CLASSES, ids=IDS)
def test_netlist_round_trip(cls):
    comp = cls.example("X1")
    spec = comp.to_netlist()
    assert spec["kind"] == cls.kind and spec["name"] == "X1"
    g1, g2 = LinearGraph(), LinearGraph()
    comp.add_to(g1)
    again = cls.from_netlist(g2, spec)
    assert again.to_netlist() == spec

    def sig(g):
        return [(el.name, el.kind, tuple((e.a, e.b) for e in el.edges), el.value, el.law,
                 el.admittance) for el in g.elements], [d.name for d in g.displacements], \
            g.declared_inputs

    assert sig(g1) == sig(g2)
    # as TOML text, through the netlist loader and the entry points
    text = comp.to_toml()
    assert tomllib.loads(text)["element"][0] == spec
    harness = terminated(cls.example("X1"))
    extra = "".join(
        f'[[element]]\nname = "{el.name}"\nkind = "D"\ndomain = "{el.edge.domain.name}"\n'
        f'nodes = ["{el.edge.a}", "ground"]\nvalue = 1.0\n'
        for el in harness.elements if el.name.startswith("Rterm_"))
    nl = netlist.loads(f'name = "rt"\n{text}\n{extra}')
    assert sig(nl.graph)[0] == sig(harness)[0]
    nl.graph.formulate()


@pytest.mark.parametrize("cls", CLASSES, ids=IDS)
def test_bad_parameters_raise_a_named_error(cls):
    base = dict(cls.example_values)
    checked = 0
    for p in cls.parameters:
        bad_values = list(INVALID.get(p.constraint, []))
        if p.type == "integer":
            bad_values += [1.5, "3"]
        elif p.type == "choice":
            bad_values += ["bogus"]
        elif p.type == "vector":
            bad_values = [[-1.0, -2.0]] if p.constraint else []
            bad_values += ["not a list"]
        elif p.type == "name":
            bad_values += ["1x"]
        elif p.type in ("real", "input"):
            bad_values += [True, "1 +", float("nan")]
        for bad in bad_values:
            values = {**base, p.name: bad}
            with pytest.raises(ElementError) as info:
                cls("X1", cls.example_nodes, **values)
            msg = str(info.value)
            assert "'X1'" in msg and cls.kind in msg, msg
            assert f"parameter {p.name!r}" in msg or f"'{p.name}'" in msg, msg
            checked += 1
    assert checked > 0
    # symbolic values are accepted without range checks
    symbolic = {k: (sp.Symbol(f"s_{k}") if isinstance(v, float) else v)
                for k, v in base.items()}
    cls("X1", cls.example_nodes, **symbolic)


@pytest.mark.parametrize("cls", CLASSES, ids=IDS)
def test_missing_unknown_and_node_errors_are_collected(cls):
    required = [p.name for p in cls.parameters if p.required]
    values = {k: v for k, v in cls.example_values.items() if k not in required}
    values["bogus_field"] = 1.0
    with pytest.raises(ElementError) as info:
        cls("X1", ["only-one-node", "b", "c", "d", "e"], **values)
    problems = info.value.problems
    assert all(p.startswith(f"element 'X1' ({cls.kind})") for p in problems)
    text = "\n".join(problems)
    assert "unknown parameter 'bogus_field'" in text
    assert "nodes must be" in text
    for name in required:
        assert f"missing parameter {name!r}" in text
    # the netlist loader reports them all, prefixed once
    spec = {"name": "X1", "kind": cls.kind, "nodes": ["x"], **values}
    with pytest.raises(ElementError) as info:
        netlist.parse({"element": [spec]})
    assert "unknown parameter 'bogus_field'" in str(info.value)


def test_name_clash_is_reported_and_graph_untouched():
    from lgraph.components.hydraulic import Line, Orifice

    g = LinearGraph()
    Orifice("L1_I2", ("x", "y"), C_R=1e13).add_to(g)
    with pytest.raises(ElementError, match="'L1_I2' is already used"):
        Line("L1", ("a", "b"), L=1, d=0.01, rho=870, mu=0.03, beta=1e9, N=2).add_to(g)
    assert [el.name for el in g.elements] == ["L1_I2"]


def test_alternative_parameter_sets():
    from lgraph.components.hydraulic import Cylinder, Orifice

    with pytest.raises(ElementError, match="give C_R or C_d, A, rho"):
        Orifice("R", ("a", "b"))
    with pytest.raises(ElementError, match="give only one of"):
        Orifice("R", ("a", "b"), C_R=1e13, C_d=0.6, A=1e-6, rho=870)
    with pytest.raises(ElementError, match=r"missing parameter 'rho' \(needed with C_d, A, rho"):
        Orifice("R", ("a", "b"), C_d=0.6, A=1e-6)
    with pytest.raises(ElementError, match=r"rod diameter d = 0\.06 must be smaller"):
        Cylinder.example().__class__("c", {"A": "a", "B": "b", "rod": "r"},
                                     **{**Cylinder.example_values, "d": 0.06})
