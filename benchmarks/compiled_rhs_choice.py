"""Choosing the compiled backend's tool: the loop's fused right-hand side, generated from fast mode's own
Expressions, evaluated by Drake, by numba and by C, side by side.

The fused right-hand side is the extended multicopter's ``[ẋ_M, χ̇]`` (17) at its state (17) and the law's
reference (21), with the law's output substituted into the multicopter's input: the two Expression systems of
fast mode (``run.fast.compiled.controller_law_equations`` and ``extended_multicopter_equations``) joined,
nothing retyped. It is converted with ``pydrake.symbolic.to_sympy`` (its variables keyed by id), integer-valued
floats made exact integers, reduced by sympy's common-subexpression elimination, and printed with 17
significant digits. The script reports, for the loop at 200 states and references along its flight:

- the operation counts before and after the elimination, and the conversion's and generation's cost;
- each evaluator's cost per evaluation (the best of five passes over the 200 points, states varying so no
  compiler hoists the work) and its largest difference from Drake's (``Expression.Evaluate``);
- each compiler's first build and, where it keeps one, its cached build in a fresh interpreter.

Needs ``sympy`` and ``numba``; the C evaluator needs a C compiler (``cc``), and is left out without one.
Timing on a shared machine: compare the ratios of one run.

Run: ``python benchmarks/compiled_rhs_choice.py [--points 200] [--cache DIR]``.
"""

import argparse
import ctypes
import hashlib
import importlib.util
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import sympy
from sympy.printing.pycode import PythonCodePrinter
from pydrake.symbolic import Evaluate, to_sympy
from pydrake.trajectories import CompositeTrajectory

from fwemu_drake.layouts import EXTENDED_STATE_SIZE, FAST_MULTICOPTER_OUTPUT_SIZE
from fwemu_drake.run.fast.compiled import controller_law_equations, extended_multicopter_equations
from fwemu_drake.run.fast.reference import build_reference_polynomials, law_reference
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario, resolve

ROOT = Path(__file__).resolve().parents[1]


def fused_equations(resolved):
    """``(state Variables, reference Variables, fused Expressions (17))`` of the extended multicopter driven by
    the law, the law's inputs replaced by the multicopter's outputs."""
    law, plant = controller_law_equations(resolved), extended_multicopter_equations(resolved)
    side, reference = law.inputs[:FAST_MULTICOPTER_OUTPUT_SIZE], law.inputs[FAST_MULTICOPTER_OUTPUT_SIZE:]
    law_output = {law_input: plant.output[i] for i, law_input in enumerate(side)}
    substituted = [e.Substitute(law_output) for e in law.output]
    fused = [e.Substitute({v: substituted[i] for i, v in enumerate(plant.inputs)}) for e in plant.dynamics]
    return plant.state, reference, np.array(fused)


def _exact_integers(expression):
    return expression.xreplace({f: sympy.Integer(int(f)) for f in expression.atoms(sympy.Float) if f == int(f)})


def generate(state, reference, fused):
    """The CSE'd assignments ``(replacements, outputs)`` and the sympy symbols of the inputs, in order."""
    memo: dict = {}
    start = time.perf_counter()
    converted = [_exact_integers(to_sympy(e, memo=memo)) for e in fused]
    converted_s = time.perf_counter() - start
    symbols = [sympy.Symbol(f"in_{i}") for i in range(len(state) + len(reference))]
    renamed = {memo[v.get_id()]: symbols[i] for i, v in enumerate([*state, *reference]) if v.get_id() in memo}
    converted = [e.xreplace(renamed) for e in converted]
    before = sum(sympy.count_ops(e) for e in converted)
    start = time.perf_counter()
    replacements, outputs = sympy.cse(converted, optimizations="basic")
    cse_s = time.perf_counter() - start
    after = sum(sympy.count_ops(e) for _, e in replacements) + sum(sympy.count_ops(e) for e in outputs)
    return symbols, replacements, outputs, {"ops_before": before, "ops_after": after, "to_sympy_s": converted_s,
                                            "cse_s": cse_s}


class _RoundTripPrinter(PythonCodePrinter):
    """sympy's Python printer with floats in 17 significant digits (its own writes 15, which does not
    round-trip)."""

    def _print_Float(self, expr):
        return repr(float(expr))


