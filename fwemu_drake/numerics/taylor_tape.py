"""Taylor-mode code generation from a traced scalar-generic function.

This module owns :class:`TaylorTape`: a scalar-generic function (the same code
that runs on float, AutoDiffXd, Expression and :class:`~fwemu_drake.numerics.jets.Jet`)
is run once on :class:`Tracer` scalars, which record every operation; the
record is then emitted as straight-line Python that computes the Taylor
coefficients of the solution of ``ż = f(z, p)`` (parameters ``p`` held
constant) pass by pass, each pass computing only the next coefficient of
every intermediate from the lower ones (the standard recurrences for
products, quotients, square roots, sine and cosine, ``atan2`` and ``asin``).

The generated code is compiled twice from one source: on Python floats (one
expansion; math's functions, no per-call numpy overhead) and on numpy arrays
(many expansions at once, elementwise). Both are exact to rounding: no
truncation, no finite differences. Identical operations are recorded once, and
operations on constants are folded.
"""

import dataclasses
import math
from collections.abc import Callable, Sequence

import numpy as np


class Tracer:
    """A scalar that records the operations applied to it on its :class:`TaylorTape`."""

    __slots__ = ("tape", "index")
    __array_priority__ = 1000

    def __init__(self, tape: "TaylorTape", index: int):
        self.tape, self.index = tape, index

    def __repr__(self) -> str:
        return f"Tracer(#{self.index}: {self.tape.ops[self.index][0]})"

    def __add__(self, other):
        return self.tape.record("add", self, other)

    def __radd__(self, other):
        return self.tape.record("add", other, self)

    def __sub__(self, other):
        return self.tape.record("sub", self, other)

    def __rsub__(self, other):
        return self.tape.record("sub", other, self)

    def __mul__(self, other):
        return self.tape.record("mul", self, other)

    def __rmul__(self, other):
        return self.tape.record("mul", other, self)

    def __truediv__(self, other):
        return self.tape.record("div", self, other)

    def __rtruediv__(self, other):
        return self.tape.record("div", other, self)

    def __neg__(self):
        return self.tape.record("neg", self)

    def __pos__(self):
        return self

    def __pow__(self, exponent: int):
        if exponent != int(exponent) or exponent < 1:
            raise ValueError("Tracer powers must be positive integers")
        out = self
        for _ in range(int(exponent) - 1):
            out = out * self
        return out

    # numpy's ufuncs on object arrays dispatch to these.
    def sqrt(self) -> "Tracer":
        """Records ``√x``."""
        return self.tape.record("sqrt", self)

    def sin(self) -> "Tracer":
        """Records ``sin x``."""
        return self.tape.record("sin", self)

    def cos(self) -> "Tracer":
        """Records ``cos x``."""
        return self.tape.record("cos", self)

    def arctan2(self, x) -> "Tracer":
        """Records ``atan2(self, x)``."""
        return self.tape.record("atan2", self, x)

    def arcsin(self) -> "Tracer":
        """Records ``asin x``."""
        return self.tape.record("asin", self)


_FOLD = {"add": lambda a, b: a + b, "sub": lambda a, b: a - b, "mul": lambda a, b: a * b,
         "div": lambda a, b: a / b, "neg": lambda a: -a, "sqrt": math.sqrt, "sin": math.sin,
         "cos": math.cos, "atan2": math.atan2, "asin": math.asin}


