"""Truncated Taylor-series ("jet") arithmetic for exact time derivatives.

This module owns the arithmetic that turns the plants' own scalar-generic
model code into a generator of exact time derivatives (SPEC §5). A
:class:`Jet` holds the Taylor coefficients ``c_k = x⁽ᵏ⁾(t₀)/k!`` of one
scalar, ``k = 0 … n−1``. Sums, products, quotients, square roots and the
trigonometric functions the models use are propagated by the standard
recurrences, so ``f(jet)`` returns the Taylor coefficients of ``f(x(t))``
with no truncation error beyond floating point. numpy's ufuncs on object
arrays dispatch to the methods of the same names (``np.sqrt(jet)`` calls
``jet.sqrt()``), which is what lets the generic model code run on jets.

:func:`taylor_coefficients_of_flow` integrates an autonomous ODE in jets:
the coefficients of ``x(t)`` follow from ``x_{k+1} = [f(x)]_k / (k+1)``.
"""

from collections.abc import Callable

import numpy as np


def _as_coefficients(value: object, order_count: int) -> np.ndarray:
    if isinstance(value, Jet):
        return value.c
    out = np.zeros(order_count)
    out[0] = value
    return out


class Jet:
    """A truncated Taylor series in time of one scalar.

    Attributes:
        c: float array of length ``n``; ``c[k]`` is the k-th Taylor coefficient
            (``k!`` times the k-th time derivative).
    """

    __slots__ = ("c",)
    __array_priority__ = 1000

    def __init__(self, coefficients: np.ndarray):
        self.c = np.asarray(coefficients, dtype=float)

    @classmethod
    def constant(cls, value: float, order_count: int) -> "Jet":
        """Returns the jet of a constant ``value`` with ``order_count`` coefficients."""
        return cls(_as_coefficients(value, order_count))

    def derivative(self, k: int) -> float:
        """Returns the k-th time derivative ``k! c_k``."""
        return float(np.prod(np.arange(1, k + 1)) * self.c[k])

    def __repr__(self) -> str:
        return f"Jet({self.c.tolist()})"

    # Arithmetic -----------------------------------------------------------
    def __add__(self, other: object) -> "Jet":
        if isinstance(other, Jet):
            return Jet(self.c + other.c)
        out = self.c.copy()
        out[0] += other
        return Jet(out)

    __radd__ = __add__

    def __neg__(self) -> "Jet":
        return Jet(-self.c)

    def __pos__(self) -> "Jet":
        return self

    def __sub__(self, other: object) -> "Jet":
        if isinstance(other, Jet):
            return Jet(self.c - other.c)
        out = self.c.copy()
        out[0] -= other
        return Jet(out)

    def __rsub__(self, other: object) -> "Jet":
        out = -self.c
        out[0] += other
        return Jet(out)

    def __mul__(self, other: object) -> "Jet":
        if isinstance(other, Jet):
            return Jet(np.convolve(self.c, other.c)[: len(self.c)])
        return Jet(self.c * other)

    __rmul__ = __mul__

    def __truediv__(self, other: object) -> "Jet":
        if not isinstance(other, Jet):
            return Jet(self.c / other)
        a, b = self.c, other.c
        n = len(a)
        out = np.empty(n)
        inverse_b0 = 1.0 / b[0]
        for k in range(n):
            out[k] = (a[k] - np.dot(b[1 : k + 1], out[k - 1 :: -1][:k])) * inverse_b0 if k else a[0] * inverse_b0
        return Jet(out)

    def __rtruediv__(self, other: object) -> "Jet":
        return Jet.constant(other, len(self.c)) / self

    def __pow__(self, exponent: int) -> "Jet":
        if exponent != int(exponent) or exponent < 0:
            raise ValueError("Jet powers must be non-negative integers")
        out = Jet.constant(1.0, len(self.c))
        for _ in range(int(exponent)):
            out = out * self
        return out

    # Calculus helpers -----------------------------------------------------
    def _time_derivative(self) -> "Jet":
        """Returns the jet of dx/dt, one coefficient shorter."""
        return Jet(self.c[1:] * np.arange(1, len(self.c)))

    def _truncated(self, n: int) -> "Jet":
        return Jet(self.c[:n])

    @staticmethod
    def _integrate(value0: float, rate: "Jet") -> "Jet":
        """Returns the jet whose value is ``value0`` and whose time derivative is ``rate``."""
        return Jet(np.concatenate(([value0], rate.c / np.arange(1, len(rate.c) + 1))))

    # Elementary functions (numpy ufunc protocol for object arrays) --------
    def sqrt(self) -> "Jet":
        a = self.c
        n = len(a)
        out = np.empty(n)
        out[0] = np.sqrt(a[0])
        inverse = 0.5 / out[0]
        for k in range(1, n):
            out[k] = (a[k] - np.dot(out[1:k], out[k - 1 : 0 : -1])) * inverse
        return Jet(out)

    def sin(self) -> "Jet":
        return self._sin_cos()[0]

    def cos(self) -> "Jet":
        return self._sin_cos()[1]

    def _sin_cos(self) -> tuple["Jet", "Jet"]:
        a = self.c
        n = len(a)
        s = np.empty(n)
        c = np.empty(n)
        s[0], c[0] = np.sin(a[0]), np.cos(a[0])
        weighted = a * np.arange(n)  # j a_j
        for k in range(1, n):
            s[k] = np.dot(weighted[1 : k + 1], c[k - 1 :: -1][:k]) / k
            c[k] = -np.dot(weighted[1 : k + 1], s[k - 1 :: -1][:k]) / k
        return Jet(s), Jet(c)

    def arctan2(self, x: object) -> "Jet":
        """``atan2(self, x)``: the angle whose sine is along ``self``."""
        y = self
        x = x if isinstance(x, Jet) else Jet.constant(x, len(y.c))
        n = len(y.c)
        value0 = np.arctan2(y.c[0], x.c[0])
        if n == 1:
            return Jet([value0])
        xs, ys = x._truncated(n - 1), y._truncated(n - 1)
        rate = (xs * y._time_derivative() - ys * x._time_derivative()) / (xs * xs + ys * ys)
        return Jet._integrate(value0, rate)

    def arcsin(self) -> "Jet":
        n = len(self.c)
        value0 = np.arcsin(self.c[0])
        if n == 1:
            return Jet([value0])
        xs = self._truncated(n - 1)
        rate = self._time_derivative() / (1.0 - xs * xs).sqrt()
        return Jet._integrate(value0, rate)

    def exp(self) -> "Jet":
        a = self.c
        n = len(a)
        out = np.empty(n)
        out[0] = np.exp(a[0])
        weighted = a * np.arange(n)
        for k in range(1, n):
            out[k] = np.dot(weighted[1 : k + 1], out[k - 1 :: -1][:k]) / k
        return Jet(out)


