"""The torque check of a motion, and the sag of an arm at rest (pure NumPy).

A joint's servo can give, at speed ``w``, the torque of its torque-speed line (:class:`robokin.model.Servo`):
``stall_torque - back_emf * w`` in the direction it turns (driving), ``stall_torque + back_emf * |w|``
against it (braking), never below 0. :func:`check_torque` asks, at every sample of a trajectory,
for the torque each joint needs (:func:`robokin.dynamics.inverse_dynamics` with the robot's
payload and the rotors' armature, plus the servo's Coulomb friction and damping while it moves)
and refuses the motion with a :class:`~robokin.errors.TorqueError` when it is more than
:data:`TORQUE_MARGIN` of what the servo has there. Joints without a known servo are not checked.

The accelerations are the trajectory's velocities differentiated in time (second-order central
differences, :func:`numpy.gradient`): the planners sample positions and velocities from their time
scaling, so this is the scaling's own acceleration to O(dt^2) where it is smooth.

:func:`predicted_sag` is where the arm settles under gravity when each servo is a spring of its
:attr:`~robokin.model.Servo.stiffness` about the goal (no integral term): ``K dq = -g(q + dq)``.

:func:`predicted_path` is where such servos carry the arm along a trajectory: each joint behind its
goal by the torque it needs plus the back-EMF of its speed, over the stiffness. The collision check
tests that path as well as the plan (:func:`robokin.motion.limits.validate_trajectory`).
"""

from __future__ import annotations

import itertools
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from robokin import validate
from robokin.dynamics import gravity_torques, inverse_dynamics
from robokin.errors import InputError, TorqueError
from robokin.geometry import Array
from robokin.model import Robot

if TYPE_CHECKING:
    from robokin.motion.trajectory import Trajectory

#: the share of a servo's torque a plan may use: the rest covers what the model leaves out (the
#: supply sagging under load, a warm motor's weaker magnet, the gears' friction varying, the
#: servo's own tracking error) and keeps the servo out of its overload protection
TORQUE_MARGIN = 0.8
#: below this speed (rad/s or m/s) a joint is at rest: no friction is counted (it holds, not slides)
RESTING = 1e-9
#: fixed-point steps of :func:`predicted_sag` (each shrinks the error by about the gravity
#: stiffness over the servo stiffness, 0.03 on the OMX: 8 steps leave under 1e-10 rad)
SAG_ITERATIONS = 8
#: fixed-point steps of :func:`predicted_path` (each after the first takes the torques at the lagging joints)
PATH_ITERATIONS = 1


def accelerations(traj: Trajectory) -> Array:
    """``(K, n)`` joint accelerations along ``traj``: its velocities differentiated in time."""
    t, qd = np.asarray(traj.t, dtype=float), np.asarray(traj.qd, dtype=float)
    if len(t) < 2:
        return np.zeros_like(qd)
    out: Array = np.gradient(qd, t, axis=0, edge_order=2 if len(t) > 2 else 1)
    return out


def servo_torques(robot: Robot, speed: Array, direction: Array) -> tuple[Array, NDArray[np.bool_]]:
    """``(K, n)`` the torque each known servo can give at ``speed`` in the sign of ``direction``
    (the torque-speed line, braking above the stall torque), and a mask of the known ones."""
    n = robot.dof
    known = np.array([s is not None for s in robot.servos])
    stall = np.array([s.stall_torque if s is not None else 0.0 for s in robot.servos])
    emf = np.array([s.back_emf if s is not None else 0.0 for s in robot.servos])
    driving = np.where(np.sign(direction) * np.sign(speed) < 0.0, -1.0, 1.0)  # -1: braking
    out: Array = np.clip(stall - driving * emf * np.abs(speed), 0.0, None)
    mask: NDArray[np.bool_] = np.broadcast_to(known, out.shape[:-1] + (n,))
    return out, mask


def needed_torques(robot: Robot, traj: Trajectory) -> Array:
    """``(K, n)`` the torque each joint's servo must give along ``traj`` (N m): rigid bodies with the
    payload and the armature, plus each servo's friction and damping where the joint moves."""
    q, qd = np.asarray(traj.q, dtype=float), np.asarray(traj.qd, dtype=float)
    tau = inverse_dynamics(robot, q, qd, accelerations(traj))
    friction = np.array([s.friction if s is not None else 0.0 for s in robot.servos])
    damping = np.array([s.damping if s is not None else 0.0 for s in robot.servos])
    moving = np.abs(qd) > RESTING
    out: Array = tau + np.where(moving, friction * np.sign(qd), 0.0) + damping * qd
    return out


