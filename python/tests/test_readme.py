"""The README's Python example runs unchanged."""

from __future__ import annotations

import re

from conftest import REPO


def python_blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, flags=re.DOTALL)


def test_readme_python_example_runs_unchanged(capsys):
    # The section on the Python package (the FMU section has an FMPy block of its own).
    text = (REPO / "README.md").read_text()
    section = text.split("### From Python", 1)[1].split("\n## ", 1)[0].split("\n### ", 1)[0]
    blocks = python_blocks(section)
    assert len(blocks) == 1, "the README's Python section has one example"
    exec(compile(blocks[0], "README.md", "exec"), {"__name__": "readme"})
    printed = capsys.readouterr().out.splitlines()
    assert printed[0].startswith("max |w| in 5-7 m: ")
    # The window max printed from the arrays is the summary's.
    assert float(printed[0].split(": ")[1].split()[0]) == round(float(printed[1].split()[0]), 4)
    assert printed[2].startswith("t = 0.05 s, N = ")


def test_docs_python_examples_run_unchanged():
    text = (REPO / "docs" / "embedding.md").read_text()
    section = text.split("## Python", 1)[1].split("\n## ", 1)[0]
    blocks = python_blocks(section)
    assert blocks, "docs/embedding.md's Python section has examples"
    for block in blocks:
        exec(compile(block, "docs/embedding.md", "exec"), {"__name__": "docs"})