def python_source(symbols, replacements, outputs) -> str:
    """numba-compilable functions ``rhs(x, r, out)`` and ``rhs_many(X, R, OUT)`` (one row a point)."""
    printer = _RoundTripPrinter({"standard": "python3"})
    lines = ["import math", "import numba", "", "@numba.njit(cache=True, fastmath=False, error_model=\"numpy\")", "def rhs(x, r, out):"]
    for i, s in enumerate(symbols):
        lines.append(f"    {s} = {'x' if i < EXTENDED_STATE_SIZE else 'r'}[{i if i < EXTENDED_STATE_SIZE else i - EXTENDED_STATE_SIZE}]")
    for name, e in replacements:
        lines.append(f"    {name} = {printer.doprint(e)}")
    for i, e in enumerate(outputs):
        lines.append(f"    out[{i}] = {printer.doprint(e)}")
    lines += ["", "", "@numba.njit(cache=True, error_model=\"numpy\")", "def rhs_many(X, R, OUT):",
              "    for k in range(X.shape[0]):", "        rhs(X[k], R[k], OUT[k])"]
    return "\n".join(lines) + "\n"


def c_source(symbols, replacements, outputs) -> str:
    """The same as a C function ``void rhs(const double *x, const double *r, double *out)``."""
    lines = ["#include <math.h>", "void rhs(const double *x, const double *r, double *out) {"]
    for i, s in enumerate(symbols):
        source = f"x[{i}]" if i < EXTENDED_STATE_SIZE else f"r[{i - EXTENDED_STATE_SIZE}]"
        lines.append(f"  const double {s} = {source};")
    for name, e in replacements:
        lines.append(f"  const double {name} = {sympy.ccode(e, standard='c99')};")
    for i, e in enumerate(outputs):
        lines.append(f"  out[{i}] = {sympy.ccode(e, standard='c99')};")
    lines += ["}", "void rhs_many(long n, const double *X, const double *R, double *OUT) {",
              f"  for (long k = 0; k < n; ++k) rhs(X + k * {EXTENDED_STATE_SIZE}, R + k * {len(symbols) - EXTENDED_STATE_SIZE}, "
              f"OUT + k * {len(outputs)});", "}"]
    return "\n".join(lines) + "\n"


def points(resolved, count: int):
    """``count`` states and law references along the loop's python-mode flight, each state perturbed."""
    run = simulate(load_scenario(ROOT / "scenarios" / "loop.yaml", overrides=["simulation_mode: python"]))
    polynomials = build_reference_polynomials(resolved)
    law = CompositeTrajectory(law_reference(polynomials.values, resolved.feedback).bezier_curves())
    index = np.linspace(0, len(run.log.t) - 1, count).astype(int)
    rng = np.random.default_rng(1)
    states = (np.vstack([run.log["multicopter_state"], run.log["compensator_state"]])[:, index].T
              * (1.0 + 1e-6 * rng.standard_normal((count, EXTENDED_STATE_SIZE))))
    references = np.array([law.value(t).reshape(-1) for t in run.log.t[index]])
    return states, references


