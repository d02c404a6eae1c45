"""The closed-loop Diagrams as Graphviz files (``fwemu diagrams``).

This module owns :func:`canonical_graphviz` (Drake's Graphviz text with its
per-process ids renumbered, so that a committed ``.dot`` is a stable
description of a builder's Diagram), :func:`emulation_graphviz` and
:func:`write_diagram_files`.
"""

import re
import shutil
import subprocess
from pathlib import Path

from ..run.diagram import build_emulation_diagram
from ..run.fast.diagram import build_fast_diagram
from ..scenario.resolve import ResolvedScenario


def canonical_graphviz(text: str) -> str:
    """Returns Graphviz text with Drake's per-process system ids renumbered in order of appearance.

    ``GetGraphvizString`` names nodes by system id (``s12``, ``cluster7diagram``),
    which depend on how many systems the process built before; renumbering
    makes the text a stable description of the diagram's structure. Edges come
    out in an order that varies between processes, so each run of edge lines is
    sorted.
    """
    numbers: dict[str, str] = {}

    def renumber(match: re.Match) -> str:
        number = numbers.setdefault(match.group(2), str(len(numbers)))
        return match.group(1) + number

    lines = re.sub(r"(?<![A-Za-z0-9])(s|_|cluster)(\d+)", renumber, text).split("\n")
    out: list[str] = []
    edges: list[str] = []
    for line in lines + [""]:
        if " -> " in line:
            edges.append(line)
            continue
        out += sorted(edges)
        edges = []
        out.append(line)
    return "\n".join(out[:-1])


def emulation_graphviz(resolved: ResolvedScenario, mode: str = "python") -> str:
    """The closed-loop emulation Diagram of a scenario as canonical Graphviz.

    ``mode``: ``"python"`` (:func:`~fwemu_drake.run.diagram.build_emulation_diagram`) or ``"fast"``
    (:func:`~fwemu_drake.run.fast.diagram.build_fast_diagram`, which builds the reference on the way).
    """
    builders = {"python": lambda: build_emulation_diagram(resolved).diagram,
                "fast": lambda: build_fast_diagram(resolved).diagram}
    if mode not in builders:
        raise ValueError(f"mode must be one of {list(builders)}, got {mode!r}")
    return canonical_graphviz(builders[mode]().GetGraphvizString(max_depth=1))


DIAGRAM_FILES = {"python": "emulation", "fast": "emulation_fast"}
"""File stem of each mode's rendered Diagram in ``diagrams/``."""


def write_diagram_files(resolved: ResolvedScenario, out_dir: str | Path = "diagrams") -> list[Path]:
    """Writes each mode's Diagram of a scenario as ``.dot`` (:data:`DIAGRAM_FILES`) and, where Graphviz's
    ``dot`` is installed, as ``.svg`` and ``.png``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    dot = shutil.which("dot")
    for mode, stem in DIAGRAM_FILES.items():
        dot_path = out_dir / f"{stem}.dot"
        dot_path.write_text(emulation_graphviz(resolved, mode))
        written.append(dot_path)
        if dot:
            for fmt in ("svg", "png"):
                path = out_dir / f"{stem}.{fmt}"
                subprocess.run([dot, f"-T{fmt}", str(dot_path), "-o", str(path)], check=True)
                written.append(path)
    return written