def check_torque(robot: Robot, traj: Trajectory) -> None:
    """Raise :class:`~robokin.errors.TorqueError` if a joint with a known servo needs more than
    :data:`TORQUE_MARGIN` of its servo's torque at some sample of ``traj``; nothing when the robot
    has no servos or no inertials (the torques are unknown then)."""
    problem = torque_problem(robot, traj)
    if problem is not None:
        raise problem


def torque_problem(robot: Robot, traj: Trajectory, *, holding: bool = False) -> TorqueError | None:
    """What :func:`check_torque` would raise, or None; ``holding``: the servos only holding the
    arm still at each configuration of ``traj`` (gravity and the payload alone)."""
    if holding:
        traj = traj._replace(qd=np.zeros_like(np.asarray(traj.qd, dtype=float)))
    if not robot.inertials and robot.payload == 0.0:
        return None
    if all(s is None for s in robot.servos):
        return None
    qd = np.asarray(traj.qd, dtype=float)
    need = needed_torques(robot, traj)
    have, known = servo_torques(robot, qd, need)
    allowed = TORQUE_MARGIN * have
    over = known & (np.abs(need) > allowed)
    if not np.any(over):
        return None
    ratio = np.where(over, np.abs(need) / np.maximum(allowed, 1e-300), 0.0)
    worst = np.unravel_index(int(np.argmax(ratio)), ratio.shape)  # the worst moment of the worst joint
    k, i = int(worst[0]), int(worst[1])
    joint = robot.chain.joints[i]
    servo = robot.servos[i]
    assert servo is not None
    t = float(np.asarray(traj.t)[k])
    unit = "rad/s" if joint.kind == "revolute" else "m/s"
    speed = float(qd[k, i])
    load = f" with {robot.payload:g} kg at the tool" if robot.payload > 0.0 else ""
    last = len(np.asarray(traj.t)) - 1
    if last == 0:
        when = "to hold the arm there"
    else:
        when = "at the goal" if k == last else "at the start" if k == 0 else f"at {t:.2f} s into the move"
    if holding:
        spot = when if k in (0, last) else f"{t:.2f} s into the move"
        text = (
            f"{joint.name} would need {abs(need[k, i]):.2f} N m just to hold the arm "
            f"{spot}{load}, but its {servo.model} "
            f"has {allowed[k, i]:.2f} N m at rest ({TORQUE_MARGIN:.0%} of {have[k, i]:.2f} N m); carry less"
        )
    else:
        text = (
            f"{joint.name} would need {abs(need[k, i]):.2f} N m {when}{load}, but its "
            f"{servo.model} has {allowed[k, i]:.2f} N m to give at {abs(speed):.2f} {unit} "
            f"({TORQUE_MARGIN:.0%} of {have[k, i]:.2f} N m); carry less or move slower"
        )
    return TorqueError(
        text,
        joint=joint.name,
        time=t,
        needed=float(abs(need[k, i])),
        available=float(allowed[k, i]),
        speed=speed,
        payload=robot.payload,
    )


def predicted_sag(robot: Robot, q: object) -> Array:
    """``(n,)`` how far (rad or m) each joint settles from ``q`` at rest under gravity and the
    payload, its servo a spring of :attr:`~robokin.model.Servo.stiffness` (0 where the servo is
    unknown, and for a servo with an integral term, which settles on the goal; NaN for one with no
    gains at all): the fixed point of ``dq = -g(q + dq) / K`` (:data:`SAG_ITERATIONS` steps from 0)."""
    v = np.asarray(validate.joint_values(q, robot.joint_names), dtype=float)
    if v.ndim != 1:
        raise InputError(f"predicted_sag takes one configuration of {robot.dof} values, got shape {v.shape}")
    stiffness = np.array([np.inf if s is None or s.i_gain > 0 else s.stiffness for s in robot.servos])
    dq = np.zeros(robot.dof)
    if not robot.inertials and robot.payload == 0.0:
        return dq
    limp = stiffness <= 0.0
    spring = np.where(limp, 1.0, stiffness)
    for _ in range(SAG_ITERATIONS):
        dq = np.where(limp, 0.0, -gravity_torques(robot, v + dq) / spring)
    out: Array = np.where(limp, np.nan, dq)
    return out


