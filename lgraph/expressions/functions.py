"""Sympy functions for the nonlinear laws of fluid power (and any other domain).

Every name in ``__all__`` is available in netlist expressions (``admittance =
"G*signed_sqrt(across)"``) and in strings given to :class:`lgraph.LinearGraph`.

``signed_sqrt(x)``
    ``sign(x)*sqrt(|x|)``: the turbulent orifice law ``Q = G signed_sqrt(dp)``. Exact; its
    derivative ``1/(2 sqrt(|x|))`` is infinite at ``x = 0``.
``signed_square(x)``
    ``x*|x|``: the inverse law, ``dp = C_R Q |Q|`` (derivative ``2|x|``, finite everywhere).
``reg_signed_sqrt(x, delta)``
    A regularised ``signed_sqrt``, in the spirit of Modelica ``Fluid.Utilities.regRoot2``:
    exactly ``signed_sqrt(x)`` for ``|x| >= delta`` and, below, the odd quintic

    .. math::

        \\sqrt{\\delta}\\,\\frac{45 s - 18 s^3 + 5 s^5}{32}, \\qquad s = x/\\delta,

    the unique odd polynomial of degree 5 that matches value, slope and curvature of
    ``signed_sqrt`` at ``|x| = delta`` (so the law is twice continuously differentiable). Its slope
    ``(45 - 54 s^2 + 25 s^4)/(32 sqrt(delta))`` has no real root, so the law is strictly monotone
    everywhere; at ``x = 0`` it is linear (laminar) with conductance ``45/(32 sqrt(delta))``
    times the turbulent coefficient, instead of the infinite slope of the exact law. The flow
    error is below ``0.18 G sqrt(delta)`` in the laminar band and zero above it.

The numeric layer (:func:`lgraph.numerics.compile`) replaces ``signed_sqrt(x)`` and the literal
pattern ``sign(x)*sqrt(Abs(x))`` by ``reg_signed_sqrt(x, delta)`` by default, so that the model
Jacobian stays finite when a flow reverses; symbolic work keeps the exact law.
"""

from __future__ import annotations

import math

import sympy as sp

__all__ = ["reg_signed_sqrt", "signed_sqrt", "signed_square"]


def _is_num(*args) -> bool:
    return all(a.is_Number for a in args)


class signed_sqrt(sp.Function):
    """``signed_sqrt(x) = sign(x) * sqrt(|x|)``, exact (turbulent orifice law).

    Examples
    --------
    >>> import sympy as sp
    >>> x = sp.Symbol("x")
    >>> signed_sqrt(-4)
    -2
    >>> sp.diff(signed_sqrt(x), x)
    1/(2*sqrt(Abs(x)))
    """

    nargs = 1

    @classmethod
    def eval(cls, x):
        if x.is_Number:
            return sp.sign(x) * sp.sqrt(sp.Abs(x))
        if x.could_extract_minus_sign():
            return -cls(-x)
        return None

    def fdiff(self, argindex=1):
        if argindex != 1:
            raise sp.ArgumentIndexError(self, argindex)
        return 1 / (2 * sp.sqrt(sp.Abs(self.args[0])))

    def _eval_is_extended_real(self):
        return self.args[0].is_extended_real

    def _eval_is_finite(self):
        return self.args[0].is_finite

    def _eval_rewrite_as_Abs(self, x, **kwargs):
        return sp.sign(x) * sp.sqrt(sp.Abs(x))

    _eval_rewrite_as_sign = _eval_rewrite_as_Abs

    def _eval_evalf(self, prec):
        x = self.args[0].evalf(prec)
        if x.is_Number:
            return (sp.sign(x) * sp.sqrt(sp.Abs(x))).evalf(prec)
        return None

    def _latex(self, printer, exp=None):
        x = printer._print(self.args[0])
        body = rf"\operatorname{{sgn}}\left({x}\right)\sqrt{{\left|{x}\right|}}"
        return rf"\left({body}\right)^{{{exp}}}" if exp else body

    @staticmethod
    def _imp_(x):
        import numpy as np

        return np.sign(x) * np.sqrt(np.abs(x))


