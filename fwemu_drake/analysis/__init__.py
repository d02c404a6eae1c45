"""Structural analysis computed by Drake: relative degree, decoupling, Brunovsky form, controllability.

:mod:`~fwemu_drake.analysis.relative_degree` (symbolic Lie derivatives, the rotational input map),
:mod:`~fwemu_drake.analysis.linearisation` (``Linearize`` of the closed loop and of the extended plant),
:mod:`~fwemu_drake.analysis.report` (all of it for ``fwemu analyse``). See ``docs/analysis.md``.
"""
