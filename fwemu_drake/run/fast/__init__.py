"""Fast mode: the blocks' equations compiled into ``SymbolicVectorSystem`` s on a polynomial reference.

:mod:`~fwemu_drake.run.fast.compiled` (the compiled systems),
:mod:`~fwemu_drake.run.fast.reference` (the aircraft flown alone, its camera as polynomials),
:mod:`~fwemu_drake.run.fast.diagram` (the Diagram, restarts, the piecewise feed),
:mod:`~fwemu_drake.run.fast.mode` (the backend). See ``docs/performance.md``.
"""

import importlib

_EXPORTS = {"FastBackend": "mode", "FastEmulation": "diagram", "ReferencePolynomials": "reference",
            "advance_fast": "diagram", "build_fast_diagram": "diagram", "build_reference_polynomials": "reference",
            "fast_simulator": "diagram", "restart_fast_run": "diagram"}
"""The package's names and their modules, imported on first use (PEP 562): the stages
(:mod:`fwemu_drake.run.stages`) import the compiled systems without the Diagram that imports them."""

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
