"""Every file shipped in problems/ is run through its command, headless, and must succeed."""

import json

import pytest
import yaml

from inflarm_opt.cli import main

from .reference import PAPER_POSE_FILE, PROBLEMS

pytestmark = pytest.mark.tier3

COMMAND_OF_KIND = {"pose": "solve", "trajectory": "trajectory", "estimate": "estimate",
                   "payload": "payload", "map": "map"}


def command_for(path):
    data = yaml.safe_load(path.read_text())
    if "task" in data:
        return [COMMAND_OF_KIND[data["task"]["kind"]], str(path)]
    if set(data) == {"robot"}:
        return ["solve", str(PAPER_POSE_FILE), "--robot", str(path)]
    return ["characterize", str(path)]


@pytest.mark.parametrize("path", sorted(PROBLEMS.glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_problem_runs(path, tmp_path, capsys):
    out = tmp_path / "result.json"
    assert main(command_for(path) + ["--json", str(out)]) == 0, capsys.readouterr().err
    data = json.loads(out.read_text())
    status = data["status"]
    assert status in ("solved", "fitted", "reference"), status
