"""What the ``fwemu`` subcommands share: the exit codes and Drake's log level.

This module owns the exit codes (0 done, 1 a failed analysis check, 2 refused input, 3 a run stopped at a
singularity or divergence, 4 a vehicle limit crossed, 5 no offscreen rendering, 130 interrupted) and
:func:`quiet_drake`.
"""

import argparse

EXIT_OK, EXIT_CHECK_FAILED, EXIT_BAD_INPUT, EXIT_STOPPED, EXIT_INFEASIBLE, EXIT_NO_RENDERING = 0, 1, 2, 3, 4, 5
EXIT_INTERRUPTED = 130


def quiet_drake(args: argparse.Namespace) -> None:
    """With ``--quiet``, Drake's own INFO lines (Meshcat's address) are silenced too."""
    if getattr(args, "quiet", False):
        import logging

        import pydrake.common  # noqa: F401 (routes Drake's C++ log to Python's "drake" logger)

        logging.getLogger("drake").setLevel(logging.WARNING)
