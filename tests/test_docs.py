"""What the README and the docs say is true: every repository file and ``fwemu`` option they name exists, every
code name they cite resolves, and every Python example runs (the README's custom diagram: ``test_readme.py``)."""

import argparse
import importlib
import re

import pytest

from conftest import ROOT
from fwemu_drake.cli import build_parser
from fwemu_drake.systems.block_table import OTHER_BLOCKS, PAGES, TABLES, system_ports, with_tables

DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
"""The pages that state today's behaviour (``benchmarks/HISTORY.md`` is a record of the past, left as written)."""

OUTPUT_PREFIXES = ("results/", "records/", "figures/", "/tmp/", "frames/")
"""Paths inside a run's or a sweep's output folder, or a scratch file: named as what a command writes."""

SUBPACKAGES = ("models", "run", "systems", "numerics", "sweep", "viz", "live", "analysis", "scenario")
"""The package's layers (``docs/architecture.md``), which the docs cite by ``layer.module.name``."""

FILE = re.compile(r"(?<![\w./-])((?:\.ci|[A-Za-z0-9_]+)(?:/[A-Za-z0-9_.-]+)+\.(?:py|md|yaml|json|csv|png|html|toml|txt))\b")


def _code_spans(text: str, fenced_blocks: bool = True) -> list[str]:
    """Every inline code span and (with ``fenced_blocks``) every line of every fenced block."""
    fenced = re.findall(r"```[a-z]*\n(.*?)```", text, flags=re.S) if fenced_blocks else []
    inline = re.findall(r"`([^`\n]+)`", re.sub(r"```[a-z]*\n.*?```", "", text, flags=re.S))
    return inline + [line for block in fenced for line in block.splitlines()]


FILE_SUFFIXES = ("json", "yaml", "csv", "py", "md", "png", "html", "txt", "toml")


def _named_files(document) -> set[str]:
    return {match for span in _code_spans(document.read_text()) for match in FILE.findall(span)
            if not match.startswith(OUTPUT_PREFIXES)}


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda path: path.name)
def test_every_file_the_page_names_exists(document):
    """A path is the repository's (``docs/model.md``) or the package's (``models/drag.py``)."""
    missing = sorted(name for name in _named_files(document)
                     if not (ROOT / name).exists() and not (ROOT / "fwemu_drake" / name).exists())
    assert not missing, f"{document.name} names files that do not exist: {missing}"


def _subcommand_options() -> dict[str, set[str]]:
    parser = build_parser()
    actions = next(action for action in parser._actions if isinstance(action, argparse._SubParsersAction))
    return {name: {option for action in sub._actions for option in action.option_strings}
            for name, sub in actions.choices.items()}


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda path: path.name)
def test_every_fwemu_command_the_page_shows_exists_with_its_options(document):
    """``fwemu SUB … --option``: the subcommand exists and takes each option shown after it."""
    commands = _subcommand_options()
    wrong = []
    for span in _code_spans(document.read_text()):
        for match in re.finditer(r"\bfwemu ([a-z]+)((?: +[^ `|;&]+)*)", span):
            sub, rest = match.group(1), match.group(2)
            if sub not in commands:
                wrong.append(f"fwemu {sub}")
                continue
            options = {option.split("=")[0] for option in re.findall(r"(?<![\w'-])--[a-z][a-z-]*", rest)}
            wrong += [f"fwemu {sub} {option}" for option in sorted(options - commands[sub])]
    assert not wrong, f"{document.name} shows commands fwemu does not have: {wrong}"


def _resolves(dotted: str) -> bool:
    """Whether ``layer.module.name…`` names a module of the package and attributes within it."""
    parts = dotted.split(".")
    for split in range(len(parts), 0, -1):
        try:
            target = importlib.import_module("fwemu_drake." + ".".join(parts[:split]))
        except ModuleNotFoundError:
            continue
        for attribute in parts[split:]:
            if not hasattr(target, attribute):
                return False
            target = getattr(target, attribute)
        return True
    return False


