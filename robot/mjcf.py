"""KUKA LBR iiwa 14 R820 arm, peg end effector, eye-in-hand camera and socketboard as an MJCF string.

Everything is built programmatically from a validated `RobotConfig` (configs/robot.toml) and the board and
camera of the scene (configs/scene.toml, through `arm_board` and `arm_camera`); the same
XML string feeds both physics backends (C MuJoCo and MJX). Units: metres, kilograms, radians in the
model (degrees only in the config). World frame: z up, board top surface in z=0, the arm base at
`arm.base_pos` (behind the board, -x side). Image convention (documented in docs/robot.md):
the camera looks along world -z at home; image right = world +x, image up = world +y.

Published numbers (KUKA LBR iiwa 14 R820 data sheet / KUKA spec, as collected in docs/robot.md):
base->J2 0.360 m, J2->J4 0.420 m, J4->J6 0.400 m, J6->flange 0.126 m; joint limits
+-170, +-120, +-170, +-120, +-170, +-120, +-175 deg; max torques 320, 320, 176, 176, 110, 40, 40 Nm.
Link masses 4, 4, 3, 2.7, 1.7, 1.8, 0.3 kg (the widely used iiwa14 URDF values).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from neurojax.engine.config import choices, rng
from robot.camera import RigConfig
from robot.insertion import InsertionConfig, check_holes, hole_rects, slab_boxes
from robot.socketboard import SOCKETS, SceneConfig, socket_opening_mm

N_JOINTS = 7
LOCKED_JOINT = 2  # 0-based index of the third joint, held fixed (paper, Real Robot footnote)


# ----------------------------------------------------------------------------------------- config
@dataclasses.dataclass(frozen=True)
class ArmConfig:
    """Arm kinematics, inertia, limits and base placement (data sheet numbers)."""
    base_pos: tuple[float, float, float] = (-0.55, 0.0, 0.0)
    # base->J2, J2->J4, J4->J6, J6->flange (m); J1, J3, J5, J7 sit at the published sub-offsets
    d_base_j2: float = dataclasses.field(default=0.36, metadata=rng(0.05, 2.0))
    d_j2_j4: float = dataclasses.field(default=0.42, metadata=rng(0.05, 2.0))
    d_j4_j6: float = dataclasses.field(default=0.40, metadata=rng(0.05, 2.0))
    d_j6_flange: float = dataclasses.field(default=0.126, metadata=rng(0.01, 1.0))
    link_masses: tuple[float, ...] = dataclasses.field(
        default=(4.0, 4.0, 3.0, 2.7, 1.7, 1.8, 0.3), metadata=rng(0.01, 100.0))
    link_radii: tuple[float, ...] = dataclasses.field(
        default=(0.065, 0.065, 0.06, 0.06, 0.055, 0.05, 0.04), metadata=rng(0.005, 0.3))
    joint_limits_deg: tuple[float, ...] = dataclasses.field(
        default=(170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0), metadata=rng(0.0, 180.0))
    torque_limits: tuple[float, ...] = dataclasses.field(
        default=(320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0), metadata=rng(1.0, 5000.0))
    armature: float = dataclasses.field(default=0.1, metadata=rng(0.0, 10.0))  # kg m^2, rotor inertia
    damping: float = dataclasses.field(default=0.5, metadata=rng(0.0, 100.0))  # N m s / rad
    locked_joint_deg: float = dataclasses.field(default=0.0, metadata=rng(-170.0, 170.0))


@dataclasses.dataclass(frozen=True)
class ToolConfig:
    """Flange plate, force-torque sensor, peg with Ethernet plug, camera housing (all in m, kg)."""
    plate_thickness: float = dataclasses.field(default=0.01, metadata=rng(0.0, 0.1))
    ft_radius: float = dataclasses.field(default=0.0225, metadata=rng(0.005, 0.1))  # ATI Mini45-like
    ft_thickness: float = dataclasses.field(default=0.03, metadata=rng(0.005, 0.1))
    ft_mass: float = dataclasses.field(default=0.25, metadata=rng(0.0, 5.0))
    peg_radius: float = dataclasses.field(default=0.006, metadata=rng(0.001, 0.05))
    peg_length: float = dataclasses.field(default=0.05, metadata=rng(0.005, 0.5))
    peg_mass: float = dataclasses.field(default=0.05, metadata=rng(0.001, 5.0))
    # Ethernet (RJ45) plug: 11.7 mm along the camera-offset axis x 13.8 mm, 20 mm long
    plug_size: tuple[float, float, float] = dataclasses.field(
        default=(0.0117, 0.0138, 0.020), metadata=rng(0.001, 0.2))
    plug_mass: float = dataclasses.field(default=0.01, metadata=rng(0.0, 1.0))
    camera_mass: float = dataclasses.field(default=0.05, metadata=rng(0.0, 2.0))  # DVXplorer Micro class
    camera_housing: tuple[float, float, float] = dataclasses.field(
        default=(0.02, 0.02, 0.025), metadata=rng(0.001, 0.2))  # box, m; lens at its bottom face
    # lens depth below the flange face, m (camera hangs below the FT sensor)
    lens_depth: float = dataclasses.field(default=0.07, metadata=rng(0.0, 0.5))
    # lateral camera offset from the peg axis, m; 0 = the smallest that keeps the peg out of view
    camera_offset: float = dataclasses.field(default=0.0, metadata=rng(0.0, 0.5))
    camera_offset_margin: float = dataclasses.field(default=0.0005, metadata=rng(0.0, 0.05))


@dataclasses.dataclass(frozen=True)
class CameraConfig:
    """The pinhole camera as the mount and home pose need it (derived from the scene by `arm_camera`)."""
    width: int
    height: int
    hfov_deg: float
    home_height: float   # m, lens above the board at home


@dataclasses.dataclass(frozen=True)
class SocketConfig:
    """One socket: kind, centre (world xy, m) and opening size (m, x by y); derived by `arm_board`."""
    kind: str
    x: float
    y: float
    size: tuple[float, float]


@dataclasses.dataclass(frozen=True)
class BoardConfig:
    """Socketboard plate (top face at z=0) and socket perimeters (rims) as collision geometry (`arm_board`)."""
    size: tuple[float, float]
    centre: tuple[float, float]
    thickness: float
    rim_width: float
    rim_height: float
    sockets: tuple[SocketConfig, ...]


@dataclasses.dataclass(frozen=True)
class HomeConfig:
    """Home pose: what is centred over the board centre, and optional explicit joint angles."""
    aim: str = dataclasses.field(default="camera", metadata=choices("camera", "peg"))
    q_deg: tuple[float, ...] = ()  # empty: solved by inverse kinematics from `aim` and the height
    q_noise_deg: float = dataclasses.field(default=0.25, metadata=rng(0.0, 20.0))  # reset noise std


@dataclasses.dataclass(frozen=True)
class PhysicsConfig:
    """Integrator and solver settings."""
    timestep: float = dataclasses.field(default=0.002, metadata=rng(1e-5, 0.05))
    n_substeps: int = dataclasses.field(default=10, metadata=rng(1, 1000))
    iterations: int = dataclasses.field(default=4, metadata=rng(1, 100))
    ls_iterations: int = dataclasses.field(default=8, metadata=rng(1, 100))
    integrator: str = dataclasses.field(default="implicitfast", metadata=choices("implicitfast", "Euler"))
    friction: float = dataclasses.field(default=0.5, metadata=rng(0.0, 5.0))
    contacts: bool = True  # false disables collision (free-space tests; much faster MJX compile)


# ------------------------------------------------------------------------------ derived geometry
def vfov_deg(cam: CameraConfig) -> float:
    """Vertical field of view (deg) of a square-pixel pinhole with the given horizontal FoV."""
    return math.degrees(2 * math.atan(math.tan(math.radians(cam.hfov_deg) / 2) * cam.height / cam.width))


def tip_depth(tool: ToolConfig) -> float:
    """Distance (m) from the flange face to the plug tip, along the peg."""
    return tool.plate_thickness + tool.ft_thickness + tool.peg_length + tool.plug_size[2]


def min_camera_offset(tool: ToolConfig, cam: CameraConfig) -> float:
    """Smallest lateral lens-to-peg-axis offset (m) at which no part of the peg enters the view.

    The camera is offset along image y (world y at home), the narrower (vertical) FoV. A peg part
    of half-width w (along the offset) reaching depth z below the lens stays outside the view frustum
    iff offset - w >= z * tan(vfov/2); the plug tip is the binding case. The camera housing must also
    clear the peg shaft.
    """
    t = math.tan(math.radians(vfov_deg(cam)) / 2)
    shaft_end = tool.plate_thickness + tool.ft_thickness + tool.peg_length - tool.lens_depth
    tip = tip_depth(tool) - tool.lens_depth
    need = [tool.peg_radius + max(shaft_end, 0.0) * t,
            tool.plug_size[0] / 2 + max(tip, 0.0) * t,
            tool.peg_radius + tool.camera_housing[1] / 2]
    top_of_housing = tool.lens_depth - tool.camera_housing[2]
    if top_of_housing < tool.plate_thickness + tool.ft_thickness:   # housing beside the FT sensor
        need.append(tool.ft_radius + tool.camera_housing[1] / 2)
    return max(need)


def camera_offset(tool: ToolConfig, cam: CameraConfig) -> float:
    """The camera offset in use (m): the configured one, or the minimum plus the margin if 0."""
    return tool.camera_offset if tool.camera_offset > 0 else min_camera_offset(tool, cam) + tool.camera_offset_margin


def view_half_extent(height: float, cam: CameraConfig) -> tuple[float, float]:
    """Half-width (x) and half-height (y) in metres of the board area seen from `height`."""
    return (height * math.tan(math.radians(cam.hfov_deg) / 2),
            height * math.tan(math.radians(vfov_deg(cam)) / 2))


def socket_rects(board: BoardConfig) -> np.ndarray:
    """Socket openings in SOCKETS order as f64[4, 4] rows (cx, cy, sx, sy), world metres."""
    out = np.zeros((len(SOCKETS), 4))
    for s in board.sockets:
        out[SOCKETS.index(s.kind)] = (s.x, s.y, s.size[0], s.size[1])
    return out


def mm(x: float) -> float:
    """Decimal millimetres to metres, correctly rounded (25.0 -> 0.025 exactly as the literal 0.025)."""
    return float(f"{x!r}e-3")


def arm_camera(rig: RigConfig) -> CameraConfig:
    """The camera as the arm builder needs it: sensor size, horizontal FoV of the pinhole, home height."""
    c = rig.camera
    return CameraConfig(width=c.width, height=c.height,
                             hfov_deg=math.degrees(2 * math.atan(c.width / 2 / c.focal_px)),
                             home_height=mm(c.home_height_mm))


def arm_board(scene: SceneConfig) -> BoardConfig:
    """The board as collision geometry: plate, and each socket's opening with its rim, world metres."""
    b = scene.board
    if b.yaw_deg or any(s.rotation_deg for s in scene.sockets):
        raise ValueError("scene.board.yaw_deg and scene.sockets[].rotation_deg must be 0 for the robot: "
                         "its board and socket rims are axis-aligned")
    sockets = tuple(SocketConfig(s.kind, mm(b.x_mm + s.x_mm), mm(b.y_mm + s.y_mm),
                                      tuple(mm(v) for v in socket_opening_mm(s.kind)))
                    for s in scene.sockets)
    return BoardConfig(size=(mm(b.width_mm), mm(b.height_mm)), centre=(mm(b.x_mm), mm(b.y_mm)),
                            thickness=mm(b.thickness_mm), rim_width=mm(b.rim_width_mm),
                            rim_height=mm(b.rim_height_mm), sockets=sockets)


