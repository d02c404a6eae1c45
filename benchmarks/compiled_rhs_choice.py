"""Choosing the compiled backend's tool: the loop's fused right-hand side, generated from fast mode's own
Expressions, evaluated by Drake, by numba and by C, side by side.

The fused right-hand side is the extended multicopter's ``[ẋ_M, χ̇]`` (17) at its state (17) and the law's
reference (21), with the law's output substituted into the multicopter's input: the two Expression systems of
fast mode (``run.fast.compiled.controller_law_equations`` and ``extended_multicopter_equations``) joined,
nothing retyped. ``numerics.codegen`` converts it (``to_sympy``, its variables keyed by id, integer-valued
floats made exact integers), reduces it by sympy's common-subexpression elimination and compiles it with numba;
the same reduced form is printed as C here. The script reports, for the loop at 200 states and references along its flight:

- the operation counts before and after the elimination, and the conversion's and generation's cost;
- each evaluator's cost per evaluation (the best of five passes over the 200 points, states varying so no
  compiler hoists the work; Drake's, the slowest, over 2 passes of the first 20) and its largest difference from
  Drake's (``Expression.Evaluate``);
- each compiler's first build and, where it keeps one, its cached build in a fresh interpreter.

Needs ``sympy`` and ``numba``; the C evaluator needs a C compiler (``cc``), and is left out without one.
Timing on a shared machine: compare the ratios of one run.

Run: ``python benchmarks/compiled_rhs_choice.py [--points 200] [--cache DIR]`` (``--cached-build DIR``: only
the cached build, in this interpreter).
"""

import argparse
import ctypes
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import sympy
from pydrake.symbolic import Evaluate, to_sympy
from pydrake.trajectories import CompositeTrajectory

from fwemu_drake.layouts import EXTENDED_STATE_SIZE, FAST_MULTICOPTER_OUTPUT_SIZE
from fwemu_drake.numerics.codegen import compile_expressions, reduced_form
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


def counts(state, reference, fused) -> dict:
    """The operation counts before and after the elimination, and the conversion's and elimination's cost."""
    start = time.perf_counter()
    converted = [sympy.sympify(to_sympy(e)) for e in fused]
    converted_s = time.perf_counter() - start
    start = time.perf_counter()
    symbols, replacements, outputs = reduced_form([state, reference], fused)
    reduced_s = time.perf_counter() - start
    after = sum(sympy.count_ops(e) for _, e in replacements) + sum(sympy.count_ops(e) for e in outputs)
    return {"ops_before": sum(sympy.count_ops(e) for e in converted), "ops_after": after,
            "to_sympy_s": converted_s, "to_sympy_and_cse_s": reduced_s}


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
    parser.add_argument("--cached-build", type=Path, default=None,
                        help="only load the compiled right-hand side from this cache and print the time it took")
    args = parser.parse_args()
    resolved = resolve(load_scenario(ROOT / "scenarios" / "loop.yaml", overrides=["simulation_mode: fast"]))
    state, reference, fused = fused_equations(resolved)
    if args.cached_build is not None:
        compiled = compile_expressions("loop_rhs", [state, reference], fused, args.cached_build)
        print(f"{compiled.build_time_s:.2f} s (generated: {compiled.generated})")
        return
    print(counts(state, reference, fused))
    symbols, replacements, outputs = reduced_form([state, reference], fused)
    states, references = points(resolved, args.points)
    variables = [*state, *reference]

    def drake(x, r):
        env = dict(zip(variables, np.concatenate([x, r])))
        return Evaluate(fused, env)

    expected = [np.asarray(drake(x, r), dtype=float).reshape(-1) for x, r in zip(states, references)]
    results = {"drake Evaluate": timed(drake, states[:20], references[:20], 2)}
    cache = args.cache or Path(tempfile.mkdtemp())
    compiled = compile_expressions("loop_rhs", [state, reference], fused, cache)
    cached = subprocess.run([sys.executable, str(Path(__file__)), "--cached-build", str(cache)],
                            capture_output=True, text=True, check=True)
    print(f"numba: first build {compiled.build_time_s:.2f} s (generated: {compiled.generated}), cached build "
          f"(fresh interpreter) {cached.stdout.strip()}")
    module, key, out = compiled, compiled.key, np.zeros(len(outputs))

    def numba_rhs(x, r):
        module.function(x, r, out)
        return out

    results["numba njit (call from Python)"] = timed(numba_rhs, states, references)
    many_out = np.zeros((len(states), len(outputs)))
    results["numba njit (compiled loop)"] = timed(lambda X, R: module.many(X, R, many_out), [states],
                                                   [references]) / len(states)
    expected_rows = np.array(expected)

    def largest(rows):
        return float(np.max(np.abs(rows - expected_rows) / (1.0 + np.abs(expected_rows))))

    differences = {"numba njit (compiled loop)": largest(many_out), "numba njit (call from Python)": max(np.max(np.abs(numba_rhs(x, r) - e) / (1.0 + np.abs(e)))
                                     for x, r, e in zip(states, references, expected))}
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler:
        c_path = cache / f"rhs_{key}.c"  # the same reduced form, printed as C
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
