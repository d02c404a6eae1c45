"""Truncated Taylor-series ("jet") arithmetic for exact time derivatives.

This module owns the arithmetic that turns the plants' own scalar-generic
model code into a generator of exact time derivatives. A
:class:`Jet` holds the Taylor coefficients ``c_k = x⁽ᵏ⁾(t₀)/k!`` of one
scalar, ``k = 0 … n−1``. Sums, products, quotients, square roots and the
elementary functions the models use are propagated by the standard
recurrences, so ``f(jet)`` gives the Taylor coefficients of ``f(x(t))`` with
no truncation error: derivatives exact to floating point.

numpy's ufuncs on object arrays dispatch to the methods of the same names
(``np.sqrt(jet)`` calls ``jet.sqrt()``), which is what lets the generic model
code run on jets. The coefficients are plain Python lists of any Drake
scalar (float, AutoDiffXd, Expression), so jets are scalar-generic too.

:func:`taylor_coefficients_of_flow` expands the solution of an autonomous ODE:
its coefficients follow from ``x_{k+1} = [f(x)]_k / (k+1)``.
"""

from collections.abc import Callable, Sequence

import numpy as np
import pydrake.math as dm


def _product1(a, b):
    return [a[0] * b[0]]


def _product2(a, b):
    return [a[0] * b[0], a[0] * b[1] + a[1] * b[0]]


def _product3(a, b):
    a0, a1, a2 = a
    b0, b1, b2 = b
    return [a0 * b0, a0 * b1 + a1 * b0, a0 * b2 + a1 * b1 + a2 * b0]


def _product4(a, b):
    a0, a1, a2, a3 = a
    b0, b1, b2, b3 = b
    return [a0 * b0, a0 * b1 + a1 * b0, a0 * b2 + a1 * b1 + a2 * b0, a0 * b3 + a1 * b2 + a2 * b1 + a3 * b0]


def _product5(a, b):
    a0, a1, a2, a3, a4 = a
    b0, b1, b2, b3, b4 = b
    return [a0 * b0, a0 * b1 + a1 * b0, a0 * b2 + a1 * b1 + a2 * b0, a0 * b3 + a1 * b2 + a2 * b1 + a3 * b0,
            a0 * b4 + a1 * b3 + a2 * b2 + a3 * b1 + a4 * b0]


# Unrolled Cauchy products for the lengths the extractor uses (orders ≤ 4): the hot loop.
_CAUCHY_PRODUCTS = {1: _product1, 2: _product2, 3: _product3, 4: _product4, 5: _product5}


