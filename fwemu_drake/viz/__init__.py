"""Figures of runs (:mod:`~fwemu_drake.viz.plotting`) and Diagram renderings (:mod:`~fwemu_drake.viz.graphviz`)."""
