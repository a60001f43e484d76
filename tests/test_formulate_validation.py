"""The free functions ``lgraph.normal_tree(g)`` and ``lgraph.formulation.formulate(g, tree)`` check
the
graph exactly as ``g.formulate()`` does: same error class, same message, every problem."""

import pytest

import lgraph
from lgraph.errors import FormulationError, TopologyError, ValidationError


def rc():
    g = lgraph.LinearGraph("RC")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_D("R", "electrical", ("a", "b"), "R")
    g.add_A("C", "electrical", ("b", "ground"), "C")
    return g


def error_of(call):
    with pytest.raises(ValidationError) as info:
        call()
    return type(info.value), str(info.value)


def source_loop():
    g = rc()
    g.add_across_source("V2", "electrical", ("a", "ground"), "V_2")
    return g


def several_problems():
    g = source_loop()  # a loop of across sources
    g.add_D("R2", "electrical", ("c", "d"), "R_2")  # a part with no reference node
    g.declare_inputs("u_unused")  # an input nothing uses
    return g


@pytest.mark.parametrize("build", [source_loop, several_problems])
def test_free_functions_raise_what_the_method_raises(build):
    g = build()
    expected = error_of(g.formulate)
    assert expected == error_of(g.normal_tree)
    assert expected == error_of(lambda: lgraph.normal_tree(g))
    # a tree built before the graph went bad does not bypass the checks
    good = rc()
    tree = lgraph.normal_tree(good)
    assert error_of(lambda: lgraph.formulation.formulate(g, tree)) == expected


def test_loop_of_across_sources_is_named():
    cls, message = error_of(lambda: lgraph.normal_tree(source_loop()))
    assert cls is TopologyError
    assert "V2" in message and "Vs" in message and "loop" in message
    assert "two-port" not in message  # the graph has none


def test_several_problems_are_reported_together():
    _, message = error_of(lambda: lgraph.normal_tree(several_problems()))
    assert "loop" in message and "u_unused" in message and "R2" in message


def test_a_tree_of_another_graph_is_refused():
    g = rc()
    tree = lgraph.normal_tree(g)
    assert lgraph.formulation.formulate(g, tree) == g.formulate()
    g.add_D("Rp", "electrical", ("b", "ground"), "R_p")  # the graph changed after the tree
    with pytest.raises(FormulationError, match=r"Rp.*lgraph\.normal_tree"):
        lgraph.formulation.formulate(g, tree)
