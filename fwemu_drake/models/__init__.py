"""The equations: parameters, aerodynamics, both vehicles, the camera reference and the control law.

Pure, scalar-generic functions with no Drake system in them; the systems of
:mod:`fwemu_drake.systems`, fast mode's compiled forms and the analysis all
evaluate these.
"""
