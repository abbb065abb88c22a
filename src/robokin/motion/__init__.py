"""Motion: plan, time and validate moves before any backend sees them (pure NumPy).

>>> import robokin
>>> from robokin.motion import plan_joint_move, plan_line
>>> arm = robokin.load("omx")
>>> traj = plan_joint_move(arm, arm.pose("home"), [0.5, 0.0, 0.5, 0.5])   # shortest within limits
>>> line = plan_line(arm, arm.pose("home"), [0.2, 0.0, 0.1], 1.5707963)   # tool on a straight line
>>> traj.t.shape[0] == traj.q.shape[0] == traj.qd.shape[0]
True
"""

from __future__ import annotations

from robokin.motion.cartesian import plan_line
from robokin.motion.limits import validate_trajectory
from robokin.motion.plan import MotionPlan, plan_joints, plan_pose_move
from robokin.motion.profile import PROFILES, TimeScaling
from robokin.motion.trajectory import DEFAULT_RATE, Trajectory, plan_joint_move

__all__ = [
    "DEFAULT_RATE",
    "PROFILES",
    "MotionPlan",
    "TimeScaling",
    "Trajectory",
    "plan_joint_move",
    "plan_joints",
    "plan_line",
    "plan_pose_move",
    "validate_trajectory",
]
