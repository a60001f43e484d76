"""An independent oracle for lgraph: the sparse tableau pencil of a linear network.

This module deliberately does **not** import :mod:`lgraph`. From a netlist mapping (the dict shape
of lgraph's TOML netlists, numeric element values only) it builds the sparse tableau DAE

.. math:: E \\, w' = A \\, w

over the unknowns ``w = (node potentials of every non-reference node, across and through of every
edge)``; a two-port contributes one edge per port, a ``[[displacement]]`` one extra unknown. The
rows are, in order:

* one node-potential definition per edge: ``0 = e_a - e_b - across`` (``e_ground = 0``; every
  domain has its own ``"ground"``, so nodes are keyed by ``(domain, name)``);
* one through balance (KCL) per non-reference node: the sum of the throughs of the edges leaving
  the node (edge ``a -> b`` carries its through out of ``a``) is zero;
* the elemental laws, with every source set to zero (only the free response matters for the
  eigenvalues): A-type ``C across' = through``; T-type ``L through' = across``; D-type
  ``0 = across - R through``; across source ``0 = across``; through source ``0 = through``;
  transformer ``0 = across2 - N across1``, ``0 = through2 + through1 / N``; gyrator
  ``0 = through2 + G across1``, ``0 = across2 - through1 / G``; displacement ``x' = e_a - e_b``.

The characteristic polynomial of a correctly derived state model is, up to a constant factor,
``det(s E - A)``; so the eigenvalues of lgraph's ``A`` must be the finite generalised eigenvalues
of this pencil, as a multiset.

Counting the finite eigenvalues robustly
----------------------------------------
Telling a finite eigenvalue from a perturbed infinite one by a threshold on ``beta`` is fragile:
a tableau pencil of index ``k`` has infinite Jordan blocks of size ``k``, which floating-point QZ
perturbs to ``|lambda| ~ eps**(-1/k)`` (about ``2e5`` for ``k = 3``). The oracle therefore
*counts* the finite eigenvalues exactly and uses floating point only to *locate* them:

1. Every float value is an exact dyadic rational (:class:`fractions.Fraction`), so ``E`` and ``A``
   are exact rational matrices. They are reduced modulo the prime ``p = 2**31 - 1``.
2. For a random shift ``sigma`` with ``det(A - sigma E) != 0 (mod p)`` the pencil is regular
   (if four random shifts all give a zero determinant, the pencil is declared singular:
   :class:`SingularPencilError`; a regular pencil of size ``n`` has at most ``n`` such roots
   among ``p`` values). With ``M = (A - sigma E)^{-1} E``,
   ``det(s E - A) = det(sigma E - A) det(I - (s - sigma) M)``, so the degree of the
   characteristic polynomial, i.e. the number of finite eigenvalues, is the number of non-zero
   eigenvalues of ``M``: the rank at which ``rank(M^k)`` stops decreasing (Fitting's lemma, valid
   over any field). Over ``GF(p)`` this is exact; it can differ from the rational answer only
   if ``p`` happens to divide the numerator of the leading coefficient of ``det(s E - A)``
   (about one chance in ``p``).
3. ``scipy.linalg.eig(A, E, homogeneous_eigvals=True)`` gives the pairs ``(alpha, beta)``; they
   are sorted by their chordal angle ``atan2(|alpha|, |beta|)`` and the ``n_finite`` smallest
   are kept as ``alpha / beta``. The oracle then checks that the kept and dropped groups are
   separated by at least :data:`GAP` in modulus, and raises :class:`OracleError` otherwise
   (it never guesses).
"""

from __future__ import annotations

import random
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np
import scipy.linalg
from scipy.optimize import linear_sum_assignment

__all__ = [
    "GAP",
    "PRIME",
    "OracleError",
    "SingularPencilError",
    "Tableau",
    "build_tableau",
    "count_finite",
    "finite_eigenvalues",
    "match_spectra",
]

#: The prime modulus of the exact rank computations.
PRIME = 2_147_483_647
#: Minimum ratio between the smallest dropped (infinite) and the largest kept (finite) modulus.
GAP = 1.0e3

ONE_PORTS = ("A", "T", "D", "across_source", "through_source")
TWO_PORTS = ("transformer", "gyrator")


class OracleError(Exception):
    """The oracle cannot give a trustworthy answer for this netlist."""


class SingularPencilError(OracleError):
    """``det(s E - A)`` vanishes identically: the network is structurally ill-posed."""