class TaylorTape:
    """A record of scalar operations; :meth:`flow_expander` turns it into Taylor-mode code.

    Node kinds: ``state`` (a time-varying input), ``param`` (an input held
    constant in time), ``const``, and the operations of :class:`Tracer`.
    ``atan2`` and ``asin`` record the auxiliary nodes their recurrences need
    (``x² + y²`` and ``√(1 − a²)``).
    """

    def __init__(self):
        self.ops: list[tuple] = []
        self.time_constant: list[bool] = []
        self._keys: dict[tuple, int] = {}

    def _node(self, key: tuple, time_constant: bool) -> Tracer:
        index = self._keys.get(key)
        if index is None:
            index = len(self.ops)
            self.ops.append(key)
            self.time_constant.append(time_constant)
            self._keys[key] = index
        return Tracer(self, index)

    def states(self, count: int) -> list[Tracer]:
        """``count`` new time-varying inputs (the flow's state)."""
        return [self._node(("state", len(self.ops)), False) for _ in range(count)]

    def params(self, count: int) -> list[Tracer]:
        """``count`` new inputs held constant in time (the flow's parameters)."""
        return [self._node(("param", len(self.ops)), True) for _ in range(count)]

    def constant(self, value: float) -> Tracer:
        """The node of a numeric constant."""
        return self._node(("const", float(value)), True)

    def _value(self, operand) -> float | None:
        op = self.ops[operand.index]
        return op[1] if op[0] == "const" else None

    def record(self, kind: str, *operands) -> Tracer:
        """Records ``kind`` applied to ``operands`` (Tracers or numbers), folding constants."""
        nodes = [operand if isinstance(operand, Tracer) else self.constant(operand) for operand in operands]
        values = [self._value(node) for node in nodes]
        if all(value is not None for value in values):
            return self.constant(_FOLD[kind](*values))
        if kind in ("add", "sub") and values[1] == 0.0:
            return nodes[0]
        if kind == "add" and values[0] == 0.0:
            return nodes[1]
        if kind == "sub" and values[0] == 0.0:
            return self.record("neg", nodes[1])
        if kind == "mul":
            if 0.0 in values:
                return self.constant(0.0)
            if values[0] == 1.0:
                return nodes[1]
            if values[1] == 1.0:
                return nodes[0]
        if kind == "div" and values[1] == 1.0:
            return nodes[0]
        if kind in ("add", "mul"):
            nodes.sort(key=lambda node: node.index)  # commutative: one node for a·b and b·a
        time_constant = all(self.time_constant[node.index] for node in nodes)
        extra = ()
        if kind == "atan2":  # x² + y², the denominator of θ' = (x y' − y x') / (x² + y²)
            y, x = nodes
            extra = ((x * x + y * y).index,)
        elif kind == "asin":  # √(1 − a²), the denominator of θ' = a' / √(1 − a²)
            (a,) = nodes
            extra = ((1.0 - a * a).sqrt().index,)
        elif kind in ("sin", "cos"):  # each one's recurrence needs the other
            sine = self._node(("sin", nodes[0].index), time_constant)
            cosine = self._node(("cos", nodes[0].index), time_constant)
            return sine if kind == "sin" else cosine
        return self._node((kind, *(node.index for node in nodes), *extra), time_constant)

    def flow_expander(self, states: Sequence[Tracer], params: Sequence[Tracer], rates: Sequence[Tracer],
                      extras: Sequence[Tracer], order: int) -> "FlowExpander":
        """Generates the code that expands ``ż = f(z, p)`` to Taylor order ``order``.

        Args:
            states: the ``z`` inputs (from :meth:`states`), in order.
            params: the ``p`` inputs (from :meth:`params`), in order.
            rates: ``f(z, p)``, one node (or number) per state.
            extras: more results wanted (e.g. intermediate loads), one node (or number) each.
            order: the highest coefficient of ``z`` wanted.
        """
        rates = [rate if isinstance(rate, Tracer) else self.constant(rate) for rate in rates]
        extras = [extra if isinstance(extra, Tracer) else self.constant(extra) for extra in extras]
        source = _FlowSource(self, states, params, rates, extras, order).emit()
        return FlowExpander(source, len(states), len(params), order)


@dataclasses.dataclass(frozen=True)
class FlowExpander:
    """Generated Taylor-mode code for ``ż = f(z, p)``, compiled on floats and on numpy arrays.

    Call :meth:`expand` (Python floats: one point) or :meth:`expand_arrays` (numpy
    arrays of any common shape: many points at once). Both return
    ``(z_coefficients, extra_coefficients)``: per state the coefficients
    ``z_0 … z_order`` (``z⁽ᵏ⁾(0)/k!``), per extra result its coefficients
    ``0 … order − 1``.
    """

    source: str
    state_count: int
    param_count: int
    order: int

    def __post_init__(self):
        code = compile(self.source, "<fwemu taylor tape>", "exec")
        floats = {"_sqrt": math.sqrt, "_sin": math.sin, "_cos": math.cos, "_atan2": math.atan2, "_asin": math.asin}
        arrays = {"_sqrt": np.sqrt, "_sin": np.sin, "_cos": np.cos, "_atan2": np.arctan2, "_asin": np.arcsin}
        for name, functions in (("_floats", floats), ("_arrays", arrays)):
            namespace = dict(functions)
            exec(code, namespace)  # noqa: S102 (our own generated source)
            object.__setattr__(self, name, namespace["expand"])

    def expand(self, z0: Sequence[float], params: Sequence[float]) -> tuple[tuple, tuple]:
        """Taylor coefficients from one point (Python floats)."""
        return self._floats(*z0, *params)

    def expand_arrays(self, z0: Sequence[np.ndarray], params: Sequence[np.ndarray]) -> tuple[tuple, tuple]:
        """Taylor coefficients from many points at once (numpy arrays, broadcast together)."""
        with np.errstate(invalid="ignore", divide="ignore"):  # non-finite inputs give non-finite outputs
            return self._arrays(*z0, *params)


