"""What made a run folder: the scenario, its overrides, the software and the machine.

This module owns :class:`RunSource` (what the user asked for: the scenario
file, its text and every ``--set``), :func:`resolved_scenario_yaml` (the
scenario after every layer, as YAML that ``fwemu run`` reproduces the run
from) and :func:`run_provenance`, the content of a run folder's ``run.json``.
"""

import dataclasses
import datetime
import importlib.metadata
import os
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed

from ..scenario.schema import Scenario

RESOLVED_SCENARIO_FILE = "resolved_scenario.yaml"
"""The scenario after every layer, in the run folder."""
PROVENANCE_FILE = "run.json"
"""The run's provenance (:func:`run_provenance`), in the run folder."""


@dataclasses.dataclass
class RunSource:
    """What the user asked for: the scenario file (None for text given directly), its text, the ``--set``
    overrides in order and ``--strict``."""

    scenario_file: str | None = None
    scenario_text: str = ""
    overrides: list[str] = dataclasses.field(default_factory=list)
    strict: str | None = None
    """``fwemu run --strict``'s argument (``all`` or the limits named), or None without it."""

    @classmethod
    def of_file(cls, path: str | Path, overrides: list[str] | None = None, strict: str | None = None) -> "RunSource":
        """The source of a scenario file (read again here: the loader has refused an unreadable one)."""
        path = Path(path)
        return cls(str(path.resolve()), path.read_text(), list(overrides or []), strict)


def resolved_scenario_yaml(scenario: Scenario) -> str:
    """The scenario after every layer as YAML (Drake's ``yaml_dump_typed``): loaded again it is the same
    scenario, so ``fwemu run resolved_scenario.yaml`` flies the same run. Its ``params_file`` paths are
    absolute ('' is the packaged default vehicle)."""
    header = ("# The scenario of this run after every layer (the file, then each --set), written by fwemu.\n"
              "# `fwemu run` on this file flies the same run.\n")
    return header + yaml_dump_typed(scenario)


def _version(distribution: str) -> str | None:
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return None


def git_commit(package: Path) -> str | None:
    """The git commit of the source checkout ``package`` is in (``…-dirty`` with uncommitted changes), or None
    where it is not the package folder of a checkout (an installed copy, even inside another repository) or
    git is missing."""
    try:
        top = subprocess.run(["git", "-C", str(package), "rev-parse", "--show-toplevel"], capture_output=True,
                             text=True, timeout=5, check=True).stdout.strip()
        if Path(top).resolve() != Path(package).resolve().parent:
            return None
        commit = subprocess.run(["git", "-C", str(package), "rev-parse", "HEAD"], capture_output=True, text=True,
                                timeout=5, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(package), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return f"{commit}-dirty" if dirty else commit


def run_provenance(source: RunSource, run_id: str, started: datetime.datetime) -> dict:
    """``run.json``: the run's id and start (UTC), the command line and working folder, the scenario file's
    path and text, every ``--set`` and ``--strict``, fwemu's version and git commit, the versions of Python, Drake and
    numpy, and the machine."""
    return {
        "run_id": run_id,
        "started": started.isoformat(timespec="seconds"),
        "command_line": list(sys.argv),
        "working_folder": os.getcwd(),
        "scenario_file": source.scenario_file,
        "scenario_text": source.scenario_text,
        "overrides": list(source.overrides),
        "strict": source.strict,
        "resolved_scenario": RESOLVED_SCENARIO_FILE,
        "fwemu_version": _version("fwemu-drake"),
        "fwemu_git_commit": git_commit(Path(__file__).resolve().parents[1]),
        "python": sys.version.split()[0],
        "drake": _version("drake"),
        "numpy": np.__version__,
        "machine": {"host": platform.node(), "system": platform.platform(), "processor": platform.machine(),
                    "cpus": os.cpu_count()},
    }
