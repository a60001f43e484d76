"""Element kinds: what each kind's law says and where it goes in the normal tree.

:class:`Kind` is a ``str`` enumeration: ``Kind.A == "A"``, ``Kind("across_source")`` is
``Kind.ACROSS_SOURCE``, and a kind prints, formats, hashes and serialises as its string, so
code and netlists that pass or compare kind strings keep working. Each member carries its
elemental law, the name of its value, and its rule in the normal tree (Rowell & Wormley):
across sources are always branches; then as many A-types as possible; one port of every
transformer and both or neither port of every gyrator; then D-types, then T-types; through
sources are always links.

Examples
--------
>>> Kind("A") is Kind.A, Kind.A == "A", f"{Kind.GYRATOR}"
(True, True, 'gyrator')
>>> Kind.A.law, Kind.A.state
('through = C d(across)/dt', 'across')
>>> [k.value for k in sorted(KINDS, key=lambda k: k.tree.weight)]
['across_source', 'A', 'transformer', 'gyrator', 'D', 'T', 'through_source']
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

__all__ = ["KINDS", "ONE_PORT_KINDS", "PREFERABLE_KINDS", "TWO_PORT_KINDS", "Kind", "TreeRule"]


@dataclass(frozen=True)
class TreeRule:
    """Where elements of a kind go in the normal tree.

    Attributes
    ----------
    placement : {"branch", "link", "ports", "choose"}
        ``"branch"``: always in the tree (across sources); ``"link"``: never (through
        sources); ``"ports"``: the two-port rule decides (one port of a transformer, both or
        neither of a gyrator); ``"choose"``: as many as the kind's rank allows.
    weight : float
        Kruskal weight band: lower bands enter the tree first (A 1, D 2 to 3, T 4).
    first, last : float or None
        The weight of an element the user prefers in the tree (first of its kind) or as a
        link (last of its kind); ``None`` where a preference cannot apply.
    """

    placement: str
    weight: float
    first: float | None = None
    last: float | None = None


_LAWS = {
    "A": "through = C d(across)/dt",
    "T": "across = L d(through)/dt",
    "D": "across = R through, or across = g(through), or through = h(across)",
    "across_source": "across = value",
    "through_source": "through = value",
    "transformer": "across2 = N across1, through2 = -through1/N",
    "gyrator": "through2 = -G across1, across2 = through1/G",
}
_VALUES = {"A": "capacitance", "T": "inductance", "D": "resistance",
           "across_source": "source value", "through_source": "source value",
           "transformer": "ratio", "gyrator": "modulus"}
_TREE = {
    "across_source": TreeRule("branch", 0.0),
    "A": TreeRule("choose", 1.0, 0.9, 1.1),
    "transformer": TreeRule("ports", 1.5),
    "gyrator": TreeRule("ports", 1.5),
    "D": TreeRule("choose", 2.5, 1.9, 3.5),
    "T": TreeRule("choose", 4.0, 3.9, 4.5),
    "through_source": TreeRule("link", 9.0),
}


class Kind(StrEnum):
    """The kind of a linear-graph element (a ``str``: ``Kind.D == "D"``).

    ==================  ===========================================  =================
    kind                elemental law                                value
    ==================  ===========================================  =================
    ``A``               through = C d(across)/dt                     capacitance C
    ``T``               across = L d(through)/dt                     inductance L
    ``D``               across = R through, across = g(through)      resistance R
                        or through = h(across)
    ``across_source``   across = value                               value
    ``through_source``  through = value                              value
    ``transformer``     across2 = N across1, through2 = -through1/N  ratio N
    ``gyrator``         through2 = -G across1, across2 = through1/G  modulus G
    ==================  ===========================================  =================
    """

    A = "A"
    T = "T"
    D = "D"
    ACROSS_SOURCE = "across_source"
    THROUGH_SOURCE = "through_source"
    TRANSFORMER = "transformer"
    GYRATOR = "gyrator"

    def __repr__(self) -> str:
        return repr(self.value)  # reads like the string it equals (lists, tuples, doctests)

    @classmethod
    def parse(cls, kind: object) -> Kind | None:
        """The kind named by ``kind`` (a :class:`Kind` or its string), or ``None``.

        >>> Kind.parse("D"), Kind.parse("resistor")
        ('D', None)
        """
        if isinstance(kind, cls):
            return kind
        if isinstance(kind, str):
            try:
                return cls(kind)
            except ValueError:
                return None
        return None

    @property
    def law(self) -> str:
        """The elemental law in words, e.g. ``"through = C d(across)/dt"``."""
        return _LAWS[self.value]

    @property
    def value_name(self) -> str:
        """What the element's value is: ``"capacitance"``, ``"ratio"``, ``"source value"``..."""
        return _VALUES[self.value]

    @property
    def tree(self) -> TreeRule:
        """Where the kind goes in the normal tree."""
        return _TREE[self.value]

    @property
    def is_two_port(self) -> bool:
        """True for transformers and gyrators (two edges)."""
        return self in (Kind.TRANSFORMER, Kind.GYRATOR)

    @property
    def is_source(self) -> bool:
        """True for across and through sources."""
        return self in (Kind.ACROSS_SOURCE, Kind.THROUGH_SOURCE)

    @property
    def is_storage(self) -> bool:
        """True for the energy stores (A- and T-types)."""
        return self in (Kind.A, Kind.T)

    @property
    def state(self) -> str | None:
        """The variable that is a state when the element is independent storage (``"across"``
        of a tree A-type, ``"through"`` of a link T-type), else ``None``."""
        return {"A": "across", "T": "through"}.get(self.value)

    @property
    def independent_in_tree(self) -> bool | None:
        """Where storage is independent: ``True`` for A (a branch), ``False`` for T (a link),
        ``None`` for the other kinds."""
        return {"A": True, "T": False}.get(self.value)


#: One-port kinds, in table order.
ONE_PORT_KINDS = (Kind.A, Kind.T, Kind.D, Kind.ACROSS_SOURCE, Kind.THROUGH_SOURCE)
#: Two-port kinds.
TWO_PORT_KINDS = (Kind.TRANSFORMER, Kind.GYRATOR)
#: Every kind.
KINDS = ONE_PORT_KINDS + TWO_PORT_KINDS
#: Kinds whose placement in the normal tree a user's preference may choose.
PREFERABLE_KINDS = tuple(k for k in KINDS if k.tree.placement == "choose")
