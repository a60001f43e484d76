"""Test-session settings.

``backend="auto"`` (the default of ``compile``) means Python unless ``LGRAPH_BACKEND`` says
otherwise; the suite pins it to the Python right-hand side so that it behaves the same in any
environment (``LGRAPH_BACKEND=numba python -m pytest`` runs everything compiled). Tests of
the numba backend ask for it by name.
"""

import os

import pytest

os.environ.setdefault("LGRAPH_BACKEND", "python")



@pytest.fixture
def shared_comparison(monkeypatch):
    """``compare-paper`` on views and findings computed once per process (``servo_memo``)."""
    import servo_memo
    from lgraph.systems.servo import report

    monkeypatch.setattr(report, "model_views", servo_memo.model_views)
    monkeypatch.setattr(report, "compare", servo_memo.compare)
    return servo_memo
