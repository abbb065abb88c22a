"""Pick and place a cube in the simulator, by contact physics.

The sequence, every move planned and validated before it runs: open the gripper; a joint move
above the cube (:data:`HOVER` m up, the tool pointing down); a straight line down to
:func:`grasp_height` above the table; close the gripper (the fingers stop on the cube's faces and
squeeze it); a line up; a joint move above the goal; a line down; open; a line up. Success is
judged by MuJoCo's own position of the cube.

Every move is checked for collisions with the cube in the scene (:mod:`robokin.scene`): an
obstacle on the table until the fingers close on it, then carried by the tool, then an obstacle
again where it was set down. Two contacts are allowed, and the report says so
(:data:`ALLOWED`): the fingers with the cube while they grip it (a gripper closing is never
refused), and the cube with the table as it is lifted off and set down.

The task drives a simulator backend whose scene is :func:`robokin.tasks.scene.pick_place_mjcf`;
:meth:`robokin.Arm.pick_and_place` runs it on a connected arm:

>>> import robokin
>>> with robokin.connect("sim", scene="pick-place") as arm:     # doctest: +SKIP
...     report = arm.pick_and_place((0.2, 0.1), (0.2, -0.1))
...     report.error < 0.01
True
"""

from __future__ import annotations

import math
import threading
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from robokin import extras, validate
from robokin import gripper as gripper_
from robokin.backends.base import Backend, Progress
from robokin.errors import BackendError, CollisionError, InputError, JointLimitError, UnreachableError
from robokin.geometry import Array, invert_transform, transform_from
from robokin.model import Robot
from robokin.motion.plan import plan_joints, plan_pose_move
from robokin.scene import TABLE
from robokin.shapes import FINGER_LEFT, FINGER_RIGHT, TOOL, Shape, box
from robokin.tasks.scene import CUBE, CUBE_HALF

if TYPE_CHECKING:
    from robokin.backends.sim import SimBackend

#: the tool point's height above the table while carrying (m)
HOVER = 0.08
#: the tool point's least height above the table when gripping (m): the cube's middle; higher when
#: the fingertips reach past the tool point (:func:`grasp_height`)
GRASP = CUBE_HALF
#: what the collision check lets touch during the task
ALLOWED = "the fingers with the cube while gripping it; the cube with the table as it is lifted and set down"
#: the tool pitch throughout: pointing down
PITCH = math.pi / 2.0
#: a placed cube within this distance (m) of the goal counts as a success
TOLERANCE = 0.01


class PickPlaceReport(NamedTuple):
    """What happened.

    Attributes
    ----------
    start, goal : (3,) arrays
        The cube's centre before, and where it was asked to go (m).
    end : (3,) array
        The cube's centre at the end, by MuJoCo (m).
    error : float
        Horizontal distance (m) of ``end`` from the goal.
    lifted : float
        How high (m) above its start the cube was while carried.
    held : float
        The gripper's position (m) while it held the cube (the fingers stop on the cube).
    success : bool
        ``error`` within :data:`TOLERANCE` and the cube resting on the table.
    allowed : str
        The contacts the collision check allowed (:data:`ALLOWED`).
    """

    start: Array
    goal: Array
    end: Array
    error: float
    lifted: float
    held: float
    success: bool
    allowed: str = ALLOWED


def _sim(backend: Backend) -> SimBackend:
    """``backend`` when it is the simulator with the cube of the pick-place scene."""
    from robokin.backends.sim import SimBackend

    if isinstance(backend, SimBackend) and backend.scene is not None:
        try:
            backend.model.joint(CUBE)
        except KeyError:
            pass
        else:
            return backend
    raise BackendError("pick and place runs in the simulator's pick-place scene: connect('sim', scene='pick-place')")


def cube_position(backend: Backend) -> Array:
    """``(3,)`` the cube's centre by MuJoCo (m)."""
    sim = _sim(backend)
    adr = sim.model.joint(CUBE).qposadr[0]
    out: Array = sim.data.qpos[adr : adr + 3].copy()
    return out


def _fingers_touch_cube(backend: Backend) -> bool:
    """Whether both fingers touch the cube (MuJoCo's contacts): the fingers closed on it. A finger
    stopped short of closing is not enough: one pressed on the table stops as well."""
    sim = _sim(backend)
    m, d = sim.model, sim.data
    cube = m.body(CUBE).id
    touching = set()
    for c in d.contact[: d.ncon]:
        bodies = {int(m.geom_bodyid[c.geom1]), int(m.geom_bodyid[c.geom2])}
        if cube in bodies:
            touching |= {m.body(b).name for b in bodies}
    return FINGER_LEFT in touching and FINGER_RIGHT in touching


