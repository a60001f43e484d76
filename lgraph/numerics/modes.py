"""Modes of a linear model: frequency, damping ratio and the states that dominate each.

Each eigenvalue ``lambda`` of ``A`` (a complex pair counted once) gives the undamped natural
frequency ``|lambda|/(2 pi)`` [Hz] and the damping ratio ``-Re(lambda)/|lambda|``; a real
eigenvalue is a first-order mode (damping 1 if stable, -1 if unstable, frequency ``|lambda|/(2
pi)`` as its corner frequency; 0 for an integrator). The dominant states are ranked by their
participation factors ``|w_i v_i|`` (right eigenvector ``v``, left eigenvector ``w``, normalised
so that ``w . v = 1``; Perez-Arriaga, Verghese and Schweppe), which are invariant to the states'
units.

Examples
--------
>>> import numpy as np
>>> m = modes(np.array([[0.0, 1.0], [-100.0, -2.0]]), ["x", "v"])
>>> f"{m[0].frequency_hz:.4f} Hz, zeta = {m[0].damping:.2f}", m[0].dominant[0][0]
('1.5915 Hz, zeta = 0.10', 'x')
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

__all__ = ["Mode", "modes"]


@dataclass(frozen=True)
class Mode:
    """One mode of ``x' = A x``.

    Attributes
    ----------
    eigenvalue : complex
        The eigenvalue (the one with positive imaginary part of a pair) [1/s].
    frequency_hz : float
        ``|lambda|/(2 pi)``.
    damping : float
        ``-Re(lambda)/|lambda|`` (``nan`` for a zero eigenvalue).
    dominant : tuple of (str, float)
        States with their participation share (summing to 1), largest first, down to 5 %.
    """

    eigenvalue: complex
    frequency_hz: float
    damping: float
    dominant: tuple[tuple[str, float], ...]

    @property
    def oscillatory(self) -> bool:
        """True for a complex pair."""
        return abs(self.eigenvalue.imag) > 1e-12 * max(abs(self.eigenvalue), 1.0)

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return {"eigenvalue": [self.eigenvalue.real, self.eigenvalue.imag],
                "frequency_hz": self.frequency_hz,
                "damping": None if math.isnan(self.damping) else self.damping,
                "dominant": [{"state": s, "share": p} for s, p in self.dominant]}


def modes(A, states: Sequence[str], *, threshold: float = 0.05) -> list[Mode]:
    """The modes of ``A``, slowest first.

    Parameters
    ----------
    A : array_like, shape (n, n)
    states : sequence of str
        Names of the states, in the order of ``A``'s rows.
    threshold : float
        Smallest participation share listed among the dominant states.

    Returns
    -------
    list of Mode
    """
    a = np.asarray(A, dtype=float)
    n = a.shape[0]
    if n == 0:
        return []
    if a.shape != (n, n) or len(states) != n:
        raise ValueError(f"A must be square with one name per state, got {a.shape} and "
                         f"{len(states)} names")
    lam, w, v = scipy.linalg.eig(a, left=True, right=True)
    # an eigenvalue below round-off of the largest is a zero (a free integrator): its sign
    # and size are noise, so it gets no damping rather than a random +-1
    radius = float(np.max(np.abs(lam)))
    lam = np.where(np.abs(lam) <= 1e-12 * radius, 0.0, lam)
    out = []
    for k in range(n):
        z = complex(lam[k])
        if z.imag < -1e-12 * max(abs(z), 1.0):
            continue  # the conjugate of a listed pair
        scale = np.vdot(w[:, k], v[:, k])
        p = np.abs(np.conj(w[:, k]) * v[:, k] / scale) if abs(scale) > 0 else np.abs(v[:, k])
        p = p / p.sum() if p.sum() > 0 else p
        order = np.argsort(-p)
        dom = tuple((states[i], float(p[i])) for i in order if p[i] >= threshold)
        mag = abs(z)
        damping = -z.real / mag if mag > 0 else math.nan
        out.append(Mode(z, mag / (2 * math.pi), damping, dom))
    return sorted(out, key=lambda m: (m.frequency_hz, m.damping))
