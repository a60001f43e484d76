"""The paper's electrohydraulic servosystem (Fig. 3), prebuilt.

- :mod:`~systems.servo.parameters`: the SI parameter set, every value with unit and source;
- :mod:`~systems.servo.plant`: the graph from components and the derived equations;
- :mod:`~systems.servo.printed`: the paper's printed Eqs. (5)-(21) as data;
- :mod:`~systems.servo.compare`: the printed equations held against the derived ones;
- :mod:`~systems.servo.system`: the prebuilt systems ``servo`` and ``servo-constrained``
  for the ``lgraph`` command line.
"""

from .parameters import ServoParameters
from .plant import PAPER_NAMES, VARIANTS, servo_graph, symbolic_equations

__all__ = ["PAPER_NAMES", "VARIANTS", "ServoParameters", "servo_graph", "symbolic_equations"]
