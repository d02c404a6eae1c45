"""Running scenarios: the Diagram builders, the backends (python, fast), results, metrics and output files.

The entry points are :func:`fwemu_drake.run.simulate.simulate` and :func:`fwemu_drake.run.simulate.run_scenario`.
"""