def _cited_names(document) -> set[str]:
    """``layer.module.name`` citations in the prose's code spans (a Python example's names are checked by running
    it), where ``layer.module`` is a module or the layer is not ``scenario`` (whose dotted names are mostly the
    scenario's fields: ``scenario.limits`` is a key, not code); file names (``run.json``) are files."""
    names = set()
    for span in _code_spans(document.read_text(), fenced_blocks=False):
        for match in re.finditer(r"(?<![\w./-])(?:fwemu_drake\.)?((?:%s)\.[a-z_][a-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*)"
                                 r"(?![\w/-]|\.[a-z])" % "|".join(SUBPACKAGES), span):
            dotted = match.group(1)
            if dotted.rsplit(".", 1)[1] in FILE_SUFFIXES:
                continue
            layer, module = dotted.split(".")[:2]
            package_path = ROOT / "fwemu_drake" / layer
            is_module = (package_path / f"{module}.py").exists() or (package_path / module).is_dir()
            if layer == "scenario" and not is_module:
                continue
            names.add(dotted)
    return names


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda path: path.name)
def test_every_code_name_the_page_cites_resolves(document):
    """``run.limits.crossed_limits``, ``models.start.initial_state_on_reference``: the module and the name exist."""
    unresolved = sorted(name for name in _cited_names(document) if not _resolves(name))
    assert not unresolved, f"{document.name} cites names the package does not have: {unresolved}"


PYTHON_EXAMPLES = [(path, k) for path in DOCUMENTS[1:]
                   for k in range(len(re.findall(r"```python\n", path.read_text())))]
"""Each docs page's Python examples, by page and position."""


@pytest.mark.parametrize("document, index", PYTHON_EXAMPLES, ids=lambda value: getattr(value, "name", str(value)))
def test_every_python_example_in_the_docs_runs(document, index):
    """Each example runs as it stands, in a fresh namespace (its own asserts hold what it shows)."""
    code = re.findall(r"```python\n(.*?)```", document.read_text(), flags=re.S)[index]
    exec(compile(code, f"{document.name} example {index}", "exec"), {})


def test_the_checkers_find_what_they_must(tmp_path):
    """The checks themselves, on a page that names a missing file, a missing option and a stale module."""
    page = tmp_path / "page.md"
    page.write_text("See `docs/nowhere.md`, `models/drag.py`, `fwemu run x.yaml --no-such-flag --strict`, "
                    "`run.results.compute_metrics`, `run.limits.crossed_limits`, `results/loop/metrics.json`, `run.json`.\n")
    assert _named_files(page) == {"docs/nowhere.md", "models/drag.py"}
    assert _cited_names(page) == {"run.results.compute_metrics", "run.limits.crossed_limits"}
    assert not _resolves("run.results.compute_metrics") and _resolves("run.limits.crossed_limits")
    with pytest.raises(AssertionError, match="no-such-flag"):
        test_every_fwemu_command_the_page_shows_exists_with_its_options(page)


@pytest.mark.parametrize("page", PAGES)
def test_the_pages_block_tables_are_the_systems_docstrings(page):
    """The marked tables equal what ``python -m fwemu_drake.systems.block_table --write`` makes of the
    ``.. pydrake_system::`` docstrings."""
    text = (ROOT / page).read_text()
    assert "<!-- block-table:" in text
    assert text == with_tables(text), f"{page}: run python -m fwemu_drake.systems.block_table --write"


@pytest.mark.parametrize("block", TABLES["all"], ids=lambda block: block.__name__)
def test_each_blocks_docstring_declares_the_ports_it_has_getters_for(block):
    """The docstring's ``.. pydrake_system::`` ports are the block's port getters' (in order)."""
    ports = system_ports(block)
    assert block.__name__.startswith(ports.name + "_")  # the instantiation of the template of that name
    declared = (tuple(name for name, _ in ports.inputs), tuple(name for name, _ in ports.outputs))
    assert declared == block.port_getter_names


def test_the_readme_counts_the_other_blocks_right():
    """The README names how many blocks besides the paper's five ``docs/architecture.md`` lists."""
    words = {10: "ten", 11: "eleven", 12: "twelve", 13: "thirteen", 14: "fourteen", 15: "fifteen", 16: "sixteen", 17: "seventeen"}
    readme = " ".join((ROOT / "README.md").read_text().split())
    assert f"lists the {words[len(OTHER_BLOCKS)]} others" in readme
