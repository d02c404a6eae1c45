"""The README's promises: its two commands, its size, its custom-diagram example, no stale citations."""

import re

import pytest

from conftest import ROOT

README = (ROOT / "README.md").read_text()


def test_readme_opens_with_the_two_commands_and_stays_small():
    blocks = re.findall(r"```bash\n(.*?)\n```", README, flags=re.S)
    assert len(blocks) == 2
    assert blocks[0].endswith("fwemu run scenarios/loop.yaml")
    assert "pip install -e '.[test]'" in blocks[1] and blocks[1].endswith("python -m pytest -q -n auto")
    assert len(README.encode()) <= 12 * 1024


def test_custom_diagram_example_runs_and_tracks(capsys):
    example = README.split("<!-- custom-diagram-example -->", 1)[1]
    code = re.search(r"```python\n(.*?)\n```", example, flags=re.S).group(1)
    exec(compile(code, "README example", "exec"), {})
    printed = capsys.readouterr().out
    error = float(re.search(r"error after 1 s: (\S+) m", printed).group(1))
    assert error < 1e-6


@pytest.mark.parametrize("pattern", [r"SPEC\s*§", r"\bissue\s+\d+", r"\bSPEC\.md\b"])
def test_no_citation_of_files_or_issues_the_repository_does_not_ship(pattern):
    texts = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), *sorted((ROOT / "benchmarks").glob("*")),
             *sorted((ROOT / "fwemu_drake").rglob("*.py")), *sorted((ROOT / "tests").glob("*.py")),
             *sorted((ROOT / "scenarios").rglob("*.yaml")), *sorted((ROOT / "fwemu_drake" / "data").glob("*.yaml"))]
    found = [f"{path.relative_to(ROOT)}: {m.group(0)}" for path in texts if path.is_file()
             for m in re.finditer(pattern, path.read_text()) if path.name != "test_readme.py"]
    assert not found, found


def test_the_docs_pages_exist_and_the_readme_links_them():
    for page in ("architecture", "model", "analysis", "performance"):
        assert (ROOT / "docs" / f"{page}.md").is_file(), page
        assert f"docs/{page}.md" in README, page