def timed(evaluate, states, references, passes: int = 5) -> float:
    """The best per-evaluation time (s) over ``passes`` passes over the points."""
    best = np.inf
    for _ in range(passes):
        start = time.perf_counter()
        for x, r in zip(states, references):
            evaluate(x, r)
        best = min(best, (time.perf_counter() - start) / len(states))
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--points", type=int, default=200)
    parser.add_argument("--cache", type=Path, default=None, help="where the generated code is kept (a temporary "
                        "folder by default)")
    args = parser.parse_args()
    resolved = resolve(load_scenario(ROOT / "scenarios" / "loop.yaml", overrides=["simulation_mode: fast"]))
    state, reference, fused = fused_equations(resolved)
    symbols, replacements, outputs, counts = generate(state, reference, fused)
    print(counts)
    states, references = points(resolved, args.points)
    variables = [*state, *reference]

    def drake(x, r):
        env = dict(zip(variables, np.concatenate([x, r])))
        return Evaluate(fused, env)

    expected = [np.asarray(drake(x, r), dtype=float).reshape(-1) for x, r in zip(states, references)]
    results = {"drake Evaluate": timed(drake, states[:20], references[:20], 2)}
    cache = args.cache or Path(tempfile.mkdtemp())
    cache.mkdir(parents=True, exist_ok=True)
    source = python_source(symbols, replacements, outputs)
    key = hashlib.sha256(source.encode()).hexdigest()[:16]
    module_path = cache / f"rhs_{key}.py"
    module_path.write_text(source)
    start = time.perf_counter()
    spec = importlib.util.spec_from_file_location(f"rhs_{key}", module_path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # numba's cache finds a function's module by name
    spec.loader.exec_module(module)
    out = np.zeros(len(outputs))
    module.rhs(states[0], references[0], out)
    numba_build = time.perf_counter() - start
    cached = subprocess.run([sys.executable, "-c", f"import time, numpy as np, importlib.util; t = time.perf_counter(); "
                             f"import sys; s = importlib.util.spec_from_file_location('rhs_{key}', {str(module_path)!r}); "
                             f"m = importlib.util.module_from_spec(s); sys.modules[s.name] = m; s.loader.exec_module(m); "
                             f"m.rhs(np.zeros(17), np.ones(21), np.zeros(17)); print(time.perf_counter() - t)"],
                            capture_output=True, text=True, check=True)
    print(f"numba: first build {numba_build:.2f} s, cached build (fresh interpreter) {float(cached.stdout):.2f} s")

    def numba_rhs(x, r):
        module.rhs(x, r, out)
        return out

    results["numba njit (call from Python)"] = timed(numba_rhs, states, references)
    many_out = np.zeros((len(states), len(outputs)))
    results["numba njit (compiled loop)"] = timed(lambda X, R: module.rhs_many(X, R, many_out), [states],
                                                   [references]) / len(states)
    expected_rows = np.array(expected)

    def largest(rows):
        return float(np.max(np.abs(rows - expected_rows) / (1.0 + np.abs(expected_rows))))

    differences = {"numba njit (compiled loop)": largest(many_out), "numba njit (call from Python)": max(np.max(np.abs(numba_rhs(x, r) - e) / (1.0 + np.abs(e)))
                                     for x, r, e in zip(states, references, expected))}
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler:
        c_path = cache / f"rhs_{key}.c"
        c_path.write_text(c_source(symbols, replacements, outputs))
        start = time.perf_counter()
        subprocess.run([compiler, "-O2", "-shared", "-fPIC", "-o", str(cache / f"rhs_{key}.so"), str(c_path), "-lm"],
                       check=True)
        c_build = time.perf_counter() - start
        library = ctypes.CDLL(str(cache / f"rhs_{key}.so"))
        pointer = ctypes.POINTER(ctypes.c_double)
        library.rhs.argtypes = [pointer, pointer, pointer]
        c_out = np.zeros(len(outputs))

        def c_rhs(x, r):
            library.rhs(x.ctypes.data_as(pointer), r.ctypes.data_as(pointer), c_out.ctypes.data_as(pointer))
            return c_out

        contiguous = [(np.ascontiguousarray(x), np.ascontiguousarray(r)) for x, r in zip(states, references)]
        results["C -O2 (ctypes call)"] = timed(c_rhs, *zip(*contiguous))
        library.rhs_many.argtypes = [ctypes.c_long, pointer, pointer, pointer]
        X, R, OUT = (np.ascontiguousarray(a) for a in (states, references, np.zeros((len(states), len(outputs)))))
        results["C -O2 (compiled loop)"] = timed(
            lambda X_, R_: library.rhs_many(len(X_), X_.ctypes.data_as(pointer), R_.ctypes.data_as(pointer),
                                            OUT.ctypes.data_as(pointer)), [X], [R]) / len(states)
        differences["C -O2 (compiled loop)"] = largest(OUT)
        worst = np.unravel_index(np.argmax(np.abs(OUT - expected_rows) / (1.0 + np.abs(expected_rows))), OUT.shape)
        print(f"C's largest difference: output {worst[1]} at point {worst[0]}: {OUT[worst]!r} against "
              f"{expected_rows[worst]!r}")
        differences["C -O2 (ctypes call)"] = max(np.max(np.abs(c_rhs(x, r) - e) / (1.0 + np.abs(e)))
                                                 for (x, r), e in zip(contiguous, expected))
        print(f"C: build {c_build:.2f} s")
    for name, cost in results.items():
        print(f"{name:24s} {cost * 1e6:10.3f} us/evaluation   largest relative difference from Drake: "
              f"{differences.get(name, 0.0):.1e}")


if __name__ == "__main__":
    main()