def jet_array(values: np.ndarray, coefficients: np.ndarray | None = None) -> np.ndarray:
    """Returns an object array of jets.

    Args:
        values: shape (m,) values at t₀ (used when ``coefficients`` is None), or
        coefficients: shape (m, n) Taylor coefficients.
    """
    if coefficients is None:
        coefficients = np.asarray(values, dtype=float)[:, None]
    return np.array([Jet(row) for row in coefficients], dtype=object)


def coefficients_of(jets: np.ndarray, order_count: int) -> np.ndarray:
    """Returns the (m, order_count) coefficient matrix of an array of jets or floats."""
    return np.array([_as_coefficients(j, order_count)[:order_count] for j in jets])


def taylor_coefficients_of_flow(
    vector_field: Callable[[np.ndarray], np.ndarray], x0: np.ndarray, order: int
) -> np.ndarray:
    """Returns the Taylor coefficients of the solution of ``ẋ = f(x)``, ``x(0) = x0``.

    Args:
        vector_field: scalar-generic ``f``, called with object arrays of jets.
        x0: initial state, shape (m,).
        order: highest coefficient wanted (``x⁽ᵒʳᵈᵉʳ⁾/order!``).

    Returns:
        Array of shape (m, order + 1); row i holds ``x_i``'s coefficients.
    """
    x0 = np.asarray(x0, dtype=float)
    coefficients = np.zeros((len(x0), order + 1))
    coefficients[:, 0] = x0
    for k in range(order):
        jets = jet_array(None, coefficients[:, : k + 1])
        rate = coefficients_of(vector_field(jets), k + 1)
        coefficients[:, k + 1] = rate[:, k] / (k + 1)
    return coefficients