def predicted_tool_drop(robot: Robot, q: object, sag: Array | None = None) -> float:
    """How much lower (m; negative: higher) the tool point rests than at ``q`` when the joints
    sag by ``sag`` (default :func:`predicted_sag` at ``q``)."""
    goal = np.asarray(validate.joint_values(q, robot.joint_names), dtype=float)
    dq = predicted_sag(robot, goal) if sag is None else sag
    return float(robot.fk(goal)[2, 3] - robot.fk(goal + dq)[2, 3])


def spring_servos(robot: Robot) -> tuple[Array, Array] | None:
    """``(stiffness, back_emf)`` ``(n,)`` when every joint has a known servo without an integral term
    (a spring about its goal, :attr:`~robokin.model.Servo.stiffness`); None otherwise (an integral
    term settles on the goal; an unknown servo is not modelled)."""
    servos = robot.servos
    if not servos or any(s is None or s.i_gain > 0 or s.stiffness <= 0.0 for s in servos):
        return None
    known = [s for s in servos if s is not None]
    return np.array([s.stiffness for s in known]), np.array([s.back_emf for s in known])


def predicted_path(robot: Robot, traj: Trajectory) -> Array | None:
    """``(K, n)`` where the robot's position servos put the joints at each sample of ``traj``, or
    None when :func:`spring_servos` does not apply.

    A P-only servo turns its error into duty, and its motor gives ``stall_torque`` per unit duty
    less the back-EMF of its speed; holding the torque the motion needs therefore takes an error of
    ``(tau + back_emf * qd) / stiffness`` behind the goal, with ``tau`` from
    :func:`needed_torques` (gravity, the payload, the links' and rotors' inertia, friction)
    (:data:`PATH_ITERATIONS` fixed-point steps: one takes them at the plan's joints, which on the
    OMX leaves about 3% of the offset). At rest that is the sag of
    :func:`predicted_sag`; at speed ``w`` it adds ``back_emf w / stiffness`` (0.045 s of the motion
    on the XM430-W350). No joint backs off against its commanded direction (:func:`_forward_only`),
    and the result is clipped to the joint limits (the arm's hard stops). The
    quasi-static model leaves out the servos' transients, their friction band at rest and the
    command stream's latency, each a few mm at the tool on the OMX (tests/motion/test_predicted_path.py
    measures what is left against the simulator's servo model)."""
    springs = spring_servos(robot)
    if springs is None:
        return None
    stiffness, emf = springs
    q, qd = np.asarray(traj.q, dtype=float), np.asarray(traj.qd, dtype=float)
    path = q
    for _ in range(PATH_ITERATIONS):
        need = needed_torques(robot, traj._replace(q=path))
        path = q - (need + emf * qd) / stiffness
    out: Array = np.clip(_forward_only(path, qd), robot.lower, robot.upper)
    return out


def _forward_only(path: Array, qd: Array) -> Array:
    """``path`` ``(K, n)`` with each joint, while it is commanded to move, never going back against
    its commanded direction ``sign(qd)``: the quasi-static error jumps as a move starts (the friction
    and the inertia of the first acceleration), and a servo builds that error by staying where it
    rests until its torque suffices, not by backing off."""
    out = np.array(path, dtype=float)
    direction = np.sign(qd)
    K = out.shape[0]
    for i in range(out.shape[1]):
        d = direction[:, i]
        edges = np.concatenate(([0], np.flatnonzero(np.diff(d)) + 1, [K]))
        for a, b in itertools.pairwise(edges):
            s = d[a]
            if s == 0.0:
                continue
            floor = s * out[a - 1, i] if a > 0 else -np.inf
            out[a:b, i] = s * np.maximum.accumulate(np.maximum(s * out[a:b, i], floor))
    return out


def rest_configuration(robot: Robot, q: object) -> Array | None:
    """``(n,)`` where the arm settles while its P-only servos hold ``q`` (``q`` plus
    :func:`predicted_sag`, stopped at the joint limits), or None when :func:`spring_servos` does not apply."""
    if spring_servos(robot) is None:
        return None
    goal = np.asarray(validate.joint_values(q, robot.joint_names), dtype=float)
    # a goal beyond a limit (an IK candidate flagged for it) is not pulled onto the limit
    lo, hi = np.minimum(robot.lower, goal), np.maximum(robot.upper, goal)
    out: Array = np.clip(goal + predicted_sag(robot, goal), lo, hi)
    return out