class _FlowSource:
    """Writes the straight-line source of a :class:`FlowExpander`."""

    def __init__(self, tape: TaylorTape, states, params, rates, extras, order: int):
        self.tape, self.order = tape, order
        self.states = [s.index for s in states]
        self.params = [p.index for p in params]
        self.rates = [r.index for r in rates]
        self.extras = [e.index for e in extras]
        self.lines: list[str] = []
        needed = set(self.rates) | set(self.extras)
        stack = list(needed)
        while stack:  # every node the results depend on
            op = tape.ops[stack.pop()]
            for operand in _operands(op, tape):
                if operand not in needed:
                    needed.add(operand)
                    stack.append(operand)
        self.nodes = sorted(needed - set(self.states) - set(self.params))

    def coefficient(self, node: int, k: int) -> str | None:
        """The name (or literal) of coefficient ``k`` of a node; None where it is zero."""
        op = self.tape.ops[node]
        if k > 0 and self.tape.time_constant[node]:
            return None
        if op[0] == "const":
            return repr(op[1]) if op[1] != 0.0 else None
        if op[0] == "param":
            return f"p{node}"
        return f"c{node}_{k}"

    def _sum(self, terms: list[str]) -> str | None:
        return " + ".join(terms) if terms else None

    def _products(self, a: int, b: int, pairs) -> list[str]:
        terms = []
        for i, j in pairs:
            left, right = self.coefficient(a, i), self.coefficient(b, j)
            if left is not None and right is not None:
                terms.append(f"{left} * {right}")
        return terms

    def expression(self, node: int, k: int) -> str | None:
        """The expression of coefficient ``k`` of an operation node (None where it is zero)."""
        op = self.tape.ops[node]
        kind, args = op[0], op[1:]
        c = self.coefficient
        if kind in ("add", "sub"):
            left, right = c(args[0], k), c(args[1], k)
            if right is None:
                return left
            sign = "+" if kind == "add" else "-"
            return f"{left} {sign} {right}" if left is not None else (right if kind == "add" else f"-{right}")
        if kind == "neg":
            value = c(args[0], k)
            return None if value is None else f"-{value}"
        if kind == "mul":
            return self._sum(self._products(args[0], args[1], [(i, k - i) for i in range(k + 1)]))
        if kind == "div":  # c = a/b: c_k = (a_k − Σ_{j≥1} b_j c_{k−j}) / b_0
            a, b = args
            if k == 0:
                self.lines.append(f"    r{node} = 1.0 / {c(b, 0)}")
                numerator = c(a, 0)
            else:
                terms = self._products(b, node, [(j, k - j) for j in range(1, k + 1)])
                head = c(a, k)
                numerator = (f"{head or '0.0'} - ({' + '.join(terms)})" if terms else head)
            return None if numerator is None else f"({numerator}) * r{node}"
        if kind == "sqrt":  # c_k = (a_k − Σ_{0<j<k} c_j c_{k−j}) / (2 c_0)
            (a,) = args
            if k == 0:
                self.lines.append(f"    c{node}_0 = _sqrt({c(a, 0)})")
                self.lines.append(f"    r{node} = 0.5 / c{node}_0")
                return f"c{node}_0"
            terms = self._products(node, node, [(j, k - j) for j in range(1, k)])
            head = c(a, k) or "0.0"
            return f"({head} - ({' + '.join(terms)})) * r{node}" if terms else f"{head} * r{node}"
        if kind in ("sin", "cos"):  # s_k = Σ (j/k) a_j c_{k−j}, c_k = −Σ (j/k) a_j s_{k−j}
            (a,) = args
            if k == 0:
                return f"_{kind}({c(a, 0)})"
            partner = self.tape._keys[("cos" if kind == "sin" else "sin", a)]
            terms = []
            for j in range(1, k + 1):
                left, right = c(a, j), c(partner, k - j)
                if left is not None and right is not None:
                    terms.append(f"{j / k!r} * {left} * {right}")
            if not terms:
                return None
            return f"({' + '.join(terms)})" if kind == "sin" else f"-({' + '.join(terms)})"
        if kind == "atan2":  # θ'_m = (Σ (m−i+1)(x_i y_{m−i+1} − y_i x_{m−i+1}) − Σ_{i≥1} r_i θ'_{m−i}) / r_0
            y, x, radius2 = args
            if k == 0:
                self.lines.append(f"    q{node} = 1.0 / {c(radius2, 0)}")
                return f"_atan2({c(y, 0)}, {c(x, 0)})"
            m = k - 1
            terms = []
            for i in range(m + 1):
                weight = float(m - i + 1)
                for first, second, sign in ((x, y, "+"), (y, x, "-")):
                    left, right = c(first, i), c(second, m - i + 1)
                    if left is not None and right is not None:
                        terms.append(f"{sign} {weight!r} * {left} * {right}")
            for i in range(1, m + 1):
                left = c(radius2, i)
                if left is not None:
                    terms.append(f"- {left} * d{node}_{m - i}")
            self.lines.append(f"    d{node}_{m} = (0.0 {' '.join(terms)}) * q{node}")
            return f"d{node}_{m} * {1.0 / k!r}"
        if kind == "asin":  # θ'_m = ((m+1) a_{m+1} − Σ_{i≥1} s_i θ'_{m−i}) / s_0
            a, root = args
            if k == 0:
                self.lines.append(f"    q{node} = 1.0 / {c(root, 0)}")
                return f"_asin({c(a, 0)})"
            m = k - 1
            head = c(a, m + 1)
            terms = [f"{float(m + 1)!r} * {head}"] if head is not None else []
            for i in range(1, m + 1):
                left = c(root, i)
                if left is not None:
                    terms.append(f"- {left} * d{node}_{m - i}")
            self.lines.append(f"    d{node}_{m} = (0.0 + {' '.join(terms) if terms else '0.0'}) * q{node}")
            return f"d{node}_{m} * {1.0 / k!r}"
        raise ValueError(f"the Taylor tape cannot expand {kind!r}")

    def emit(self) -> str:
        """The source of ``expand``: pass by pass, every node's next coefficient, then the state's."""
        names = [f"c{s}_0" for s in self.states] + [f"p{p}" for p in self.params]
        self.lines.append(f"def expand({', '.join(names)}):")
        for k in range(self.order):
            for node in self.nodes:
                if k > 0 and self.tape.time_constant[node]:
                    continue
                if self.tape.ops[node][0] == "const":
                    continue
                value = self.expression(node, k)
                if not (k == 0 and self.tape.ops[node][0] == "sqrt"):
                    self.lines.append(f"    c{node}_{k} = {value if value is not None else '0.0'}")
            for state, rate in zip(self.states, self.rates):
                value = self.coefficient(rate, k)
                self.lines.append(f"    c{state}_{k + 1} = {value} * {1.0 / (k + 1)!r}" if value is not None
                                  else f"    c{state}_{k + 1} = 0.0")
        state_rows = ", ".join("(" + ", ".join(f"c{s}_{k}" for k in range(self.order + 1)) + ",)"
                               for s in self.states)
        extra_rows = ", ".join("(" + ", ".join(self.coefficient(e, k) or "0.0" for k in range(self.order)) + ",)"
                               for e in self.extras)
        state_part = f"({state_rows},)" if self.states else "()"
        extra_part = f"({extra_rows},)" if self.extras else "()"
        self.lines.append(f"    return {state_part}, {extra_part}")
        return "\n".join(self.lines) + "\n"