class Jet:
    """A truncated Taylor series in time of one scalar.

    Attributes:
        c: list of length ``n``; ``c[k]`` is the k-th Taylor coefficient
            (the k-th time derivative divided by ``k!``).
    """

    __slots__ = ("c",)
    __array_priority__ = 1000

    def __init__(self, coefficients: Sequence[object]):
        self.c = list(coefficients)

    @classmethod
    def constant(cls, value: object, order_count: int) -> "Jet":
        """Returns the jet of a constant ``value`` with ``order_count`` coefficients."""
        return cls([value] + [0.0 * value] * (order_count - 1))

    def __repr__(self) -> str:
        return f"Jet({self.c})"

    def _lift(self, other: object) -> "Jet":
        return other if isinstance(other, Jet) else Jet.constant(other, len(self.c))

    # Arithmetic -----------------------------------------------------------
    def __add__(self, other: object) -> "Jet":
        if isinstance(other, Jet):
            return Jet([a + b for a, b in zip(self.c, other.c)])
        return Jet([self.c[0] + other] + self.c[1:])

    __radd__ = __add__

    def __neg__(self) -> "Jet":
        return Jet([-a for a in self.c])

    def __pos__(self) -> "Jet":
        return self

    def __sub__(self, other: object) -> "Jet":
        if isinstance(other, Jet):
            return Jet([a - b for a, b in zip(self.c, other.c)])
        return Jet([self.c[0] - other] + self.c[1:])

    def __rsub__(self, other: object) -> "Jet":
        return Jet([other - self.c[0]] + [-a for a in self.c[1:]])

    def __mul__(self, other: object) -> "Jet":
        a = self.c
        if not isinstance(other, Jet):
            return Jet([x * other for x in a])
        b = other.c
        n = len(a)
        if n <= 5:
            return Jet(_CAUCHY_PRODUCTS[n](a, b))
        return Jet([sum(a[i] * b[k - i] for i in range(1, k + 1)) + a[0] * b[k] for k in range(n)])

    __rmul__ = __mul__

    def __truediv__(self, other: object) -> "Jet":
        if not isinstance(other, Jet):
            inverse = 1.0 / other
            return Jet([x * inverse for x in self.c])
        a, b = self.c, other.c
        inverse_b0 = 1.0 / b[0]
        out = [a[0] * inverse_b0]
        for k in range(1, len(a)):
            out.append((a[k] - sum(b[j] * out[k - j] for j in range(1, k + 1))) * inverse_b0)
        return Jet(out)

    def __rtruediv__(self, other: object) -> "Jet":
        return self._lift(other) / self

    def __pow__(self, exponent: int) -> "Jet":
        if exponent != int(exponent) or exponent < 0:
            raise ValueError("Jet powers must be non-negative integers")
        out = Jet.constant(1.0, len(self.c))
        for _ in range(int(exponent)):
            out = out * self
        return out

    # Calculus helpers -----------------------------------------------------
    def time_derivative(self) -> "Jet":
        """Returns the jet of ``dx/dt``, one coefficient shorter."""
        return Jet([k * self.c[k] for k in range(1, len(self.c))])

    def truncated(self, n: int) -> "Jet":
        """Returns the first ``n`` coefficients."""
        return Jet(self.c[:n])

    @staticmethod
    def integral(value0: object, rate: "Jet") -> "Jet":
        """Returns the jet with value ``value0`` whose time derivative is ``rate``."""
        return Jet([value0] + [r / (k + 1) for k, r in enumerate(rate.c)])

    # Elementary functions (numpy ufunc protocol for object arrays) --------
    def sqrt(self) -> "Jet":
        """The jet of ``√x``."""
        a = self.c
        out = [np.sqrt(a[0]) if isinstance(a[0], np.ndarray) else dm.sqrt(a[0])]  # columns of samples too
        inverse = 0.5 / out[0]
        for k in range(1, len(a)):
            out.append((a[k] - sum(out[j] * out[k - j] for j in range(1, k))) * inverse)
        return Jet(out)

    def _sin_cos(self) -> tuple["Jet", "Jet"]:
        a = self.c
        s, c = [dm.sin(a[0])], [dm.cos(a[0])]
        for k in range(1, len(a)):
            s.append(sum(j * a[j] * c[k - j] for j in range(1, k + 1)) / k)
            c.append(-sum(j * a[j] * s[k - j] for j in range(1, k + 1)) / k)
        return Jet(s), Jet(c)

    def sin(self) -> "Jet":
        """The jet of ``sin x``."""
        return self._sin_cos()[0]

    def cos(self) -> "Jet":
        """The jet of ``cos x``."""
        return self._sin_cos()[1]

    def exp(self) -> "Jet":
        """The jet of ``eˣ``."""
        a = self.c
        out = [dm.exp(a[0])]
        for k in range(1, len(a)):
            out.append(sum(j * a[j] * out[k - j] for j in range(1, k + 1)) / k)
        return Jet(out)

    def arctan2(self, x: object) -> "Jet":
        """``atan2(self, x)`` (rad): the angle of the point ``(x, self)``."""
        y, x = self, self._lift(x)
        n = len(y.c)
        value0 = dm.atan2(y.c[0], x.c[0])
        if n == 1:
            return Jet([value0])
        xs, ys = x.truncated(n - 1), y.truncated(n - 1)
        rate = (xs * y.time_derivative() - ys * x.time_derivative()) / (xs * xs + ys * ys)
        return Jet.integral(value0, rate)

    def arcsin(self) -> "Jet":
        """The jet of ``asin x`` (rad)."""
        n = len(self.c)
        value0 = dm.asin(self.c[0])
        if n == 1:
            return Jet([value0])
        xs = self.truncated(n - 1)
        return Jet.integral(value0, self.time_derivative() / (1.0 - xs * xs).sqrt())


def jets_from_coefficients(coefficients: Sequence[Sequence[object]]) -> np.ndarray:
    """Returns an object array of jets, one per row of Taylor coefficients."""
    return np.array([Jet(row) for row in coefficients] + [None], dtype=object)[:-1]


def coefficient_rows(values: Sequence[object], order_count: int) -> list[list[object]]:
    """Returns the first ``order_count`` coefficients of each jet (or constant) in ``values``."""
    rows = []
    for v in values:
        if isinstance(v, Jet):
            rows.append(v.c[:order_count])
        else:
            rows.append([v] + [0.0 * v] * (order_count - 1))
    return rows


def taylor_coefficients_of_flow(
    vector_field: Callable[[np.ndarray], np.ndarray], x0: Sequence[object], order: int
) -> list[list[object]]:
    """Returns the Taylor coefficients of the solution of ``ẋ = f(x)``, ``x(0) = x0``.

    Args:
        vector_field: scalar-generic ``f``, called with object arrays of jets.
        x0: initial state (m entries, any Drake scalar).
        order: highest coefficient wanted (``x⁽ᵒʳᵈᵉʳ⁾/order!``).

    Returns:
        m rows of ``order + 1`` coefficients.
    """
    rows = [[value] for value in x0]
    for k in range(order):
        rate = coefficient_rows(vector_field(jets_from_coefficients(rows)), k + 1)
        for row, rate_row in zip(rows, rate):
            row.append(rate_row[k] / (k + 1))
    return rows