@dataclass(frozen=True)
class Tableau:
    """The sparse tableau pencil ``E w' = A w`` of a network.

    Attributes
    ----------
    unknowns : tuple of str
        Names of the entries of ``w`` (``e:<domain>:<node>``, ``u:<edge>``, ``i:<edge>``,
        ``x:<displacement>``).
    rows : tuple of str
        What each equation is.
    e_entries, a_entries : dict
        Exact non-zero entries ``(row, column) -> Fraction`` of ``E`` and ``A``.
    """

    unknowns: tuple[str, ...]
    rows: tuple[str, ...]
    e_entries: dict[tuple[int, int], Fraction]
    a_entries: dict[tuple[int, int], Fraction]

    @property
    def size(self) -> int:
        """Number of unknowns (= number of equations)."""
        return len(self.unknowns)

    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(E, A)`` as float arrays."""
        return self._dense(self.e_entries, float), self._dense(self.a_entries, float)

    def matrices_mod(self, p: int = PRIME) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(E, A)`` reduced modulo the prime ``p`` (int64 arrays)."""
        return self._dense(self.e_entries, lambda q: _to_mod(q, p)), self._dense(
            self.a_entries, lambda q: _to_mod(q, p)
        )

    def _dense(self, entries, convert) -> np.ndarray:
        dtype = np.float64 if convert is float else np.int64
        out = np.zeros((self.size, self.size), dtype=dtype)
        for (r, c), q in entries.items():
            out[r, c] = convert(q)
        return out


def _to_mod(q: Fraction, p: int) -> int:
    den = q.denominator % p
    if den == 0:  # pragma: no cover - denominators are powers of two or small integers
        raise OracleError(f"value {q} has a denominator divisible by the modulus")
    return q.numerator % p * pow(den, -1, p) % p


def _exact(value: Any, parameters: Mapping[str, Any], what: str) -> Fraction:
    """The exact rational value of a numeric netlist value (or of a parameter name)."""
    if isinstance(value, str):
        if value not in parameters:
            raise OracleError(f"{what}: value {value!r} is neither a number nor a parameter")
        value = parameters[value]
    if isinstance(value, bool) or not isinstance(value, int | float | Fraction):
        raise OracleError(f"{what}: the oracle needs a numeric value, got {value!r}")
    q = Fraction(value)
    if q == 0:
        raise OracleError(f"{what}: zero value")
    return q


class _Builder:
    """Accumulates unknowns and exact equation rows."""

    def __init__(self) -> None:
        self.unknowns: list[str] = []
        self.index: dict[str, int] = {}
        self.rows: list[str] = []
        self.e: dict[tuple[int, int], Fraction] = {}
        self.a: dict[tuple[int, int], Fraction] = {}

    def unknown(self, name: str) -> int:
        if name not in self.index:
            self.index[name] = len(self.unknowns)
            self.unknowns.append(name)
        return self.index[name]

    def row(self, what: str, *, e=(), a=()) -> None:
        r = len(self.rows)
        self.rows.append(what)
        for target, terms in ((self.e, e), (self.a, a)):
            for col, coef in terms:
                if col is None:  # the reference potential
                    continue
                coef = Fraction(coef)
                new = target.get((r, col), Fraction(0)) + coef
                if new == 0:
                    target.pop((r, col), None)
                else:
                    target[(r, col)] = new


def _ports(element: Mapping[str, Any]) -> list[tuple[str, str, str]]:
    """``[(domain, a, b), ...]`` for each port of an element."""
    kind, name = element["kind"], element["name"]
    domain, nodes = element["domain"], element["nodes"]
    if kind in ONE_PORTS:
        if not isinstance(domain, str) or len(nodes) != 2 or not all(
            isinstance(n, str) for n in nodes
        ):
            raise OracleError(f"{name}: a one-port needs one domain and two nodes")
        return [(domain, nodes[0], nodes[1])]
    if kind in TWO_PORTS:
        domains = [domain, domain] if isinstance(domain, str) else list(domain)
        if len(domains) != 2 or len(nodes) != 2 or not all(len(p) == 2 for p in nodes):
            raise OracleError(f"{name}: a two-port needs two domains and two node pairs")
        return [(d, p[0], p[1]) for d, p in zip(domains, nodes, strict=True)]
    raise OracleError(f"{name}: unknown element kind {kind!r}")