def check_config(arm: ArmConfig, tool: ToolConfig, cam: CameraConfig, board: BoardConfig,
                 home: HomeConfig) -> None:
    """Raise ValueError naming the bad value if the geometry configs are inconsistent."""
    for name, v in (("arm.link_masses", arm.link_masses), ("arm.link_radii", arm.link_radii),
                    ("arm.joint_limits_deg", arm.joint_limits_deg), ("arm.torque_limits", arm.torque_limits)):
        if len(v) != N_JOINTS:
            raise ValueError(f"{name} must have {N_JOINTS} values, got {len(v)}")
    kinds = [s.kind for s in board.sockets]
    if sorted(kinds) != sorted(SOCKETS):
        raise ValueError(f"board.sockets must hold each of {', '.join(SOCKETS)} exactly once, got {kinds}")
    if home.q_deg and len(home.q_deg) != N_JOINTS:
        raise ValueError(f"home.q_deg must be empty or have {N_JOINTS} values, got {len(home.q_deg)}")
    if tool.camera_offset > 0 and tool.camera_offset < min_camera_offset(tool, cam):
        raise ValueError(f"tool.camera_offset = {tool.camera_offset} m lets the peg into the view; "
                         f"the minimum is {min_camera_offset(tool, cam):.4f} m (or set 0 for auto)")
    h = cam.home_height
    if tip_depth(tool) - tool.lens_depth >= h:
        raise ValueError(f"the plug tip would be {tip_depth(tool) - tool.lens_depth:.3f} m below the lens "
                         f"but the lens is only {h:.3f} m above the board at home; shorten the peg "
                         "or raise camera.home_height")
    if abs(arm.locked_joint_deg) > arm.joint_limits_deg[LOCKED_JOINT]:
        raise ValueError(f"arm.locked_joint_deg = {arm.locked_joint_deg} is outside the joint-3 limit")


