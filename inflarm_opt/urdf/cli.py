"""``inflarm urdf ROBOT_OR_TASK.yaml --out arm.urdf``: the arm as URDF."""

from __future__ import annotations

import sys

from ..core import io
from ..core.cli import EXIT_OK, note_one_hinge_links
from ..core.fields import recording_reads
from ..core.tasks import robot_of


def register(sub):
    p = sub.add_parser("urdf", help="the arm as URDF (RViz, MeshCat, any URDF tool)",
                       description="Write the robot of a robot file or a task file as URDF: the"
                                   " flexible arm (motors and virtual springs as revolute"
                                   " joints, links as cylinders of their radius, masses when"
                                   " the robot has them), or the 3-joint rigid arm.")
    p.add_argument("source", metavar="ROBOT_OR_TASK.yaml",
                   help="a robot file (robot: block) or a task file (its robot)")
    p.add_argument("--out", metavar="PATH", required=True, help="the URDF file to write (- for"
                                                                " stdout)")
    p.add_argument("--rigid", action="store_true", help="the rigid arm (yaw, shoulder, elbow)")
    p.set_defaults(func=run)


def run(args) -> int:
    from .build import to_urdf

    with recording_reads() as reads:  # the source and the robot files it names in turn
        robot = robot_of(args.source)
    io.check_outputs([("--out", args.out, False)],
                     [(f"the robot file {p}", p) for p in reads] + [("the input", args.source)])
    note_one_hinge_links(robot)
    if args.rigid and robot.weighs:
        print("inflarm: note: the rigid arm carries no masses (its links are the flexible"
              " arm's segments merged); write the flexible arm for dynamics", file=sys.stderr)
    text = to_urdf(robot, rigid=args.rigid)
    with io.transaction():
        io.write_text(args.out, text)
    if not io.is_stdout(args.out):  # the summary stays off a stdout that holds the URDF
        kind = "rigid" if args.rigid else "flexible"
        n = text.count('type="revolute"')
        print(f"wrote the {kind} arm ({n} revolute joints) to {args.out}")
    return EXIT_OK