def _operands(op: tuple, tape: TaylorTape) -> tuple[int, ...]:
    """The nodes an operation needs (a sine needs its argument's cosine, and a cosine its sine)."""
    if op[0] in ("state", "param", "const"):
        return ()
    if op[0] in ("sin", "cos"):
        return (op[1], tape._keys[("cos" if op[0] == "sin" else "sin", op[1])])
    return tuple(op[1:])


def trace_flow(flow: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]], state_count: int,
               param_count: int, order: int) -> FlowExpander:
    """Traces ``flow(z, p) -> (ż, extras)`` on a new tape and generates its Taylor expander.

    Args:
        flow: scalar-generic; called once with object arrays of :class:`Tracer`.
        state_count, param_count: sizes of ``z`` and ``p``.
        order: the highest coefficient of ``z`` wanted.
    """
    tape = TaylorTape()
    states, params = tape.states(state_count), tape.params(param_count)
    with np.errstate(invalid="ignore"):  # numpy's object ufuncs can leave the FPU 'invalid' flag set
        rates, extras = flow(np.array(states, dtype=object), np.array(params, dtype=object))
    return tape.flow_expander(states, params, list(rates), list(extras), order)


def trace_function(function: Callable[[np.ndarray], Sequence[object]], input_count: int) -> FlowExpander:
    """Traces a plain scalar-generic ``function(inputs) -> outputs`` into generated straight-line code.

    The result's :meth:`FlowExpander.expand` takes ``([], inputs)`` and returns ``((), outputs)``
    with each output as a one-entry tuple (its value): the Taylor machinery at order zero.
    """
    tape = TaylorTape()
    inputs = tape.params(input_count)
    with np.errstate(invalid="ignore"):  # as in trace_flow
        outputs = function(np.array(inputs, dtype=object))
    return tape.flow_expander([], inputs, [], list(outputs), 1)