def place_cube(backend: Backend, xy: object) -> Array:
    """Put the cube at rest on the table at ``xy`` (m), turned to face joint 1's axis; returns
    its centre."""
    sim = _sim(backend)
    x, y = (float(v) for v in validate.finite_array(xy, "the cube's position").reshape(2))
    m, d = sim.model, sim.data
    axis = sim.robot.chain.joints[0].origin[:3, 3]
    yaw = math.atan2(y - axis[1], x - axis[0])
    adr = m.joint(CUBE).qposadr[0]
    vadr = m.joint(CUBE).dofadr[0]
    d.qpos[adr : adr + 7] = [x, y, CUBE_HALF, math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
    d.qvel[vadr : vadr + 6] = 0.0
    extras.require("mujoco", "the pick-and-place demo", "sim").mj_forward(m, d)
    return cube_position(sim)


def grasp_height(robot: Robot, at: object | None = None) -> float:
    """How high (m) the tool point is sent when gripping: :data:`GRASP`, or higher so that the
    fingertips (the finger shapes' ends past the tool point, along the tool's x axis: down) stay
    a millimetre outside the clearance margin above the table. For the OMX the blades reach
    20.7 mm past the tool point, so 26.7 mm with the default 5 mm margin.

    Given the place ``at`` (x, y; m), the height is raised by what the servos' sag under gravity
    lowers the tool there (:func:`sag_drop`): a sagging arm sent to the bare height would press its
    fingertips into the table."""
    from robokin.collision.pairs import bounding_box

    fingers = [s for s in robot.collision.shapes if s.link in (FINGER_LEFT, FINGER_RIGHT)]
    height = GRASP
    if fingers:
        half = bounding_box(np.array([s.kind for s in fingers]), np.array([s.half for s in fingers]))
        # the finger frames keep the tool's x axis (Rx(pi) for the right one), so x extents carry over
        tips = max(float(s.pose[0, 3] + np.abs(s.pose[0, :3]) @ h) for s, h in zip(fingers, half, strict=True))
        height = max(GRASP, tips + robot.world.margin + 0.001)
    if at is None:
        return height
    x, y = _xy(at, "the grasp place")
    return height + sag_drop(robot, [x, y, height])


def sag_drop(robot: Robot, xyz: list[float]) -> float:
    """How far (m) the servos' sag under gravity (:func:`robokin.motion.torque.predicted_sag`)
    lowers the tool sent to ``xyz`` pointing down; 0 where it cannot go or does not sag."""
    from robokin.motion.torque import predicted_sag, predicted_tool_drop

    q = robot.ik(xyz, PITCH, near=robot.pose("home")).best
    if q is None:
        return 0.0
    return max(0.0, predicted_tool_drop(robot, q, np.nan_to_num(predicted_sag(robot, q))))


def _cube_at(backend: Backend, carried_by: Array | None = None) -> Shape:
    """The cube where MuJoCo has it, as a collision shape: on the table (in the world), or, given
    ``T_world_tool``, carried by the tool."""
    sim = _sim(backend)
    adr = sim.model.joint(CUBE).qposadr[0]
    w, x, y, z = (float(v) for v in sim.data.qpos[adr + 3 : adr + 7])
    R = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    T = transform_from(R, sim.data.qpos[adr : adr + 3])
    side = 2.0 * CUBE_HALF
    if carried_by is None:
        return box((side, side, side), T, name=CUBE, source="the pick-and-place cube")
    return box(
        (side, side, side), invert_transform(carried_by) @ T, link=TOOL, name=CUBE, source="the pick-and-place cube"
    )


def _xy(value: object, what: str) -> Array:
    a = validate.finite_array(value, what)
    if a.shape != (2,):
        raise InputError(f"{what} is two numbers (x, y) in metres, got {a.size}")
    return a


def _m(x: float) -> str:
    """Metres for a message: millimetre digits, or 4 significant ones for an absurd value."""
    return f"{x:.3f}" if abs(x) < 1e6 else f"{x:.4g}"


def pick_and_place(
    backend: Backend,
    source: object,
    target: object,
    *,
    home: bool = True,
    progress: Progress | None = None,
    cancel: threading.Event | None = None,
) -> PickPlaceReport:
    """Move the cube from ``source`` to ``target`` (x, y on the table, m) with ``backend`` (the
    simulator in the pick-place scene); see the module. ``progress`` and ``cancel`` are given to
    every move (:meth:`robokin.backends.base.Backend.execute`).

    Every Cartesian point of the task (above, at and below both places) is checked reachable
    before anything moves; then the arm goes home (if it is elsewhere) and the cube is put at
    ``source``. Raises
    :class:`~robokin.UnreachableError` / :class:`~robokin.JointLimitError` for a place the arm
    cannot reach, and :class:`~robokin.RobokinError` when the cube slips.
    """
    a, b = _xy(source, "--from"), _xy(target, "--to")
    robot = backend.robot
    grasp_a, grasp_b = (grasp_height(robot, xy if backend.sags else None) for xy in (a, b))

    def move(xyz: list[float], *, line: bool = False) -> None:
        try:
            plan = plan_pose_move(
                backend.robot, backend.commanded_joints(), xyz, PITCH, line=line, opening=backend.gripper_opening()
            )
        except CollisionError:
            if line:
                raise
            # the straight joint move would sweep through something (the cube): go by home, above it all
            home = plan_joints(
                backend.robot, backend.commanded_joints(), robot.pose("home"), opening=backend.gripper_opening()
            )
            backend.execute(home.trajectory, progress=progress, cancel=cancel)
            plan = plan_pose_move(
                backend.robot, backend.commanded_joints(), xyz, PITCH, line=line, opening=backend.gripper_opening()
            )
        backend.execute(plan.trajectory, progress=progress, cancel=cancel)

    def grip(value: str) -> float:  # the joint value (m of finger travel), not the width
        return backend.gripper(gripper_.target(robot, value))

    for where, (x, y), grasp in (("--from", a, grasp_a), ("--to", b, grasp_b)):
        for z in (HOVER, grasp):
            try:
                robot.ik([x, y, z], PITCH, near=robot.pose("home")).require()
            except (UnreachableError, JointLimitError) as e:
                raise type(e)(f"the cube cannot be reached at {where} ({_m(x)}, {_m(y)}) m: {e}") from None
    world = robot.world.without(CUBE)
    if float(np.abs(backend.commanded_joints() - robot.pose("home")).max()) > 1e-3:
        # start from home, above where the cube will be (it appears at its place, not in the arm's way)
        with backend.world(world):
            plan = plan_joints(
                backend.robot, backend.commanded_joints(), robot.pose("home"), opening=backend.gripper_opening()
            )
            backend.execute(plan.trajectory, progress=progress, cancel=cancel)
    start = place_cube(backend, a)
    with backend.world(world.with_obstacles(_cube_at(backend))):
        grip("open")
        move([a[0], a[1], HOVER])
        move([a[0], a[1], grasp_a], line=True)
        held = grip("close")
    if not _fingers_touch_cube(backend):
        raise BackendError("the gripper closed on nothing: the cube was not between the fingers")
    carried = _cube_at(backend, carried_by=backend.tool_pose())
    with backend.world(world.with_obstacles(carried).allowing([(CUBE, TABLE)])):
        move([a[0], a[1], HOVER], line=True)
    lifted = float(cube_position(backend)[2] - start[2])
    with backend.world(world.with_obstacles(carried)):
        move([b[0], b[1], HOVER])
    with backend.world(world.with_obstacles(carried).allowing([(CUBE, TABLE)])):
        move([b[0], b[1], grasp_b + 0.001], line=True)
    with backend.world(world.with_obstacles(_cube_at(backend))):
        grip("open")
        move([b[0], b[1], HOVER], line=True)
        if home:
            plan = plan_joints(
                backend.robot, backend.commanded_joints(), robot.pose("home"), opening=backend.gripper_opening()
            )
            backend.execute(plan.trajectory, progress=progress, cancel=cancel)
    end = cube_position(backend)
    goal = np.array([b[0], b[1], CUBE_HALF])
    error = float(np.linalg.norm(end[:2] - goal[:2]))
    resting = abs(float(end[2]) - CUBE_HALF) < 0.003
    return PickPlaceReport(start, goal, end, error, lifted, held, error <= TOLERANCE and resting)
