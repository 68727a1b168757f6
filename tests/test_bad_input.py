"""Issue 7 battery: broken task files give exit code 2 and one line naming the key."""

import pytest

from inflarm_opt.cli import main

GOOD_TASK = "task:\n  kind: pose\n  target_m: [0.7, 0.4, 0.5]\n  load_N: [0, 10, -15]\n"


def robot(block: str) -> str:
    return "robot:\n" + "".join(f"  {line}\n" for line in block.splitlines()) + GOOD_TASK


def pose(**fields) -> str:
    base = {"kind": "pose", "target_m": "[0.7, 0.4, 0.5]", "load_N": "[0, 10, -15]"}
    base.update(fields)
    return "task:\n" + "".join(f"  {k}: {v}\n" for k, v in base.items() if v is not None)


#: (fault, file text, text the one-line message must contain)
BROKEN = [
    ("yaml syntax", "task:\n  kind: pose\n  target_m: [0.7, 0.4\n", "line"),
    ("yaml tab indent", "task:\n\tkind: pose\n", "YAML syntax error"),
    ("not a mapping", "- 1\n- 2\n", "YAML mapping"),
    ("empty file", "", "YAML mapping"),
    ("unknown top key", GOOD_TASK + "solver: ipopt\n", "solver"),
    ("missing task", "robot: {}\n", "task"),
    ("task not mapping", "task: pose\n", "task"),
    ("missing kind", "task:\n  target_m: [0.7, 0.4, 0.5]\n", "kind"),
    ("unknown kind", pose(kind="dance"), "task.kind"),
    ("unknown task key", pose(targte="[1, 2, 3]"), "task.targte"),
    ("missing target", pose(target_m=None), "task.target_m"),
    ("missing load", pose(load_N=None), "task.load_N"),
    ("short target", pose(target_m="[0.7, 0.4]"), "task.target_m"),
    ("long load", pose(load_N="[0, 1, 2, 3]"), "task.load_N"),
    ("target not list", pose(target_m="0.7"), "task.target_m"),
    ("string in vector", pose(load_N="[0, ten, -15]"), "task.load_N[1]"),
    ("nan in vector", pose(load_N="[0, 10, .nan]"), "task.load_N[2]"),
    ("inf in vector", pose(target_m="[.inf, 0, 0]"), "task.target_m[0]"),
    ("bool as number", pose(safety_factor="true"), "task.safety_factor"),
    ("safety factor below 1", pose(safety_factor="0.5"), "task.safety_factor"),
    ("unknown robot key", robot("link_lenght_m: 0.6"), "robot.link_lenght_m"),
    ("negative length", robot("link_length_m: -0.6"), "robot.link_length_m"),
    ("zero radius", robot("radius_m: 0"), "robot.radius_m"),
    ("zero thickness", robot("wall_thickness_m: 0.0"), "robot.wall_thickness_m"),
    ("negative stiffness", robot("spring_stiffness_Nm_per_rad: -5"),
     "robot.spring_stiffness_Nm_per_rad"),
    ("stiffness vector of 3", robot("spring_stiffness_Nm_per_rad: [1, 2, 3]"),
     "robot.spring_stiffness_Nm_per_rad"),
    ("hinge outside link", robot("hinge_offset_m: 0.7"), "robot.hinge_offset_m"),
    ("inverted pressure range", robot("pressure_range_kPa: [60, 10]"),
     "robot.pressure_range_kPa"),
    ("negative pressure range", robot("pressure_range_kPa: [-10, 60]"),
     "robot.pressure_range_kPa[0]"),
    ("bad criterion", robot("wrinkling_criterion: folded"), "robot.wrinkling_criterion"),
    ("one link only", robot("links:\n  - {length_m: 0.6}"), "robot.links"),
    ("unknown link key", robot("links:\n  - {length_m: 0.6}\n  - {colour: red}"),
     "robot.links[1].colour"),
    ("per-link hinge outside", robot("links:\n  - {length_m: 0.02}\n  - {}"),
     "robot.links[0]"),
    ("motor limits inverted", robot("motor_limits_deg: [[-90, 90], [90, -90], [-90, 90]]"),
     "robot.motor_limits_deg[1]"),
    ("motor limits short", robot("motor_limits_deg: [[-90, 90]]"), "robot.motor_limits_deg"),
    ("robot file missing", "robot: nosuch_robot.yaml\n" + GOOD_TASK, "nosuch_robot.yaml"),
]


@pytest.mark.parametrize("fault, text, needle", BROKEN, ids=[b[0] for b in BROKEN])
def test_broken_task_file(tmp_path, capsys, fault, text, needle):
    path = tmp_path / "task.yaml"
    path.write_text(text)
    out = tmp_path / "out.json"
    out.write_text("untouched\n")
    code = main(["solve", str(path), "--json", str(out)])
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert code == 2, (fault, captured.out, err)
    assert len(err.splitlines()) == 1, err
    assert needle in err, err
    assert str(path) in err or "nosuch_robot" in err
    assert "Traceback" not in captured.out + captured.err
    assert out.read_text() == "untouched\n"


def test_missing_task_file(tmp_path, capsys):
    assert main(["solve", str(tmp_path / "nope.yaml")]) == 2
    assert "file not found" in capsys.readouterr().err


def test_wrong_kind_for_command(tmp_path, capsys):
    path = tmp_path / "t.yaml"
    path.write_text(GOOD_TASK)
    from inflarm_opt.core.tasks import load_task

    with pytest.raises(ValueError, match="task.kind"):
        load_task(path, kinds=["trajectory"])
