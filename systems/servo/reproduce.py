"""The figures ``lgraph reproduce`` knows, registered under the entry-point group
``lgraph.reproductions`` (``servo = lgraph.systems.servo.reproduce:REPRODUCTIONS``).

Each entry is ``f(out, *, progress) -> dict`` (:mod:`lgraph.systems.servo.figures`;
``effects``: :mod:`lgraph.systems.servo.effects`, the residual errors measured one effect at
a time).
"""

from __future__ import annotations

from lgraph.systems.servo.effects import effects
from lgraph.systems.servo.figures import fig5a, fig5b, fig5c, fig6a, fig6b

__all__ = ["REPRODUCTIONS"]

#: Figure name -> function writing ``<name>.png`` and ``<name>.json`` into a folder.
REPRODUCTIONS = {"fig5a": fig5a, "fig5b": fig5b, "fig5c": fig5c, "fig6a": fig6a,
                 "fig6b": fig6b, "effects": effects}
