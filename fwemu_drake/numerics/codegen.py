"""Compiled float code generated from Drake Expressions, kept on disk.

This module owns :func:`compile_expressions`: a vector of ``pydrake.symbolic.Expression`` s over groups of input
Variables becomes a numba-compiled function ``f(in_0, …, in_k, out)`` on float arrays, and its batched form
``f_many(IN_0, …, IN_k, OUT)`` (one row a point). The expressions are the model's own (the compiled systems'
:class:`~fwemu_drake.run.fast.compiled.CompiledEquations`), never retyped:

- converted by ``pydrake.symbolic.to_sympy``, its Variables keyed by id (two Variables of one name stay two
  inputs), integer-valued floats made exact integers;
- reduced by sympy's common-subexpression elimination;
- printed as Python with round-trip floats (17 significant digits: sympy's own printer writes 15), and compiled
  by numba (``error_model="numpy"``: a division by zero gives inf or nan, as in C, instead of raising).

The generated module and numba's compiled form of it are kept in a cache folder (:func:`default_cache_folder`),
named by a hash of the expressions over their inputs' positions and of the sympy and numba versions
(:func:`cache_key`), so the same model is converted and compiled once per machine. ``docs/performance.md`` says why numba (measured against C and Drake).
"""

import dataclasses
import hashlib
import importlib.util
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numba
import numpy as np
import sympy
from pydrake.symbolic import Expression, Variable, to_sympy
from sympy.printing.pycode import PythonCodePrinter

CODEGEN_VERSION = 1
"""Part of every cache key: raised when the generated code's form changes."""


class _RoundTripPrinter(PythonCodePrinter):
    """sympy's Python printer with floats that round-trip (``repr``: 17 significant digits where needed)."""

    def _print_Float(self, expr):
        return repr(float(expr))


@dataclasses.dataclass(frozen=True)
class CompiledFunction:
    """A compiled vector function of float arrays (see the module)."""

    function: Callable
    """``function(in_0, …, in_k, out)``: writes the outputs into ``out`` (float arrays, the inputs' sizes and
    the output's)."""
    many: Callable
    """``many(IN_0, …, IN_k, OUT)``: the same for each row of 2-D arrays."""
    input_sizes: tuple[int, ...]
    """Each input group's size."""
    output_size: int
    """The number of outputs."""
    key: str
    """The cache key (:func:`cache_key`)."""
    path: Path
    """The generated module."""
    generated: bool
    """Whether this call generated it (False: it was in the cache)."""
    build_time_s: float
    """This call's cost: conversion, elimination and compilation, or loading from the cache (s)."""

    def __call__(self, *inputs: np.ndarray) -> np.ndarray:
        """The outputs (a new array) at float inputs, one array per input group."""
        out = np.empty(self.output_size)
        self.function(*(np.ascontiguousarray(x, dtype=float) for x in inputs), out)
        return out


def default_cache_folder() -> Path:
    """Where generated code is kept: ``$FWEMU_CACHE`` if set, else ``$XDG_CACHE_HOME/fwemu_drake`` (by default
    ``~/.cache/fwemu_drake``), then ``codegen``."""
    if os.environ.get("FWEMU_CACHE"):
        return Path(os.environ["FWEMU_CACHE"]) / "codegen"
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "fwemu_drake" / "codegen"


def _as_expression(value) -> Expression:
    return value if isinstance(value, Expression) else Expression(value)


def _positional(inputs: Sequence[np.ndarray]) -> tuple[list[Variable], dict]:
    variables = [v for group in inputs for v in np.asarray(group).reshape(-1)]
    return variables, {v: Variable(f"in_{i}") for i, v in enumerate(variables)}


def cache_key(inputs: Sequence[np.ndarray], outputs: np.ndarray) -> str:
    """The hash of ``outputs`` written over the inputs' positions (``in_0, in_1, …`` across the groups, so
    neither Variable names nor ids enter), of the groups' sizes, of :data:`CODEGEN_VERSION` and of the sympy
    and numba versions (the elimination's output and the compiled form depend on them)."""
    _, rename = _positional(inputs)
    digest = hashlib.sha256(f"v{CODEGEN_VERSION}|sympy {sympy.__version__}|numba {numba.__version__}|"
                            f"{[np.asarray(g).size for g in inputs]}|".encode())
    for expression in np.asarray(outputs).reshape(-1):
        digest.update(_as_expression(expression).Substitute(rename).to_string().encode())
        digest.update(b";")
    return digest.hexdigest()[:24]


def _exact_integers(expression: sympy.Expr) -> sympy.Expr:
    return expression.xreplace({f: sympy.Integer(int(f)) for f in expression.atoms(sympy.Float) if f == int(f)})


