"""Compiled code generated from Expressions (``numerics.codegen``): its values against Drake's and numpy's, its
round-trip constants, its inputs keyed by Variable and not by name, its batches and its cache on disk."""

import math
import subprocess
import sys

import numpy as np
import pytest
from pydrake.symbolic import Evaluate, Expression, Variable, sin, sqrt

from conftest import SCENARIOS
from fwemu_drake.layouts import FAST_MULTICOPTER_OUTPUT_SIZE, QUATERNION
from fwemu_drake.numerics.codegen import cache_key, compile_expressions
from fwemu_drake.numerics.rotation import rotation_matrix_from_quaternion
from fwemu_drake.run.fast.compiled import controller_law_equations
from fwemu_drake.scenario import load_scenario, resolve


def _small():
    """Two input groups, each with a Variable named ``a``; outputs over both, and a constant that 15 digits
    would not carry (0.99999999999999989 prints as 1.0 with 15)."""
    a, b, c = Variable("a"), Variable("b"), Variable("c")
    a2, d = Variable("a"), Variable("d")
    outputs = np.array([a * d + sin(b), c / d, a - a2, 0.99999999999999989 * b, sqrt(a * a + 2.0 * c) + 3.0])
    return np.array([a, b, c]), np.array([a2, d]), outputs


def test_the_compiled_function_computes_the_expressions(tmp_path):
    """At three points: each output as numpy computes it, to 1 ulp-scale (1e-15 relative); the 17-digit constant
    exactly; the two Variables named ``a`` as two inputs; a division by zero gives inf, as in C."""
    x, y, outputs = _small()
    compiled = compile_expressions("small", [x, y], outputs, tmp_path)
    rng = np.random.default_rng(3)
    for _ in range(3):
        a, b, c = rng.uniform(0.5, 2.0, 3)
        a2, d = rng.uniform(0.5, 2.0, 2)
        got = compiled(np.array([a, b, c]), np.array([a2, d]))
        expected = [a * d + math.sin(b), c / d, a - a2, 0.99999999999999989 * b, math.sqrt(a * a + 2.0 * c) + 3.0]
        np.testing.assert_allclose(got, expected, rtol=1e-15)
        assert got[3] == 0.99999999999999989 * b and got[2] == a - a2
    assert math.isinf(compiled(np.array([1.0, 0.0, 1.0]), np.array([0.0, 0.0]))[1])


def test_the_batched_form_is_the_function_row_by_row(tmp_path):
    x, y, outputs = _small()
    compiled = compile_expressions("small_many", [x, y], outputs, tmp_path)
    rng = np.random.default_rng(4)
    X, Y = rng.uniform(0.5, 2.0, (7, 3)), rng.uniform(0.5, 2.0, (7, 2))
    out = np.zeros((7, 5))
    compiled.many(X, Y, out)
    for k in range(7):
        assert np.array_equal(out[k], compiled(X[k], Y[k]))


def test_the_controller_law_compiled_agrees_with_drakes_evaluation(tmp_path):
    """The loop's law (fast mode's own Expressions, 44 inputs, 14 outputs) at its start and two perturbed states:
    within 1e-12 of Drake's ``Evaluate`` relative to ``1 + |value|`` (the elimination reorders sums)."""
    resolved = resolve(load_scenario(SCENARIOS / "loop.yaml", overrides=["simulation_mode: fast"]))
    law = controller_law_equations(resolved)
    compiled = compile_expressions("loop_law", [law.inputs], law.output, tmp_path)
    rng = np.random.default_rng(5)
    start = np.concatenate([resolved.start.multicopter, resolved.start.compensator])
    for scale in (0.0, 1e-3, 1e-2):
        extended = start * (1.0 + scale * rng.standard_normal(start.size))
        R = rotation_matrix_from_quaternion(extended[QUATERNION] / np.linalg.norm(extended[QUATERNION]))
        reference = rng.uniform(-1.0, 1.0, law.inputs.size - FAST_MULTICOPTER_OUTPUT_SIZE)
        values = np.concatenate([extended, R.reshape(-1), reference])
        expected = np.asarray(Evaluate(law.output, dict(zip(law.inputs, values))), dtype=float).reshape(-1)
        got = compiled(values)
        assert np.max(np.abs(got - expected) / (1.0 + np.abs(expected))) < 1e-12


def test_the_code_is_generated_once_and_then_loaded_from_the_cache(tmp_path):
    """The same expressions over new Variables of the same layout have the same key; the second call, and a
    fresh interpreter's, load the cached module instead of generating it; one more output gives another key."""
    x, y, outputs = _small()
    first = compile_expressions("cached", [x, y], outputs, tmp_path)
    x2, y2, outputs2 = _small()
    assert cache_key([x2, y2], outputs2) == first.key
    again = compile_expressions("cached", [x2, y2], outputs2, tmp_path)
    assert first.generated and not again.generated and again.path == first.path
    code = ("import sys; sys.path.insert(0, sys.argv[2]); from test_codegen import _small; "
            "from fwemu_drake.numerics.codegen import compile_expressions; "
            "x, y, o = _small(); c = compile_expressions('cached', [x, y], o, sys.argv[1]); print(c.generated)")
    fresh = subprocess.run([sys.executable, "-c", code, str(tmp_path), str(SCENARIOS.parent / "tests")],
                           capture_output=True, text=True, check=True)
    assert fresh.stdout.strip() == "False"
    assert cache_key([x, y], np.array([*outputs, Expression(1.0)])) != first.key


def test_bad_calls_are_refused_by_name(tmp_path):
    x, y, outputs = _small()
    with pytest.raises(ValueError, match="in no input group"):
        compile_expressions("short", [x], outputs, tmp_path)
    with pytest.raises(ValueError, match="Python identifier"):
        compile_expressions("not a name", [x, y], outputs, tmp_path)
