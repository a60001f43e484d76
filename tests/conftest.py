"""Test-session settings.

``backend="auto"`` (the default of ``compile``) means Python unless ``LGRAPH_BACKEND`` says
otherwise; the suite pins it to the Python right-hand side so that it behaves the same in any
environment (``LGRAPH_BACKEND=numba python -m pytest`` runs everything compiled). Tests of
the numba backend ask for it by name.
"""

import importlib.util
import os

import pytest

os.environ.setdefault("LGRAPH_BACKEND", "python")

#: Optional module -> the extra of pyproject.toml that brings it.
EXTRAS = {"matplotlib": "plot", "pandas": "pandas", "control": "control", "numba": "fast",
          "threadpoolctl": "fast", "tqdm": "progress", "distributed": "distributed",
          "pyarrow": "parquet", "nbformat": "notebook", "nbclient": "notebook", "fmpy": "fmi",
          "numbalsoda": "compiled", "pydot": "test", "lcapy": "bench", "BondGraphTools": "bench"}


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: takes more than about 5 s (deselect the fast "
                            "tier with -m 'not slow')")
    config.addinivalue_line("markers", "needs_extra(*modules): skipped, with the extra to "
                            "install, when an optional module is missing")


def pytest_collection_modifyitems(config, items):
    missing = {}
    for item in items:
        for mark in item.iter_markers("needs_extra"):
            for mod in mark.args:
                if mod not in missing:
                    missing[mod] = importlib.util.find_spec(mod) is None
                if missing[mod]:
                    extra = EXTRAS.get(mod, mod)
                    item.add_marker(pytest.mark.skip(
                        reason=f"needs {mod}: pip install -e '.[{extra}]' (or '.[all]')"))



@pytest.fixture
def shared_comparison(monkeypatch):
    """``compare-paper`` on views and findings computed once per process (``servo_memo``)."""
    import servo_memo

    from lgraph.systems.servo import report

    monkeypatch.setattr(report, "model_views", servo_memo.model_views)
    monkeypatch.setattr(report, "compare", servo_memo.compare)
    return servo_memo