def reduced_form(inputs: Sequence[np.ndarray], outputs: np.ndarray) -> tuple[list, list, list]:
    """``(symbols, replacements, reduced)``: the inputs' sympy symbols ``in_0, in_1, …`` across the groups, the
    common subexpressions ``[(t_k, expression)]`` in order, and the outputs over both (see the module)."""
    variables, _ = _positional(inputs)
    memo: dict = {}
    converted = [_exact_integers(sympy.sympify(to_sympy(_as_expression(e), memo=memo)))
                 for e in np.asarray(outputs).reshape(-1)]
    symbols = [sympy.Symbol(f"in_{i}") for i in range(len(variables))]
    renamed = {memo[v.get_id()]: symbols[i] for i, v in enumerate(variables) if v.get_id() in memo}
    replacements, reduced = sympy.cse([e.xreplace(renamed) for e in converted], optimizations="basic",
                                      symbols=sympy.numbered_symbols("t_"))
    return symbols, replacements, reduced


def generated_source(name: str, inputs: Sequence[np.ndarray], outputs: np.ndarray) -> str:
    """The Python source of ``name`` (and ``name_many``): see the module."""
    _, replacements, reduced = reduced_form(inputs, outputs)
    printer = _RoundTripPrinter({"standard": "python3"})
    arguments = [f"x{g}" for g in range(len(inputs))]
    lines = ["import math", "", "import numba", "", "",
             '@numba.njit(cache=True, error_model="numpy")', f"def {name}({', '.join(arguments)}, out):"]
    offset = 0
    for g, group in enumerate(inputs):
        for j in range(np.asarray(group).size):
            lines.append(f"    in_{offset + j} = x{g}[{j}]")
        offset += np.asarray(group).size
    lines += [f"    {symbol} = {printer.doprint(e)}" for symbol, e in replacements]
    lines += [f"    out[{i}] = {printer.doprint(e)}" for i, e in enumerate(reduced)]
    rows = ", ".join(f"{a}[k]" for a in arguments)
    lines += ["", "", '@numba.njit(cache=True, error_model="numpy")', f"def {name}_many({', '.join(arguments)}, out):",
              "    for k in range(out.shape[0]):", f"        {name}({rows}, out[k])", ""]
    return "\n".join(lines)


def _load(path: Path, module_name: str):
    spec = importlib.util.spec_from_file_location(module_name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module  # numba's cache finds a function's module by its name
    spec.loader.exec_module(module)
    return module


def compile_expressions(name: str, inputs: Sequence[np.ndarray], outputs: np.ndarray,
                        cache_folder: Path | None = None) -> CompiledFunction:
    """Compiles ``outputs`` (Expressions) over the input groups ``inputs`` (arrays of Variables), from the cache
    where it holds them (see the module).

    Args:
        name: the function's name (a Python identifier).
        inputs: the input Variables, in groups: the compiled function takes one float array per group.
        outputs: the Expressions (any shape; flattened).
        cache_folder: where generated code is kept (default: :func:`default_cache_folder`).

    Raises:
        ValueError: ``name`` is not an identifier, or an output reads a Variable that is in no input group.
    """
    if not name.isidentifier():
        raise ValueError(f"compile_expressions: the name must be a Python identifier, got {name!r}")
    start = time.perf_counter()
    variables, _ = _positional(inputs)
    known = {v.get_id() for v in variables}
    for expression in np.asarray(outputs).reshape(-1):
        missing = [v for v in _as_expression(expression).GetVariables() if v.get_id() not in known]
        if missing:
            raise ValueError(f"compile_expressions: {name}'s outputs read {missing[0]}, which is in no input group")
    key = cache_key(inputs, outputs)
    folder = Path(cache_folder) if cache_folder is not None else default_cache_folder()
    path = folder / f"{name}_{key}.py"
    generated = not path.is_file()
    if generated:
        folder.mkdir(parents=True, exist_ok=True)
        partial = path.with_suffix(f".{os.getpid()}.tmp")
        partial.write_text(generated_source(name, inputs, outputs))
        partial.replace(path)  # whole, or not at all: a concurrent build writes the same text
    module = _load(path, f"fwemu_codegen_{name}_{key}")
    function, many = getattr(module, name), getattr(module, f"{name}_many")
    sizes = tuple(int(np.asarray(g).size) for g in inputs)
    output_size = int(np.asarray(outputs).size)
    function(*(np.zeros(n) for n in sizes), np.zeros(output_size))  # compiles now, or loads numba's cache
    many(*(np.zeros((1, n)) for n in sizes), np.zeros((1, output_size)))
    return CompiledFunction(function, many, sizes, output_size, key, path, generated, time.perf_counter() - start)