# ------------------------------------------------------------------------------------------- XML
def _f(*v: float) -> str:
    return " ".join(f"{x:.6g}" for x in v)


def _joint_offsets(arm: ArmConfig) -> list[float]:
    """Body offsets along the chain: base->J1, J1->J2, J2->J3, J3->J4, J4->J5, J5->J6, J6->J7, J7->flange.

    The J1/J3/J5/J7 sub-offsets follow the data sheet drawing (0.1575, 0.2045, 0.1845, 0.081 m),
    scaled with the configured J-to-J distances so base->J2 etc. always hold exactly.
    """
    a = arm.d_base_j2 * 0.1575 / 0.36
    b = arm.d_j2_j4 * 0.2045 / 0.42
    c = arm.d_j4_j6 * 0.1845 / 0.40
    e = arm.d_j6_flange * 0.081 / 0.126
    return [a, arm.d_base_j2 - a, b, arm.d_j2_j4 - b, c, arm.d_j4_j6 - c, e, arm.d_j6_flange - e]


_AXES = ("0 0 1", "0 1 0", "0 0 1", "0 -1 0", "0 0 1", "0 1 0", "0 0 1")


def plug_footprint(tool: ToolConfig) -> tuple[float, float]:
    """The plug's section (m) along world x, y at the home orientation (peg body x = world -x, y = world y)."""
    return tool.plug_size[1], tool.plug_size[0]


