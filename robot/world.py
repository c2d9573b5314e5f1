"""The world's two configs and which sections each owns: the rig (configs/scene.toml: scene, camera, tremor,
DVS) and the robot (configs/robot.toml: arm, tool with the camera mount, home, physics, controller).

The robot's board, socket openings and camera field of view derive from the rig's scene (robot/mjcf.py
`arm_board`, `arm_camera`), so a `scene.*` override moves what is rendered, what collides and what is
scored together. `neurojax.experiments.trials.Overrides.route` sends each `--set` by these sections.
"""
from __future__ import annotations

import dataclasses

from robot import arm as rarm
from robot import camera

RIG_SECTIONS = tuple(f.name for f in dataclasses.fields(camera.RigConfig))
ROBOT_SECTIONS = tuple(f.name for f in dataclasses.fields(rarm.RobotConfig))
