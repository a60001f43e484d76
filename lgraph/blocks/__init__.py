"""Signal blocks: sources, sensors, controllers, wired to linear graphs in a ``Diagram``.

A :class:`Diagram` connects block outputs to a plant's inputs (source values, modulating inputs
such as a valve current) and plant variables to block inputs; :meth:`Diagram.build` checks it
(unconnected inputs, size and unit mismatches, algebraic loops) and returns a
:class:`ClosedLoop` whose symbolic blocks are merged into closed-loop
:class:`~lgraph.StateEquations`; :meth:`ClosedLoop.compile` gives one
:class:`~lgraph.numerics.NumericModel` and :meth:`ClosedLoopModel.simulate` a
:class:`~lgraph.numerics.SimulationResult` with every block output by name.

Examples
--------
First-order plant ``x' = -x + u`` with a model-inverting controller
``u = x + r' + k (r - x)``: the error decays as ``exp(-k t)``.

>>> import math, lgraph
>>> from lgraph.blocks import Diagram, Sine, UserBlock
>>> g = lgraph.LinearGraph("lag")
>>> _ = g.add_through_source("S", "electrical", ("ground", "a"), "u")
>>> _ = g.add_A("C", "electrical", ("a", "ground"), 1)
>>> _ = g.add_D("R", "electrical", ("a", "ground"), 1)
>>> d = Diagram("inverse")
>>> plant = d.plant(g.formulate())
>>> c = UserBlock("c", inputs=["r", "x"], outputs={"u": "x + r_dot + k*(r - x)"})
>>> d.connect(Sine("ref", 1.0, 0.5), c["r"])
>>> d.connect(plant["V_C"], c["x"])
>>> d.connect(c, plant["u"])
>>> res = d.build().simulate(2.0, parameters={"k": 5.0}, rtol=1e-10, atol=1e-12)
>>> e = res["ref.y"] - res["V_C"]
>>> bool(abs(e[-1] - e[0] * math.exp(-5.0 * 2.0)) < 1e-8)
True
"""

from lgraph.blocks.base import Block, BlockError, Exogenous, Port, SymbolicBlock
from lgraph.blocks.closedloop import ClosedLoop, ClosedLoopModel
from lgraph.blocks.diagram import Diagram, Plant
from lgraph.blocks.discrete import (
    Discrete,
    DiscreteBlock,
    DiscreteFunction,
    DiscretePID,
    DiscreteUserBlock,
    UnitDelay,
    ZeroOrderHold,
)
from lgraph.blocks.dynamic import (
    PD,
    PID,
    Delay,
    Derivative,
    FilteredDerivative,
    Integrator,
    LowPass,
    RateLimiter,
    TransferFunction,
    pade,
)
from lgraph.blocks.library import DeadZone, Demux, Gain, Mux, Product, Saturation, Sum
from lgraph.blocks.linearizing import LinearizingController, linearizing_controller
from lgraph.blocks.numeric import FunctionSource, RandomSignal, SignalSource, TableSource
from lgraph.blocks.sensors import SampledSensor, Sensor
from lgraph.blocks.sources import Chirp, Constant, Multisine, Ramp, Sine, Source, Step
from lgraph.blocks.user import FunctionBlock, UserBlock

__all__ = [
    "PD",
    "PID",
    "Block",
    "BlockError",
    "Chirp",
    "ClosedLoop",
    "ClosedLoopModel",
    "Constant",
    "DeadZone",
    "Delay",
    "Demux",
    "Derivative",
    "Diagram",
    "Discrete",
    "DiscreteBlock",
    "DiscreteFunction",
    "DiscretePID",
    "DiscreteUserBlock",
    "Exogenous",
    "FilteredDerivative",
    "FunctionBlock",
    "FunctionSource",
    "Gain",
    "Integrator",
    "LinearizingController",
    "LowPass",
    "Multisine",
    "Mux",
    "Plant",
    "Port",
    "Product",
    "Ramp",
    "RandomSignal",
    "RateLimiter",
    "SampledSensor",
    "Saturation",
    "Sensor",
    "SignalSource",
    "Sine",
    "Source",
    "Step",
    "Sum",
    "SymbolicBlock",
    "TableSource",
    "TransferFunction",
    "UnitDelay",
    "UserBlock",
    "ZeroOrderHold",
    "linearizing_controller",
    "pade",
]