def board_holes(board: BoardConfig, tool: ToolConfig, ins: InsertionConfig) -> np.ndarray:
    """The socket holes (cx, cy, sx, sy) f64[4, 4], world m, SOCKETS order; ValueError if they overlap."""
    holes = hole_rects(socket_rects(board), plug_footprint(tool), ins)
    check_holes(holes, board.size, board.centre, ins)
    return holes


def _holed_board(board: BoardConfig, tool: ToolConfig, ins: InsertionConfig) -> list[str]:
    """Collision top with the socket holes: boxes from z = -depth to 0 around them, a floor plane at -depth."""
    holes = board_holes(board, tool, ins)
    hz = ins.depth / 2
    fr = f'friction="{ins.friction:.6g} 0.005 0.0001"'
    out = [f'    <geom name="hole_floor" type="plane" pos="{_f(*board.centre, -ins.depth)}" '
           f'size="{_f(ins.table_half, ins.table_half, 0.01)}" contype="0" conaffinity="1" group="3" {fr} rgba="0 0 0 0"/>']
    for k, (x0, x1, y0, y1) in enumerate(slab_boxes(holes, board.centre, ins.table_half)):
        out.append(f'    <geom name="top_{k}" type="box" pos="{_f((x0 + x1) / 2, (y0 + y1) / 2, -hz)}" '
                   f'size="{_f((x1 - x0) / 2, (y1 - y0) / 2, hz)}" contype="0" conaffinity="1" group="3" {fr} '
                   f'rgba="0 0 0 0"/>')
    return out


