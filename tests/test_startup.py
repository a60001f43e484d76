"""Start-up: what a command loads before it answers (issue 26), and that the light path
answers exactly what the full derivation does.

Timings are not asserted here (``benchmarks/startup.py`` measures them); the tests hold the
properties the speed comes from: ``lgraph equations servo`` from the memo imports neither
networkx, numpy nor scipy, and ``import lgraph.numerics`` imports no scipy.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Run the command line in a fresh process; its stdout, then the loaded top-level packages.
_CLI = ("import sys\nfrom lgraph.cli import main\nrc = main(sys.argv[1:])\n"
        "print(sorted({m.split('.')[0] for m in sys.modules}), file=sys.stderr)\n"
        "raise SystemExit(rc)")


def _run(args: list[str], cache: Path, *, memo: bool = True) -> tuple[str, set[str]]:
    env = {**os.environ, "LGRAPH_CACHE_DIR": str(cache),
           "LGRAPH_CLOSEDLOOP_CACHE": "1" if memo else "0"}
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    r = subprocess.run([sys.executable, "-c", _CLI, *args], capture_output=True, text=True,
                       timeout=300, cwd=ROOT, env=env)
    assert r.returncode == 0, r.stderr
    loaded = _names(r.stderr.strip().splitlines()[-1])
    return r.stdout, loaded


def _names(line: str) -> set[str]:
    """``"['a', 'b']"`` -> ``{"a", "b"}`` without evaluating the text."""
    assert line.startswith("[") and line.endswith("]"), line
    return {p.strip().strip("'") for p in line[1:-1].split(",") if p.strip()}


@pytest.mark.parametrize("fmt", ["text", "json"])
def test_equations_servo_from_the_memo_is_light_and_unchanged(tmp_path, fmt):
    cache = tmp_path / "cache"
    cache.mkdir(mode=0o700)
    args = ["equations", "servo", "--format", fmt]
    derived, loaded_first = _run(args, cache, memo=False)  # the full derivation
    assert "networkx" in loaded_first  # the derivation does sort blocks with networkx
    _run(args, cache)  # fills the memo
    remembered, loaded = _run(args, cache)
    assert remembered == derived
    assert "P_CL1" in remembered and "x_p" in remembered
    assert not loaded & {"networkx", "numpy", "scipy", "numba", "matplotlib"}, loaded


def test_import_numerics_loads_no_scipy():
    code = ("import sys, lgraph.numerics\n"
            "print(sorted(m for m in sys.modules if m == 'scipy' or m.startswith('scipy.')))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=120, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]"


def test_import_blocks_loads_no_networkx_until_a_diagram_is_closed(tmp_path):
    """networkx is imported in the functions that sort signals (``lgraph.blocks.assemble``,
    ``closedloop``, ``runtime``), not when ``lgraph.blocks`` is imported; closing a loop
    (with the closed-loop memo off, so the assembly runs) reaches those imports."""
    code = ("import sys, lgraph.blocks as b\n"
            "print('networkx' in sys.modules)\n"
            "d = b.Diagram('loop')\n"
            "e, i = b.Sum('e', '+-'), b.Integrator('I')\n"
            "d.connect(b.Constant('r', 1.0), e['u1'])\n"
            "d.connect(i, e['u2'])\n"
            "d.connect(e, i['u'])\n"
            "xdot = d.build().equations.derivative('I.x')\n"
            "print('networkx' in sys.modules, xdot)")
    env = {**os.environ, "LGRAPH_CACHE_DIR": str(tmp_path), "LGRAPH_CLOSEDLOOP_CACHE": "0"}
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=120, cwd=ROOT, env=env)
    assert r.returncode == 0, r.stderr
    before, after = r.stdout.strip().splitlines()
    assert before == "False"
    assert after == "True 1.0 - I.x"  # x' = r - x of the integrator in the loop


def test_jacobians_for_the_integrators_with_scipy_sparse_imported_on_use():
    """The moved ``scipy.sparse`` import is reached: a banded Jacobian for odeint (LAPACK
    band storage, checked entry by entry) and a dense one from a sparse matrix.
    (``tests/test_numerics_trim.py`` reaches the moved ``scipy.optimize`` import.)"""
    import numpy as np

    from lgraph.numerics.linear_split import integrator_jacobian

    J = np.array([[1.0, 2.0, 0.0], [3.0, 4.0, 5.0], [0.0, 6.0, 7.0]])
    banded, opts = integrator_jacobian(lambda t, y: J, "odeint", (1, 1))
    assert opts == {"ml": 1, "mu": 1}
    # LAPACK band storage: ab[mu + i - j, j] = J[i, j]
    ab = banded(0.0, None)
    for i in range(3):
        for j in range(3):
            if abs(i - j) <= 1:
                assert ab[1 + i - j, j] == J[i, j]
    from scipy import sparse

    dense, _ = integrator_jacobian(lambda t, y: sparse.csr_array(J), "dense")
    assert np.array_equal(dense(0.0, None), J)
