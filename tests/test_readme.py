"""The README's promises: its two commands and its custom-diagram example (what every page names: ``test_docs.py``)."""

import re

from conftest import ROOT

README = (ROOT / "README.md").read_text()


def test_readme_opens_with_the_two_commands():
    blocks = re.findall(r"```bash\n(.*?)\n```", README, flags=re.S)
    assert len(blocks) == 2
    assert blocks[0].endswith("fwemu run scenarios/loop.yaml")
    assert "pip install -e '.[test]'" in blocks[1] and blocks[1].endswith("python -m pytest -q -n auto")


def test_custom_diagram_example_runs_and_tracks(capsys):
    example = README.split("<!-- custom-diagram-example -->", 1)[1]
    code = re.search(r"```python\n(.*?)\n```", example, flags=re.S).group(1)
    exec(compile(code, "README example", "exec"), {})
    printed = capsys.readouterr().out
    error = float(re.search(r"error after 1 s: (\S+) m", printed).group(1))
    assert error < 1e-6


def test_the_docs_pages_exist_and_the_readme_links_them():
    for page in ("architecture", "model", "analysis", "performance"):
        assert (ROOT / "docs" / f"{page}.md").is_file(), page
        assert f"docs/{page}.md" in README, page