def build_xml(arm: ArmConfig, tool: ToolConfig, cam: CameraConfig, board: BoardConfig,
              phys: PhysicsConfig, kp: tuple[float, ...], kv: tuple[float, ...],
              ins: InsertionConfig = InsertionConfig()) -> str:
    """The MJCF model as a string.

    Joint actuators are affine PD servos `tau = kp*ctrl - kp*q - kv*qdot` (the damping term is
    integrated implicitly with `implicitfast`), clipped to the data-sheet torque limits; the
    controller feeds gravity compensation and velocity feed-forward through `ctrl`. Joint 3 is
    held by an equality constraint at `arm.locked_joint_deg`. Only the peg and plug collide, and
    only with the board plane and the socket rims; with `ins.enabled` the plane gives way to a top
    of boxes with the socket holes cut out (`_holed_board`) and the rims surround the holes.
    """
    check_config(arm, tool, cam, board, HomeConfig())
    offs = _joint_offsets(arm)
    d = camera_offset(tool, cam)
    body_xml = []
    indent = "    "
    # link bodies (chain along local +z in the zero pose)
    for i in range(N_JOINTS):
        lim = math.radians(arm.joint_limits_deg[i])
        seg = offs[i + 1]
        pad = indent * (i + 2)
        body_xml.append(
            f'{pad}<body name="link{i + 1}" pos="0 0 {offs[i]:.6g}">\n'
            f'{pad}  <joint name="j{i + 1}" axis="{_AXES[i]}" range="{-lim:.6g} {lim:.6g}"/>\n'
            f'{pad}  <geom name="link{i + 1}_geom" type="capsule" fromto="0 0 0 0 0 {seg:.6g}" '
            f'size="{arm.link_radii[i]:.6g}" mass="{arm.link_masses[i]:.6g}" contype="0" conaffinity="0" '
            f'rgba="0.9 0.5 0.1 1"/>')
    # tool on link7: flange site, plate, FT housing, camera; child body: peg (behind the FT sensor)
    pad = indent * (N_JOINTS + 2)
    fz = offs[-1]
    pt = tool.plate_thickness
    ft0 = fz + pt
    peg0 = ft0 + tool.ft_thickness
    hx, hy, hz = (s / 2 for s in tool.camera_housing)
    lens = fz + tool.lens_depth
    px, py, pz = (s / 2 for s in tool.plug_size)
    pf = f' friction="{ins.friction:.6g} 0.005 0.0001"' if ins.enabled else ""
    # home flange frame is Ry(pi) in world: flange +y = world +y; the camera site frame is rotated by
    # pi about y from the flange so at home it is aligned with the world (looks along world -z).
    body_xml.append(
        f'{pad}<site name="flange" pos="0 0 {fz:.6g}" size="0.005"/>\n'
        f'{pad}<geom name="plate" type="cylinder" pos="0 0 {fz + pt / 2:.6g}" '
        f'size="{max(d + hy, tool.ft_radius):.6g} {max(pt / 2, 1e-4):.6g}" mass="0.05" contype="0" conaffinity="0" rgba="0.6 0.6 0.6 1"/>\n'
        f'{pad}<geom name="ft_housing" type="cylinder" pos="0 0 {ft0 + tool.ft_thickness / 2:.6g}" '
        f'size="{tool.ft_radius:.6g} {tool.ft_thickness / 2:.6g}" mass="{tool.ft_mass:.6g}" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1"/>\n'
        f'{pad}<body name="camera" pos="0 {d:.6g} {lens:.6g}" euler="0 3.14159265358979 0">\n'
        f'{pad}  <geom name="camera_housing" type="box" pos="0 0 {hz:.6g}" size="{_f(hx, hy, hz)}" '
        f'mass="{max(tool.camera_mass, 1e-4):.6g}" contype="0" conaffinity="0" rgba="0.1 0.1 0.3 1"/>\n'
        f'{pad}  <site name="camera" size="0.003"/>\n'
        f'{pad}  <camera name="dvs" fovy="{vfov_deg(cam):.6g}" resolution="{cam.width} {cam.height}"/>\n'
        f'{pad}</body>\n'
        f'{pad}<body name="peg" pos="0 0 {peg0:.6g}">\n'
        f'{pad}  <site name="ft" size="0.004"/>\n'
        f'{pad}  <geom name="peg_shaft" type="capsule" fromto="0 0 {tool.peg_radius:.6g} 0 0 {tool.peg_length:.6g}" '
        f'size="{tool.peg_radius:.6g}" mass="{tool.peg_mass:.6g}" contype="1" conaffinity="0"{pf} rgba="0.8 0.8 0.8 1"/>\n'
        f'{pad}  <geom name="plug" type="box" pos="0 0 {tool.peg_length + pz:.6g}" size="{_f(py, px, pz)}" '
        f'mass="{max(tool.plug_mass, 1e-4):.6g}" contype="1" conaffinity="0"{pf} rgba="0.3 0.6 0.9 1"/>\n'
        f'{pad}  <site name="tip" pos="0 0 {tool.peg_length + tool.plug_size[2]:.6g}" size="0.002"/>\n'
        f'{pad}</body>')
    for i in reversed(range(N_JOINTS)):
        body_xml.append(indent * (i + 2) + "</body>")
    # Note on the plug box: in the peg body frame x maps to world -x at home, y to world y; its
    # size along y (camera-offset axis) is plug_size[0] (11.7 mm), along x plug_size[1] (13.8 mm).

    # board: a plane for collision (acts as the table too), a visual plate, rims per socket
    bx, by = board.size
    cx, cy = board.centre
    rims = []
    rw, rh = board.rim_width, board.rim_height
    holes = board_holes(board, tool, ins) if ins.enabled else None
    for s in board.sockets:
        w, h = holes[SOCKETS.index(s.kind), 2:] if ins.enabled else s.size
        # perimeter: four capsules along the opening's (or hole's) edges, centred in the board plane so
        # they stand rim_height proud of it (capsules keep MJX collision cheap: no box-box pairs)
        r = rh
        a, b = w / 2 + rw / 2, h / 2 + rw / 2
        segs = [((-a, b), (a, b)), ((-a, -b), (a, -b)), ((-a, -b), (-a, b)), ((a, -b), (a, b))]
        for k, ((x0, y0), (x1, y1)) in enumerate(segs):
            rims.append(f'    <geom name="rim_{s.kind}_{k}" type="capsule" '
                        f'fromto="{_f(s.x + x0, s.y + y0, 0, s.x + x1, s.y + y1, 0)}" size="{r:.6g}" '
                        f'contype="0" conaffinity="1" rgba="1 1 1 1"/>')
        rims.append(f'    <geom name="hole_{s.kind}" type="box" pos="{_f(s.x, s.y, 1e-4)}" '
                    f'size="{_f(w / 2, h / 2, 1e-4)}" contype="0" conaffinity="0" rgba="0.05 0.05 0.05 1"/>')
    top = "\n".join(_holed_board(board, tool, ins)) if ins.enabled else (
        f'    <geom name="board_plane" type="plane" pos="{_f(cx, cy, 0)}" size="{_f(bx / 2, by / 2, 0.01)}"\n'
        f'          contype="0" conaffinity="1" group="3" rgba="0 0 0 0"/>')
    lims = "\n".join(
        f'    <general name="a{i + 1}" joint="j{i + 1}" gainprm="{kp[i]:.6g}" '
        f'biastype="affine" biasprm="0 {-kp[i]:.6g} {-kv[i]:.6g}" forcelimited="true" '
        f'forcerange="{-arm.torque_limits[i]:.6g} {arm.torque_limits[i]:.6g}"/>' for i in range(N_JOINTS))
    q3 = math.radians(arm.locked_joint_deg)
    return f"""<mujoco model="iiwa14_peg_socketboard">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{phys.timestep:.6g}" integrator="{phys.integrator}" iterations="{phys.iterations}"
          ls_iterations="{phys.ls_iterations}">
    <flag contact="{'enable' if phys.contacts else 'disable'}"/>
  </option>
  <default>
    <joint armature="{arm.armature:.6g}" damping="{arm.damping:.6g}" limited="true"/>
    <geom friction="{phys.friction:.6g} 0.005 0.0001" condim="3"/>
  </default>
  <worldbody>
    <light pos="0 0 1.5" dir="0 0 -1"/>
{top}
    <geom name="board_plate" type="box" pos="{_f(cx, cy, -board.thickness / 2)}"
          size="{_f(bx / 2, by / 2, board.thickness / 2)}" contype="0" conaffinity="0" rgba="0.5 0.5 0.5 1"/>
{chr(10).join(rims)}
    <body name="link0" pos="{_f(*arm.base_pos)}">
      <geom name="link0_geom" type="capsule" fromto="0 0 0 0 0 {offs[0]:.6g}" size="0.07" mass="5"
            contype="0" conaffinity="0" rgba="0.3 0.3 0.3 1"/>
{chr(10).join(body_xml)}
    </body>
  </worldbody>
  <equality>
    <joint name="lock_j3" joint1="j3" polycoef="{q3:.8g} 0 0 0 0" solref="0.004 1"/>
  </equality>
  <actuator>
{lims}
  </actuator>
  <sensor>
    <force name="ft_force" site="ft"/>
    <torque name="ft_torque" site="ft"/>
  </sensor>
</mujoco>
"""
