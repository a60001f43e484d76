"""Code generation by flavour (issue 22): the flavours are emitter classes in one table, the
steps share one protocol, and the compiled spec is frozen."""

import dataclasses
import math
import pickle

import pytest
import sympy as sp

import lgraph
from lgraph.numerics import compile
from lgraph.numerics.codegen import CodeModule, Hoister, Namer
from lgraph.numerics.flavours import FLAVOURS, Emitter
from lgraph.numerics.flavours.python_scalar import PythonEmitter
from lgraph.numerics.steps import Assign, LinSolve, Newton


def _rc_spec():
    g = lgraph.LinearGraph("RC")
    g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    g.add_D("R", "electrical", ("a", "b"), "R")
    g.add_A("C", "electrical", ("b", "ground"), "C")
    return compile(g.formulate(), {"R": 1e3, "C": 1e-6})._spec


def test_spec_is_frozen_and_survives_pickling():
    spec = _rc_spec()
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.equations = None
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.scalar_source = ""
    back = pickle.loads(pickle.dumps(spec))
    assert back.scalar_source == spec.scalar_source
    assert back.jit_source == spec.jit_source
    ns: dict = {}
    exec(back.scalar_code, ns)  # the code objects are compiled again on arrival
    assert "rhs" in ns and "_prepare" in ns
    changed = dataclasses.replace(spec, name="other")
    assert changed.name == "other" and spec.name == "RC"


@pytest.mark.parametrize("flavour", sorted(FLAVOURS))
def test_every_flavour_writes_every_kind_of_step(flavour):
    cls = FLAVOURS[flavour]
    assert issubclass(cls, Emitter)
    for kind in (Newton.kind, Assign.kind, LinSolve.kind):
        assert callable(getattr(cls, f"step_{kind}"))
    for hook in ("loop_open", "fail", "loop_close", "result"):
        assert getattr(cls, hook) is not getattr(Emitter, hook), (flavour, hook)


def _module(flavour):
    x, p, z = sp.symbols("x p z")
    namer = Namer({"t", "x", "u", "W"})
    namer.add(x, "x_")
    namer.add(p, "p_")
    namer.add(z, "z_")
    mod = CodeModule(namer, Hoister([p], namer), flavour=flavour)
    mod.add_function("f", "t, x, u, W", ["x_x, = x"], [Assign([z], [sp.sin(x)])],
                     [p * z + x, z**2])
    return mod.source()


def test_a_new_flavour_is_one_class_in_the_table(monkeypatch):
    class Commented(PythonEmitter):
        def header(self, name, args, prologue):
            self.body.append(f"# flavour of {name}")
            super().header(name, args, prologue)

    monkeypatch.setitem(FLAVOURS, "commented", Commented)
    plain, commented = _module("python"), _module("commented")
    assert commented.splitlines()[0] == "# flavour of f"
    assert commented.splitlines()[1:] == plain.splitlines()
    ns: dict = {"sin": math.sin, "p_p": 2.0}  # p as a global: no _prepare in this module
    exec(plain, ns)
    assert ns["f"](0.0, [0.5], [], []) == pytest.approx([2.0 * math.sin(0.5) + 0.5,
                                                          math.sin(0.5) ** 2])
