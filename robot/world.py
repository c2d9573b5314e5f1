"""One world: the scene (board, sockets, camera intrinsics: configs/scene.toml) and the robot (arm, tool with
the camera mount, home, physics, controller: configs/robot.toml). The robot's board, socket openings and
camera field of view derive from the scene (robot/mjcf.py `arm_board`, `arm_camera`), so a `scene.*`
override moves what is rendered, what collides and what is scored together.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

from robot import arm as rarm
from robot import camera


@dataclasses.dataclass(frozen=True)
class WorldConfig:
    """Everything physical about a trial: the rig (scene, camera, tremor, DVS) and the robot."""
    rig: camera.RigConfig
    robot: rarm.RobotConfig


RIG_SECTIONS = tuple(f.name for f in dataclasses.fields(camera.RigConfig))
ROBOT_SECTIONS = tuple(f.name for f in dataclasses.fields(rarm.RobotConfig))


def load_world(rig: str | Path | None = None, robot: str | Path | None = None,
               overrides: tuple[str, ...] | list[str] = ()) -> WorldConfig:
    """Load both configs; each `section.key=value` override goes to the config that has that section."""
    rig_set, robot_set = [], []
    for s in overrides:
        section = s.split("=", 1)[0].split(".", 1)[0].strip()
        if section in RIG_SECTIONS:
            rig_set.append(s)
        elif section in ROBOT_SECTIONS:
            robot_set.append(s)
        else:
            raise ValueError(f"override {s!r}: {section!r} is not a world section; "
                             f"valid: {', '.join(RIG_SECTIONS + ROBOT_SECTIONS)}")
    return WorldConfig(camera.load_rig(rig, rig_set), rarm.load_config(robot, robot_set))


def make_arm(world: WorldConfig) -> rarm.Arm:
    """The arm over the world's board, its camera mount sized for the world's camera."""
    return rarm.make_arm(world.robot, world.rig)
