"""The README's Python examples run as written (from the repository root)."""

import re

import pytest

from .reference import ROOT

pytestmark = pytest.mark.tier3

BLOCKS = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)


@pytest.mark.parametrize("code", BLOCKS, ids=[f"block{i}" for i in range(len(BLOCKS))])
def test_readme_python_block_runs(code, monkeypatch, capsys):
    monkeypatch.chdir(ROOT)
    exec(compile(code, "README.md", "exec"), {})
    assert capsys.readouterr().out.strip()


def test_readme_has_the_two_quick_start_commands():
    text = (ROOT / "README.md").read_text()
    assert "inflarm solve problems/paper_pose.yaml" in text
    assert "pip install -q -e '.[test]' && .venv/bin/python -m pytest" in text
    assert (ROOT / ".ci" / "run").read_text().count("pytest") >= 1
