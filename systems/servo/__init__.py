"""The paper's electrohydraulic servosystem (Fig. 3), prebuilt.

- :mod:`~lgraph.systems.servo.parameters`: the SI parameter set, every value with unit and source;
- :mod:`~lgraph.systems.servo.plant`: the graph from components and the derived equations;
- :mod:`~lgraph.systems.servo.printed`: the paper's printed Eqs. (5)-(21) as data;
- :mod:`~lgraph.systems.servo.compare`: the printed equations held against the derived ones;
- :mod:`~lgraph.systems.servo.system`: the prebuilt systems ``servo`` and ``servo-constrained``
  for the ``lgraph`` command line.
"""

from lgraph.systems.servo.parameters import ServoParameters
from lgraph.systems.servo.plant import PAPER_NAMES, VARIANTS, servo_graph, symbolic_equations

__all__ = ["PAPER_NAMES", "VARIANTS", "ServoParameters", "servo_graph", "symbolic_equations"]
