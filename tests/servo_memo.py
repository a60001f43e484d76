"""``lgraph compare-paper``'s two expensive steps, computed once per test process (a test
helper).

``lgraph.systems.servo.report.compare_paper`` runs ``model_views`` and then ``compare`` (the printed
Eqs. (5)-(21) held against the derived model: tens of seconds of sympy each time). Both are
deterministic in their arguments (``tests/test_servo_compare.py`` checks that the outcome does
not depend on the seed of the random points), so the tests that only format, write or count the
comparison share one computation: the ``shared_comparison`` fixture (``tests/conftest.py``)
puts these memoised functions in place of ``report``'s, and ``compare_paper`` and the command
line still run all of their own code on them.
"""

from __future__ import annotations

from lgraph.systems.servo import compare as _compare_module
from lgraph.systems.servo import views as _views_module
from lgraph.systems.servo.parameters import ServoParameters
from lgraph.systems.servo.printed import PRINTED

_MEMO: dict = {}


def model_views(params: ServoParameters | None = None, *, variant: str = "servo"):
    """``lgraph.systems.servo.views.model_views``, once per ``(params, variant)``."""
    key = ("views", params or ServoParameters(), variant)
    if key not in _MEMO:
        _MEMO[key] = _views_module.model_views(params, variant=variant)
    return _MEMO[key]


def compare(views, *, equations=PRINTED, seed: int = 0):
    """``lgraph.systems.servo.compare.compare``, once per views object and seed of the printed
    equations (altered equations are always compared afresh)."""
    if equations is not PRINTED:
        return _compare_module.compare(views, equations=equations, seed=seed)
    key = ("findings", id(views), seed)
    hit = _MEMO.get(key)
    if hit is None or hit[0] is not views:  # the views are kept alive in the entry
        hit = _MEMO[key] = (views, _compare_module.compare(views, equations=equations,
                                                           seed=seed))
    return list(hit[1])
