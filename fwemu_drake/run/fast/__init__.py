"""Fast mode: the blocks' equations compiled into ``SymbolicVectorSystem`` s on a polynomial reference.

:mod:`~fwemu_drake.run.fast.compiled` (the compiled systems),
:mod:`~fwemu_drake.run.fast.reference` (the aircraft flown alone, its camera as polynomials),
:mod:`~fwemu_drake.run.fast.diagram` (the Diagram, restarts, the piecewise feed),
:mod:`~fwemu_drake.run.fast.mode` (the backend). See ``docs/performance.md``.
"""

from .diagram import FastEmulation, advance_fast, build_fast_diagram, fast_simulator, restart_fast_run
from .mode import FastBackend
from .reference import ReferencePolynomials, build_reference_polynomials

__all__ = ["FastBackend", "FastEmulation", "ReferencePolynomials", "advance_fast", "build_fast_diagram",
           "build_reference_polynomials", "fast_simulator", "restart_fast_run"]