class signed_square(sp.Function):
    """``signed_square(x) = x * |x|`` (turbulent pressure drop ``dp = C_R Q |Q|``).

    Examples
    --------
    >>> import sympy as sp
    >>> x = sp.Symbol("x")
    >>> signed_square(-3)
    -9
    >>> sp.diff(signed_square(x), x)
    2*Abs(x)
    """

    nargs = 1

    @classmethod
    def eval(cls, x):
        if x.is_Number:
            return x * sp.Abs(x)
        if x.could_extract_minus_sign():
            return -cls(-x)
        return None

    def fdiff(self, argindex=1):
        if argindex != 1:
            raise sp.ArgumentIndexError(self, argindex)
        return 2 * sp.Abs(self.args[0])

    def _eval_is_extended_real(self):
        return self.args[0].is_extended_real

    def _eval_rewrite_as_Abs(self, x, **kwargs):
        return x * sp.Abs(x)

    def _eval_evalf(self, prec):
        x = self.args[0].evalf(prec)
        if x.is_Number:
            return (x * sp.Abs(x)).evalf(prec)
        return None

    def _latex(self, printer, exp=None):
        x = printer._print(self.args[0])
        body = rf"\left({x}\right)\left|{x}\right|"
        return rf"\left({body}\right)^{{{exp}}}" if exp else body

    @staticmethod
    def _imp_(x):
        import numpy as np

        return x * np.abs(x)


def _quintic(s):
    """The laminar-band polynomial (times sqrt(delta)) of :class:`reg_signed_sqrt`."""
    return (45 * s - 18 * s**3 + 5 * s**5) / 32


def _quintic_slope(s):
    return (45 - 54 * s**2 + 25 * s**4) / 32


class reg_signed_sqrt(sp.Function):
    """Regularised signed square root: exact above ``|x| = delta``, laminar below.

    ``reg_signed_sqrt(x, delta) = signed_sqrt(x)`` for ``|x| >= delta``, else
    ``sqrt(delta) * (45 s - 18 s**3 + 5 s**5)/32`` with ``s = x/delta``. Twice continuously
    differentiable, odd, strictly increasing, slope ``45/(32 sqrt(delta))`` at zero.

    Parameters
    ----------
    x : sympy.Expr
        The argument (a pressure drop for an orifice).
    delta : sympy.Expr
        Transition value (> 0), in the units of ``x``.

    Examples
    --------
    >>> import sympy as sp
    >>> reg_signed_sqrt(4, 1)
    2
    >>> reg_signed_sqrt(0, 1)
    0
    >>> float(sp.diff(reg_signed_sqrt(sp.Symbol("x"), 1), sp.Symbol("x")).subs("x", 0))
    1.40625
    """

    nargs = 2

    @classmethod
    def eval(cls, x, delta):
        if _is_num(x, delta):
            if delta <= 0:
                raise ValueError(f"reg_signed_sqrt: transition delta must be > 0, got {delta}")
            if abs(x) >= delta:
                return sp.sign(x) * sp.sqrt(sp.Abs(x))
            return sp.sqrt(delta) * _quintic(x / delta)
        if x.is_zero:
            return sp.S.Zero
        if x.could_extract_minus_sign():
            return -cls(-x, delta)
        return None

    def fdiff(self, argindex=1):
        x, delta = self.args
        if argindex == 1:
            return reg_signed_sqrt_slope(x, delta)
        if argindex == 2:
            s = x / delta
            inner = (_quintic(s) - 2 * s * _quintic_slope(s)) / (2 * sp.sqrt(delta))
            return sp.Piecewise((sp.S.Zero, sp.Abs(x) >= delta), (inner, True))
        raise sp.ArgumentIndexError(self, argindex)

    def _eval_is_extended_real(self):
        return self.args[0].is_extended_real

    def _eval_rewrite_as_Piecewise(self, x, delta, **kwargs):
        return sp.Piecewise(
            (sp.sign(x) * sp.sqrt(sp.Abs(x)), sp.Abs(x) >= delta),
            (sp.sqrt(delta) * _quintic(x / delta), True),
        )

    def _eval_evalf(self, prec):
        x, delta = (a.evalf(prec) for a in self.args)
        if _is_num(x, delta):
            return self.func(x, delta).evalf(prec)
        return None

    def _latex(self, printer, exp=None):
        x, delta = (printer._print(a) for a in self.args)
        body = rf"\operatorname{{sgn}}_{{{delta}}}\left({x}\right)\sqrt{{\left|{x}\right|}}"
        return rf"\left({body}\right)^{{{exp}}}" if exp else body

    @staticmethod
    def _imp_(x, delta):
        import numpy as np

        x = np.asarray(x, dtype=float)
        s = x / delta
        inner = math.sqrt(delta) * (45 * s - 18 * s**3 + 5 * s**5) / 32
        return np.where(np.abs(x) >= delta, np.sign(x) * np.sqrt(np.abs(x)), inner)


