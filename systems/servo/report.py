"""``lgraph compare-paper``: the comparison as text, JSON, or the whole Markdown document.

The Markdown document is ``docs/servo-equations.md``: each derived equation in LaTeX beside the
printed one, the cutset or loop it comes from, the findings in words, the control-oriented model
with ``K_sv`` and ``K_sv,o`` derived from the graph for both signs of the current, and the
nominal operating point with its modes. Regenerate it with::

    lgraph compare-paper servo --format markdown --output docs/servo-equations.md
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping

import sympy as sp

from lgraph.progress import logger
from lgraph.systems.servo.compare import Finding, ModelView, compare, findings_to_json
from lgraph.systems.servo.parameters import ServoParameters
from lgraph.systems.servo.views import model_views

__all__ = ["compare_paper", "comparison", "derived_gains"]

COMMAND = "lgraph compare-paper servo --format markdown --output docs/servo-equations.md"


def compare_paper(variant: str = "servo", params: ServoParameters | None = None, *,
                  fmt: str = "text") -> str:
    """The comparison of the printed Eqs. (5)-(21) with the derived model.

    Parameters
    ----------
    variant : {"servo", "servo-constrained"}
    params : ServoParameters, optional
    fmt : {"text", "json", "markdown"}

    Returns
    -------
    str
    """
    start = time.perf_counter()

    def step(line: str) -> None:
        logger.info("compare-paper %s: [%5.1f s] %s", variant, time.perf_counter() - start,
                    line)

    step("deriving the model views (memoised after the first run)")
    views = model_views(params, variant=variant)
    findings = comparison(views, step=step)
    if fmt == "json":
        text = json.dumps(findings_to_json(variant, findings), indent=2)
    elif fmt == "markdown":
        from lgraph.systems.servo.document import document

        step("writing the Markdown document (derived gains, operating point, modes)")
        text = document(variant, views, findings, params or ServoParameters())
    else:
        text = _text(variant, findings)
    step("done")
    return text


def comparison(views: Mapping[str, ModelView], *,
               step: Callable[[str], None] | None = None) -> list[Finding]:
    """``compare(views)``, or the findings an earlier run stored for the same model views.

    The findings (with the resolved and simplified expressions they hold) are kept in the
    private derived-data memo (:func:`lgraph.memo.remember`: HMAC-authenticated entries in
    ``$LGRAPH_CACHE_DIR/derived``, never an unsigned pickle loaded) under a key made of the
    fingerprint of every model view (:meth:`ModelView.fingerprint`: equations, extra
    quantities, parameter values, ranges), the printed equations, and the versions and source
    of lgraph, the components and this package. A changed parameter or a changed line of code
    is another key.

    Parameters
    ----------
    views : mapping
        ``{"full": ModelView, "ideal": ModelView}`` (:func:`~lgraph.systems.servo.model_views`).
    step : callable, optional
        Told, as a line of text, whether the comparison runs or was loaded.

    Returns
    -------
    list of Finding
        As :func:`~lgraph.systems.servo.compare.compare` returns them.

    Examples
    --------
    >>> lines = []
    >>> findings = comparison(model_views(), step=lines.append)  # derived once, then loaded
    >>> [f.status for f in findings if f.equation == "20"]
    ['agrees']
    """
    from lgraph.memo import remember
    from lgraph.systems.servo.plant import SOURCES
    from lgraph.systems.servo.printed import PRINTED

    say = step or (lambda line: None)
    ran = []

    def run() -> list[Finding]:
        ran.append(True)
        say("comparing the printed equations with the derived model (cached for the next "
            "run)")
        return compare(views)

    key = (tuple((name, v.fingerprint()) for name, v in sorted(views.items())), PRINTED)
    findings = remember("servo compare-paper findings", key, run, sources=SOURCES,
                        expect=list)
    if not ran:
        say("comparison loaded from the cache (same model views, parameters and lgraph)")
    return findings


def _text(variant: str, findings: list[Finding]) -> str:
    counts = {s: sum(f.status == s for f in findings)
              for s in ("agrees", "differs", "not comparable")}
    lines = [f"{variant}: the paper's Eqs. (5)-(21) against the derived model "
             f"({counts['agrees']} agree, {counts['differs']} differ, "
             f"{counts['not comparable']} not comparable)"]
    for f in findings:
        lines.append(f"Eq. ({f.equation:>2}) {f.status}")
        if f.reason:
            lines.append(f"    {f.reason}")
    return "\n".join(lines) + "\n"


def derived_gains(views=None) -> dict[str, dict[str, sp.Expr]]:
    """``K_sv`` and ``K_sv,o`` derived from the controller's view of the graph, per branch.

    ``y = dF_p/dt + A_p v_p`` (``F_p = A_1 P_1 - A_2 P_2``, differentiated along the derived
    equations, cross-port leakage neglected) is affine in the current on each branch; ``K_sv``
    is its slope, ``K_sv,o`` its value at zero current. Both are written in the form that
    holds in the paper's operating region (:data:`~lgraph.systems.servo.printed.REGION`,
    ``0 < P_1 < P_s``: ``sqrt(P_s - P_1)`` where the exact law has
    ``sign(P_1 - P_s) sqrt(|P_1 - P_s|)``).

    Derived once per controller's view (its :meth:`ModelView.fingerprint`) and kept in the
    signed derived-data memo, as :func:`comparison` keeps the findings.

    Returns
    -------
    dict
        ``{"i_sv > 0": {"y": ..., "K_sv": ..., "K_svo": ...}, "i_sv < 0": {...}}``.
    """
    from lgraph.memo import remember
    from lgraph.systems.servo.plant import SOURCES

    view = (views or model_views())["ideal"]
    return remember("servo derived gains", (view.fingerprint(),), lambda: _gains(view),
                    sources=SOURCES, expect=dict)


def _gains(view: ModelView) -> dict[str, dict[str, sp.Expr]]:
    from lgraph.equations.assume import parse_assumptions
    from lgraph.systems.servo.printed import REGION
    from lgraph.systems.servo.reading import read_printed
    from lgraph.systems.servo.resolve import Context, compact, resolve

    i = sp.Symbol("i_sv")
    n = view.values["i_N"]
    region = tuple(parse_assumptions(REGION))
    out = {}
    for tag, branch in (("i_sv > 0", (0.0, n)), ("i_sv < 0", (-n, 0.0))):
        ctx = Context(view, {sp.Symbol("G_in"): sp.S.Zero}, branch, None, region=region)
        y = compact(resolve(read_printed("d(F_p) + A_p*v_p"), ctx), ctx)
        slope = sp.factor_terms(sp.simplify(sp.diff(y, i)))
        out[tag] = {"y": y, "K_sv": slope, "K_svo": sp.factor_terms(sp.simplify(y - slope * i))}
    return out

