"""The README's and docs/usage.md's Python examples run as written."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("doc", ["README.md", "docs/usage.md"])
def test_python_examples_run(doc, tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / doc).read_text(), flags=re.S)
    assert blocks, f"{doc} has no python example"
    monkeypatch.chdir(tmp_path)
    for code in blocks:
        exec(compile(code, doc, "exec"), {})
    if doc == "README.md":
        assert (tmp_path / "summary.png").stat().st_size > 0


def test_readme_links_and_figure_resolve():
    """Every relative link and image of the README names a file of the repository (the figure drawn by
    tools/readme_figure.py among them), and the two quick-start commands open it."""
    text = (ROOT / "README.md").read_text()
    targets = re.findall(r"\]\(([^)#:]+)(?:#[^)]*)?\)", text)
    assert "docs/figures/readme_comparison.png" in targets and "docs/measurements.md" in targets
    for t in targets:
        assert (ROOT / t).exists(), f"README.md links to {t}, which does not exist"
    quick = text[text.index("## Quick start"):text.index("## A tour")]
    assert quick.count("\nmake reproduce ") == 1 and quick.count("\nmake test ") == 1