class reg_signed_sqrt_slope(sp.Function):
    """Derivative of :class:`reg_signed_sqrt` with respect to ``x`` (used by Jacobians).

    ``1/(2 sqrt(|x|))`` for ``|x| >= delta``, else ``(45 - 54 s**2 + 25 s**4)/(32 sqrt(delta))``.
    Finite and positive everywhere. Not part of ``__all__``: it appears only as a derivative.
    """

    nargs = 2

    @classmethod
    def eval(cls, x, delta):
        if _is_num(x, delta):
            if abs(x) >= delta:
                return 1 / (2 * sp.sqrt(sp.Abs(x)))
            return _quintic_slope(x / delta) / sp.sqrt(delta)
        if x.could_extract_minus_sign():
            return cls(-x, delta)
        return None

    def _eval_rewrite_as_Piecewise(self, x, delta, **kwargs):
        return sp.Piecewise(
            (1 / (2 * sp.sqrt(sp.Abs(x))), sp.Abs(x) >= delta),
            (_quintic_slope(x / delta) / sp.sqrt(delta), True),
        )

    def fdiff(self, argindex=1):
        x, delta = self.args
        s = x / delta
        if argindex == 1:
            outer = -sp.sign(x) / (4 * sp.Abs(x) ** sp.Rational(3, 2))
            inner = (-108 * s + 100 * s**3) / (32 * delta ** sp.Rational(3, 2))
        elif argindex == 2:
            outer = sp.S.Zero
            inner = sp.diff(_quintic_slope(s) / sp.sqrt(delta), delta)
        else:
            raise sp.ArgumentIndexError(self, argindex)
        return sp.Piecewise((outer, sp.Abs(x) >= delta), (inner, True))

    def _eval_is_extended_positive(self):
        return True if self.args[0].is_extended_real else None

    def _eval_evalf(self, prec):
        x, delta = (a.evalf(prec) for a in self.args)
        if _is_num(x, delta):
            return self.func(x, delta).evalf(prec)
        return None

    def _latex(self, printer, exp=None):
        x, delta = (printer._print(a) for a in self.args)
        body = rf"\operatorname{{sgn}}_{{{delta}}}'\left({x}\right)"
        return rf"\left({body}\right)^{{{exp}}}" if exp else body

    @staticmethod
    def _imp_(x, delta):
        import numpy as np

        x = np.asarray(x, dtype=float)
        s = x / delta
        inner = (45 - 54 * s**2 + 25 * s**4) / (32 * math.sqrt(delta))
        with np.errstate(divide="ignore"):
            outer = 0.5 / np.sqrt(np.abs(x))
        return np.where(np.abs(x) >= delta, outer, inner)
