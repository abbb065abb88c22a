"""What the commands that drive an arm print: a move's outcome and the arm's state, as text
(joints in rad or degrees, positions in m or mm) and as JSON (always metres and radians), and, in
the shell's verbose mode, the plan behind a move."""

from __future__ import annotations

import argparse
import math
from typing import TYPE_CHECKING, Any, NamedTuple

from robokin.cli import output

if TYPE_CHECKING:
    from robokin.backends.base import Backend, Execution
    from robokin.cli.session import Session
    from robokin.geometry import Array
    from robokin.model import Robot
    from robokin.motion.plan import MotionPlan


def shown_q(q: Array | list[float], deg: bool) -> str:
    """Joint values as :func:`output.fmt_q` prints them, without "-0.0000" for tiny values."""
    if deg:
        return output.fmt_q([math.radians(round(math.degrees(float(v)), 3) + 0.0) for v in q], True)
    return output.fmt_q([round(float(v), 4) + 0.0 for v in q], False)


def degrees(rad: float, digits: int = 2) -> str:
    return f"{round(math.degrees(rad), digits) + 0.0:.{digits}f}°"


def pose_errors(plan: MotionPlan, end: Array) -> tuple[float, float]:
    """Position (m) and rotation (rad) between the planned tool pose and ``end``."""
    import numpy as np

    dp = float(np.linalg.norm(end[:3, 3] - plan.target[:3, 3]))
    cos = (float(np.trace(plan.target[:3, :3].T @ end[:3, :3])) - 1.0) / 2.0
    return dp, math.acos(min(1.0, max(-1.0, cos)))


class Sag(NamedTuple):
    """Where the arm is predicted to settle at rest about a goal (:func:`predicted_sag`)."""

    #: (n,) rad or m from the goal: :func:`robokin.motion.torque.predicted_sag`
    dq: Array
    #: m the tool point ends lower than at the goal (negative: higher)
    drop: float
    #: kg at the tool (the robot's payload)
    payload: float
    #: every servo without an integral term (P-only control: the sag stays)
    p_only: bool


def predicted_sag(robot: Robot, q: Array) -> Sag | None:
    """The steady-state sag at ``q`` the servos' stiffness gives under gravity and the payload, and
    how much lower the tool ends; None when some joint has no known servo, the arm's masses are
    unknown (no inertials, no payload) or a servo has no gains (it would not hold at all)."""
    import numpy as np

    from robokin.motion import torque

    if any(s is None for s in robot.servos) or (not robot.inertials and robot.payload == 0.0):
        return None
    goal = np.asarray(q, dtype=float)
    dq = torque.predicted_sag(robot, goal)
    if not np.all(np.isfinite(dq)):
        return None
    drop = torque.predicted_tool_drop(robot, goal, dq)
    p_only = all(s is not None and s.i_gain == 0 for s in robot.servos)
    return Sag(dq, drop, robot.payload, p_only)


def sag_text(sag: Sag, deg: bool) -> str:
    """ "predicted sag  (0.00°, 1.37°, 1.09°, 0.20°) under gravity ...; the tool about 11.8 mm lower":
    the joints as the joints line shows them (degrees with ``deg``, else radians)."""
    if deg:
        q = "(" + ", ".join(f"{round(math.degrees(float(v)), 2) + 0.0:.2f}°" for v in sag.dq) + ")"
    else:
        q = "(" + ", ".join(f"{round(float(v), 4) + 0.0:.4f}" for v in sag.dq) + ") rad"
    load = f" and the {sag.payload:g} kg payload" if sag.payload > 0.0 else ""
    how = (
        "the servos' P-gain stiffness, no integral term"
        if sag.p_only
        else "the servos' P-gain stiffness; a joint with an integral term settles on its goal"
    )
    mm = round(abs(sag.drop) * 1000.0, 1) + 0.0
    way = "lower" if sag.drop >= 0.0 or mm == 0.0 else "higher"
    return f"predicted sag  {q} under gravity{load} ({how}); the tool about {mm:.1f} mm {way}"


def sag_json(sag: Sag | None) -> dict[str, Any]:
    """``predicted_sag`` (rad or m per joint) and ``predicted_tool_drop`` (m), None when unknown."""
    if sag is None:
        return {"predicted_sag": None, "predicted_tool_drop": None}
    return {"predicted_sag": [float(v) + 0.0 for v in sag.dq], "predicted_tool_drop": sag.drop}


def move_json(
    robot: Robot,
    backend: Backend,
    plan: MotionPlan,
    result: Execution,
    end: Array,
    target: tuple[list[float], float] | None,
    sag: Sag | None = None,
) -> dict[str, Any]:
    dp, dr = pose_errors(plan, end)
    return {
        "robot": robot.name,
        "backend": backend.name,
        "kind": plan.kind,
        "completed": result.completed,
        "duration": plan.trajectory.duration,
        "target": None if target is None else {"position": target[0], "pitch": target[1]},
        "goal": [float(v) for v in plan.goal],
        "q": [float(v) for v in result.q],
        "position": [output.clean(float(v)) for v in end[:3, 3]],
        "T": [[output.clean(float(v)) for v in row] for row in end],
        "tool_pose_source": backend.tool_pose_source,
        "error": {"position": dp, "rotation": dr},
        "real_time_factor": result.real_time_factor,
        **sag_json(sag),
    }


