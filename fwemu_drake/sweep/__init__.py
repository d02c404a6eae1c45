"""Seeded Monte Carlo sweeps over scenario fields: the specification, the runs and their table, the figures.

:mod:`~fwemu_drake.sweep.spec` reads a sweep file and draws each run's parameters;
:mod:`~fwemu_drake.sweep.runner` runs them on local processes or a Dask cluster and keeps one record per run;
:mod:`~fwemu_drake.sweep.figures` draws the summary. ``fwemu sweep`` is the command; ``docs/sweeps.md`` the guide.
"""

from .runner import SweepOutcome, run_case, run_sweep, table_text
from .spec import SweepCase, SweepParameter, SweepSpec, load_sweep, sweep_cases

__all__ = ["SweepCase", "SweepOutcome", "SweepParameter", "SweepSpec", "load_sweep", "run_case", "run_sweep",
           "sweep_cases", "table_text"]
