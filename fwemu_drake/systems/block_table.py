"""The blocks' port tables, read from their ``.. pydrake_system::`` docstrings.

This module owns :func:`system_ports` (a block's ports as its docstring declares them, Drake's documentation
format), :func:`block_table` (the Markdown table the README and ``docs/architecture.md`` show) and the
command that rewrites those tables in place::

    python -m fwemu_drake.systems.block_table --write [REPOSITORY]

A table sits between ``<!-- block-table: paper -->`` (the paper's five blocks) or ``<!-- block-table: all -->``
(every block) and ``<!-- /block-table -->``.
"""

import argparse
import inspect
import re
import sys
import textwrap
from pathlib import Path
from typing import NamedTuple

import yaml

from .. import systems

PAPER_BLOCKS = tuple(getattr(systems, name) for name in (
    "FixedWingPlant", "ReferenceCameraExtractor", "DflController", "DynamicCompensator", "MulticopterGimbalPlant"))
"""The paper's five blocks, in the loop's order."""

OTHER_BLOCKS = tuple(getattr(systems, name) for name in (
    "PilotSchedule", "LivePilot", "AircraftGusts", "ReferenceGovernor", "LeverArmTarget", "CameraRollPlanner", "RotorActuation", "MulticopterWind",
    "StateMeasurement", "StateEstimator", "WindObserver", "CommandHold", "Clock", "LatencyPredictor",
    "LinearisingOutputs", "Se3Controller", "Px4CascadeController"))
"""The optional stages' blocks and the analysis's, in the order a run's Diagram adds them."""

TABLES = {"paper": PAPER_BLOCKS, "all": PAPER_BLOCKS + OTHER_BLOCKS}
"""The tables by marker name."""

PAGES = ("README.md", "docs/architecture.md")
"""The pages (repository-relative) whose marked tables ``--write`` regenerates."""

_TABLE = re.compile(r"(<!-- block-table: (\w+) -->\n)(.*?)(<!-- /block-table -->)", re.S)


class SystemPorts(NamedTuple):
    """A block's ports as its docstring declares them: each ``(name, note)``, the note ``""`` or when the port
    exists (``optional``, ``only with the three-axis gimbal``)."""

    name: str
    summary: str
    """The docstring's first sentence, in Markdown."""
    inputs: tuple[tuple[str, str], ...]
    outputs: tuple[tuple[str, str], ...]


def _port(entry: str) -> tuple[str, str]:
    name, _, note = entry.partition(" ")
    return name, note.strip().removeprefix("(").removesuffix(")")


def _summary(doc: str) -> str:
    """The docstring's first sentence as Markdown (RST's double backticks and cross-references made plain)."""
    paragraph = " ".join(doc.split("\n\n", 1)[0].split())
    sentence = re.split(r"(?<=[^.][.:])\s", paragraph, maxsplit=1)[0].rstrip(".:")
    sentence = re.sub(r":\w+:`~?(?:[\w.]+\.)?(\w+)`", r"`\1`", sentence)
    return sentence.replace("``", "`")


def system_ports(system_class: type) -> SystemPorts:
    """The ports of a block (a ``TemplateSystem``'s instantiation or class) from its ``.. pydrake_system::``.

    Raises:
        ValueError: the docstring has no ``.. pydrake_system::`` section.
    """
    doc = inspect.getdoc(system_class) or ""
    match = re.search(r"\.\. pydrake_system::\n\n((?:[ \t]+\S.*\n?)+)", doc)
    if match is None:
        raise ValueError(f"{system_class.__name__}'s docstring has no '.. pydrake_system::' section")
    declared = yaml.safe_load(textwrap.dedent(match.group(1)))
    return SystemPorts(declared["name"], _summary(doc),
                       tuple(_port(entry) for entry in declared.get("input_ports") or ()),
                       tuple(_port(entry) for entry in declared.get("output_ports") or ()))


def _ports_text(ports: tuple[tuple[str, str], ...], brief: bool = False) -> str:
    """The ports as Markdown: each note in parentheses, or (``brief``) a port that has one in brackets."""
    if brief:
        return ", ".join(f"[`{name}`]" if note else f"`{name}`" for name, note in ports) or "none"
    return ", ".join(f"`{name}`" + (f" ({note})" if note else "") for name, note in ports) or "none"


def block_table(kind: str) -> str:
    """The Markdown table of the blocks of ``TABLES[kind]``: name, (for ``all``) what it is, ports in → out; the
    ``paper`` table brackets the ports that exist only with an option, the ``all`` table says which."""
    blocks = [system_ports(block) for block in TABLES[kind]]
    if kind == "paper":
        rows = ["| block | ports in → out |", "|---|---|"]
        rows += [f"| `{b.name}` | {_ports_text(b.inputs, True)} → {_ports_text(b.outputs, True)} |" for b in blocks]
    else:
        rows = ["| block | what it is | ports in → out |", "|---|---|---|"]
        rows += [f"| `{b.name}` | {b.summary} | {_ports_text(b.inputs)} → {_ports_text(b.outputs)} |"
                 for b in blocks]
    return "\n".join(rows) + "\n"


def with_tables(text: str) -> str:
    """``text`` with every marked table regenerated."""
    return _TABLE.sub(lambda m: m.group(1) + block_table(m.group(2)) + m.group(4), text)


def main(argv: list[str] | None = None) -> int:
    """``--write [REPOSITORY]``: regenerate the tables of :data:`PAGES` under the repository (default: the
    checkout this package is in). Exit 2 where a page is missing or has no marked table."""
    parser = argparse.ArgumentParser(prog="python -m fwemu_drake.systems.block_table", description=__doc__.split("\n")[0])
    parser.add_argument("--write", action="store_true", help="rewrite the pages' tables (default: print them)")
    parser.add_argument("repository", nargs="?", default=str(Path(__file__).resolve().parents[2]))
    args = parser.parse_args(argv)
    if not args.write:
        print(block_table("all"), end="")
        return 0
    for page in PAGES:
        path = Path(args.repository) / page
        if not path.is_file() or not _TABLE.search(path.read_text()):
            print(f"repository {args.repository}: '{page}' is missing or has no marked block table", file=sys.stderr)
            return 2
        path.write_text(with_tables(path.read_text()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
