"""Exception families of lgraph.

Every validation error collects *all* problems of a graph or file and is raised once. The
message lists one problem per line, each naming the element, node or parameter involved and
saying how to fix it; the list is also available as ``exc.problems``.

Families
--------
``ElementError``
    an element itself is wrong: duplicate or invalid name, unknown kind, wrong number of nodes,
    non-physical value, malformed expression.
``TopologyError``
    the graph is ill-posed: a loop of across sources, a cutset of through sources, a node that
    touches two domains, a dangling node, a part of the graph without a reference node.
``NetlistError``
    a netlist file cannot be read (TOML syntax, missing or unknown keys, wrong types).
``FormulationError``
    the equations cannot be formed (structurally singular, unsupported dependent storage).

All derive from :class:`ValidationError` (except ``FormulationError``), which derives from
:class:`LGraphError`. A validation that finds problems of several families raises a plain
``ValidationError`` listing all of them.
"""

from __future__ import annotations

from collections.abc import Iterable

__all__ = [
    "ElementError",
    "FormulationError",
    "LGraphError",
    "NetlistError",
    "TopologyError",
    "ValidationError",
]


class LGraphError(Exception):
    """Base of every error raised on purpose by lgraph.

    Parameters
    ----------
    problems : iterable of str
        One human-readable line per problem. A single string is accepted too.
    """

    def __init__(self, problems: Iterable[str] | str):
        if isinstance(problems, str):
            problems = [problems]
        self.problems: list[str] = list(problems)
        super().__init__(self._format())

    def _format(self) -> str:
        if len(self.problems) == 1:
            return self.problems[0]
        lines = [f"{len(self.problems)} problems:"]
        lines += [f"  - {p}" for p in self.problems]
        return "\n".join(lines)


class ValidationError(LGraphError):
    """Problems found while validating a graph or a netlist (possibly of several families)."""


class ElementError(ValidationError):
    """An element is malformed: name, kind, nodes, value or law."""


class TopologyError(ValidationError):
    """The graph's connections are ill-posed."""


class NetlistError(ValidationError):
    """A netlist file or mapping cannot be read."""


class FormulationError(LGraphError):
    """The state equations cannot be formed from a graph that passed validation."""


def raise_collected(found: list[tuple[type[ValidationError], str]]) -> None:
    """Raise once for a list of ``(family, message)`` pairs; do nothing if it is empty."""
    if not found:
        return
    families = {cls for cls, _ in found}
    cls = families.pop() if len(families) == 1 else ValidationError
    raise cls([msg for _, msg in found])