def build_tableau(mapping: Mapping[str, Any]) -> Tableau:
    """Build the sparse tableau pencil of a netlist mapping.

    Parameters
    ----------
    mapping : mapping
        ``{"element": [...], "parameters": {...}, "displacement": [...]}`` as in lgraph's TOML
        netlists. Element values must be numbers, or names of numeric ``parameters``; source
        values are ignored (sources are set to zero).

    Returns
    -------
    Tableau
    """
    parameters = mapping.get("parameters", {}) or {}
    elements = list(mapping.get("element", []))
    b = _Builder()

    def potential(domain: str, node: str) -> int | None:
        return None if node == "ground" else b.unknown(f"e:{domain}:{node}")

    edges: list[tuple[str, str, str, int, int]] = []  # (domain, a, b, u column, i column)
    laws: list[tuple[Mapping[str, Any], list[tuple[int, int]]]] = []
    for el in elements:
        cols = []
        for k, (dom, na, nb) in enumerate(_ports(el), start=1):
            if na == nb:
                raise OracleError(f"{el['name']}: both ends on node {na!r}")
            tag = el["name"] if el["kind"] in ONE_PORTS else f"{el['name']}_{k}"
            u, i = b.unknown(f"u:{tag}"), b.unknown(f"i:{tag}")
            potential(dom, na)
            potential(dom, nb)
            edges.append((dom, na, nb, u, i))
            cols.append((u, i))
        laws.append((el, cols))
    displacements = list(mapping.get("displacement", []) or [])
    for d in displacements:
        potential(d["domain"], d["nodes"][0])
        potential(d["domain"], d["nodes"][1])
        b.unknown(f"x:{d['name']}")

    # Node-potential definition of every edge's across.
    for dom, na, nb, u, _ in edges:
        b.row(f"across {b.unknowns[u][2:]}", a=[(potential(dom, na), 1), (potential(dom, nb), -1),
                                                 (u, -1)])
    # Through balance at every non-reference node.
    nodes = [n for n in b.unknowns if n.startswith("e:")]
    for node in nodes:
        terms = []
        for dom, na, nb, _, i in edges:
            if f"e:{dom}:{na}" == node:
                terms.append((i, 1))
            if f"e:{dom}:{nb}" == node:
                terms.append((i, -1))
        b.row(f"balance {node[2:]}", a=terms)
    # Elemental laws.
    for el, cols in laws:
        kind, name = el["kind"], el["name"]
        (u, i) = cols[0]
        if kind in ("A", "T", "D", "transformer", "gyrator"):
            v = _exact(el.get("value"), parameters, name)
            if v < 0 and kind in ("A", "T", "D"):
                raise OracleError(f"{name}: negative value {v}")
        if kind == "A":
            b.row(f"law {name}", e=[(u, v)], a=[(i, 1)])
        elif kind == "T":
            b.row(f"law {name}", e=[(i, v)], a=[(u, 1)])
        elif kind == "D":
            b.row(f"law {name}", a=[(u, 1), (i, -v)])
        elif kind == "across_source":
            b.row(f"law {name}", a=[(u, 1)])
        elif kind == "through_source":
            b.row(f"law {name}", a=[(i, 1)])
        else:
            (u2, i2) = cols[1]
            if kind == "transformer":
                b.row(f"law {name} across", a=[(u2, 1), (u, -v)])
                b.row(f"law {name} through", a=[(i2, 1), (i, 1 / v)])
            else:
                b.row(f"law {name} through", a=[(i2, 1), (u, v)])
                b.row(f"law {name} across", a=[(u2, 1), (i, -1 / v)])
    for d in displacements:
        dom, (na, nb) = d["domain"], d["nodes"]
        x = b.index[f"x:{d['name']}"]
        b.row(f"displacement {d['name']}", e=[(x, 1)],
              a=[(potential(dom, na), 1), (potential(dom, nb), -1)])
    if len(b.rows) != len(b.unknowns):  # pragma: no cover - by construction
        raise OracleError(f"{len(b.rows)} equations for {len(b.unknowns)} unknowns")
    return Tableau(tuple(b.unknowns), tuple(b.rows), b.e, b.a)


# ----------------------------------------------------------------------------- exact GF(p) algebra


def _matmul_mod(x: np.ndarray, y: np.ndarray, p: int = PRIME) -> np.ndarray:
    """``x @ y mod p`` without int64 overflow (split ``x`` into 15-bit and 16-bit halves)."""
    hi, lo = x >> 16, x & 0xFFFF
    return ((((hi @ y) % p) << 16) + lo @ y) % p


def _eliminate(m: np.ndarray, ncols: int, p: int, *, full: bool) -> tuple[np.ndarray, int]:
    """Row-reduce the first ``ncols`` columns of ``m`` modulo ``p``; return ``(m, rank)``."""
    m = m % p
    r = 0
    for c in range(ncols):
        if r == m.shape[0]:
            break
        nz = np.nonzero(m[r:, c])[0]
        if nz.size == 0:
            continue
        piv = r + int(nz[0])
        if piv != r:
            m[[r, piv]] = m[[piv, r]]
        m[r] = m[r] * pow(int(m[r, c]), -1, p) % p
        f = m[:, c].copy()
        if full:
            f[r] = 0  # Gauss-Jordan: clear the column everywhere else
        else:
            f[: r + 1] = 0  # echelon form: clear below the pivot only
        m = (m - np.outer(f, m[r]) % p) % p
        r += 1
    return m, r


def _rank_mod(m: np.ndarray, p: int = PRIME) -> int:
    return _eliminate(m, m.shape[1], p, full=False)[1]