def print_move(
    robot: Robot,
    backend: Backend,
    plan: MotionPlan,
    result: Execution,
    end: Array,
    deg: bool,
    mm: bool = False,
    sag: Sag | None = None,
) -> None:
    dp, dr = pose_errors(plan, end)
    if not result.completed:
        print(f"stopped after {result.motion_time:.2f} s of {plan.trajectory.duration:.2f} s")
    print(f"tool at   {output.fmt_xyz(end[:3, 3], mm)}   ({backend.tool_pose_source})")
    if result.completed:
        where = output.fmt_xyz(plan.target[:3, 3], mm)
        print(f"target    {where}   error {dp * 1000:.3f} mm, {math.degrees(dr):.3f}°")
    pitch = f", pitch {degrees(float(robot.pitch(result.q)))}" if robot.has_closed_form else ""
    print(f"joints    {shown_q(result.q, deg)}{pitch}")
    if sag is not None:
        print(sag_text(sag, deg))
    if backend.name == "sim" and result.motion_time > 0:
        rtf = result.real_time_factor
        print(f"simulated {result.motion_time:.2f} s in {result.wall_time:.3f} s ({rtf:.0f}x real time)")


def show_plan(robot: Robot, plan: MotionPlan, target: tuple[list[float], float] | None, deg: bool) -> None:
    """Verbose: every IK branch of the target and each transform of the chain at the goal."""
    import numpy as np

    from robokin.cli.kinematics import print_ik
    from robokin.geometry import invert_transform

    if plan.ik is not None and target is not None:
        x, y, z = target[0]
        print_ik(robot, plan.ik, (x, y, z), target[1], argparse.Namespace(all=True, deg=deg))
    frames = robot.fk_frames(plan.goal)
    con = output.console()
    names = ["base", *robot.joint_names, robot.chain.tool_name]
    for i in range(1, len(frames)):
        T = invert_transform(frames[i - 1]) @ frames[i]
        con.print(output.matrix_table(np.asarray(T), f"T_{names[i - 1]}_{names[i]}"))
    con.print(output.matrix_table(frames[-1], f"T_world_{robot.chain.tool_name}"))


#: the servos' goal is shown beside the measured joints when one differs by more than this (rad)
HOLDING_SHOWN = 1e-4


def state_dict(session: Session) -> dict[str, Any]:
    """Where the arm is, as JSON-ready data (metres and radians). The gripper is given twice:
    ``gripper_width``, the opening between the fingers (0 = closed), and ``gripper_joint``, the
    gripper joint's value (each finger's travel, the robot file's ``[gripper]`` range); both None
    for a robot without a gripper. ``holding`` is where the servos hold the joints (the next move
    starts there; under gravity the arm rests short of it, see
    :meth:`robokin.backends.base.Backend.commanded_joints`)."""
    from robokin import gripper

    backend = session.backend()
    robot = session.robot
    q = backend.read_joints()
    held = backend.commanded_joints()
    T = backend.tool_pose()
    g = backend.read_gripper()
    path = getattr(backend, "path", None)  # where a simulator keeps its state
    return {
        "robot": robot.name,
        "backend": backend.name,
        "q": [float(v) for v in q],
        "holding": [float(v) for v in held],
        "position": [output.clean(float(v)) for v in T[:3, 3]],
        "pitch": float(robot.pitch(q)) if robot.has_closed_form else None,
        "T": [[output.clean(float(v)) for v in row] for row in T],
        "tool_pose_source": backend.tool_pose_source,
        "gripper_width": None if g is None or robot.gripper is None else gripper.width(robot.gripper, g),
        "gripper_joint": g,
        "state_file": None if path is None else str(path),
    }


def gripper_text(robot: Robot, width: float, joint: float) -> str:
    """ "29.00 mm open (gripper_left_joint at 19.00 mm)": the opening, then the joint it comes from."""
    name = robot.gripper.joint if robot.gripper is not None else "gripper joint"
    state = "closed" if abs(width) < 5e-5 else "open"
    return f"{round(width * 1000, 2) + 0.0:.2f} mm {state} ({name} at {round(joint * 1000, 2) + 0.0:.2f} mm)"


def print_state(data: dict[str, Any], deg: bool, robot: Robot | None = None, mm: bool = False) -> None:
    print(f"{data['robot']} on {data['backend']}")
    print(f"joints    {shown_q(data['q'], deg)}")
    if max(abs(a - b) for a, b in zip(data["holding"], data["q"], strict=True)) > HOLDING_SHOWN:
        print(f"holding   {shown_q(data['holding'], deg)} (the servos' goal; under its weight the arm rests off it)")
    print(f"tool at   {output.fmt_xyz(data['position'], mm)}   ({data['tool_pose_source']})")
    if data["pitch"] is not None:
        print(f"pitch     {degrees(data['pitch'])} (+90° = pointing down)")
    if data["gripper_width"] is not None and robot is not None:
        print(f"gripper   {gripper_text(robot, data['gripper_width'], data['gripper_joint'])}")
    if data["state_file"] is not None:
        print(f"kept in   {data['state_file']} (robokin sim reset starts over)")