def _solve_mod(a: np.ndarray, rhs: np.ndarray, p: int = PRIME) -> np.ndarray | None:
    """``a^{-1} rhs mod p``, or ``None`` if ``a`` is singular modulo ``p``."""
    n = a.shape[0]
    m, rank = _eliminate(np.concatenate([a, rhs], axis=1), n, p, full=True)
    return m[:, n:] if rank == n else None


def count_finite(tableau: Tableau, *, p: int = PRIME, tries: int = 4, seed: int = 20240527) -> int:
    """The exact number of finite eigenvalues, ``deg det(s E - A)``, computed over ``GF(p)``.

    Raises
    ------
    SingularPencilError
        If ``det(s E - A)`` vanishes for ``tries`` random shifts (the pencil is singular).
    """
    e, a = tableau.matrices_mod(p)
    rng = random.Random(seed)
    for _ in range(tries):
        sigma = rng.randrange(1, p)
        m = _solve_mod((a - sigma * e) % p, e, p)
        if m is not None:
            break
    else:
        raise SingularPencilError("det(sE - A) vanishes identically: the network is ill-posed")
    rank, power = _rank_mod(m, p), m
    while rank > 0:
        power = _matmul_mod(power, m, p)
        nxt = _rank_mod(power, p)
        if nxt == rank:
            break
        rank = nxt
    return rank


# ------------------------------------------------------------------------------ numeric eigenvalues


def finite_eigenvalues(mapping: Mapping[str, Any] | Tableau) -> np.ndarray:
    """The finite generalised eigenvalues of the tableau pencil of a network.

    Parameters
    ----------
    mapping : mapping or Tableau
        A netlist mapping (see :func:`build_tableau`) or an already built tableau.

    Returns
    -------
    numpy.ndarray
        Complex array of length ``deg det(s E - A)``, sorted by modulus.

    Raises
    ------
    SingularPencilError
        If the pencil is singular (structurally ill-posed network).
    OracleError
        If the finite and infinite eigenvalues are not clearly separated numerically.
    """
    tab = mapping if isinstance(mapping, Tableau) else build_tableau(mapping)
    n_finite = count_finite(tab)
    e, a = tab.matrices()
    alpha, beta = scipy.linalg.eig(a, e, right=False, homogeneous_eigvals=True)
    angle = np.arctan2(np.abs(alpha), np.abs(beta))
    order = np.argsort(angle, kind="stable")
    kept, dropped = order[:n_finite], order[n_finite:]
    with np.errstate(divide="ignore", invalid="ignore"):
        modulus = np.where(np.abs(beta) > 0, np.abs(alpha) / np.abs(beta), np.inf)
    if kept.size and np.any(np.abs(beta[kept]) == 0):
        raise OracleError("an eigenvalue counted as finite has beta = 0")
    if kept.size and dropped.size:
        big, small = modulus[kept].max(), modulus[dropped].min()
        if not small > GAP * max(big, 1.0):
            raise OracleError(
                f"finite/infinite eigenvalues not separated: largest kept |lambda| = {big:.3g}, "
                f"smallest dropped |lambda| = {small:.3g} (n_finite = {n_finite})"
            )
    lam = alpha[kept] / beta[kept]
    return lam[np.argsort(np.abs(lam), kind="stable")]


def match_spectra(
    got: Sequence[complex] | np.ndarray,
    want: Sequence[complex] | np.ndarray,
    *,
    rtol: float = 1e-6,
    atol: float = 1e-9,
) -> list[str]:
    """Compare two spectra as multisets; return a list of problems (empty if they agree).

    Eigenvalues are paired by a minimum-cost assignment on ``|got_i - want_j|`` (so complex pairs
    and repeated eigenvalues need no sorting convention). A pair agrees if
    ``|g - w| <= rtol * max(|g|, |w|) + atol * max(1, rho)``, ``rho`` the largest modulus of
    either spectrum; the absolute part only matters for (near) zero eigenvalues.
    """
    g = np.asarray(got, dtype=complex).ravel()
    w = np.asarray(want, dtype=complex).ravel()
    if g.size != w.size:
        return [f"{g.size} eigenvalues, expected {w.size}: got {np.sort_complex(g)}, "
                f"expected {np.sort_complex(w)}"]
    if g.size == 0:
        return []
    cost = np.abs(g[:, None] - w[None, :])
    rows, cols = linear_sum_assignment(cost)
    rho = max(np.abs(g).max(), np.abs(w).max(), 1.0)
    problems = []
    for r, c in zip(rows, cols, strict=True):
        tol = rtol * max(abs(g[r]), abs(w[c])) + atol * rho
        if abs(g[r] - w[c]) > tol:
            problems.append(f"eigenvalue {g[r]:.12g} vs expected {w[c]:.12g} "
                            f"(|diff| = {abs(g[r] - w[c]):.3g} > {tol:.3g})")
    return problems
