"""Where P-only servos carry the arm along a plan (:func:`robokin.motion.torque.predicted_path`), and
the collision check of that path: numbers by hand from the XM430-W350's datasheet, the sag of
:func:`~robokin.motion.torque.predicted_sag` at rest, and the simulator's servo model (MuJoCo, driven
at 100 Hz) measured against both the plan and the prediction."""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys

import numpy as np
import pytest

import robokin
from robokin.backends.sim import SimBackend
from robokin.collision.check import measure
from robokin.errors import CollisionError
from robokin.motion import torque
from robokin.motion.torque import predicted_path, predicted_sag
from robokin.motion.trajectory import Trajectory, plan_joint_move
from robokin.viz.run_plot import RunSampler

#: the XM430-W350 at 12 V, from its e-Manual: 4.1 N m stall, 46 rpm no load; P gain 800 (K_P = 800 / 128
#: PWM per pulse), full duty 885 PWM, 4096 pulses a turn; robokin's friction estimate 0.1 N m
STIFFNESS = 4.1 * (800 / 128) * 4096 / (2 * math.pi) / 885  # 18.88 N m/rad
BACK_EMF = 4.1 / (46 * 2 * math.pi / 60)  # 0.851 N m s/rad
FRICTION = 0.1
#: the tool target the prediction refuses and the plan alone would pass: 27 mm above the table,
#: pointing down, where the servos' 7.3 mm of sag takes the fingers into it
LOW = ("0.2", "0", "0.027", "90")
EXE = [sys.executable, "-m", "robokin"]


def test_the_springs_are_the_datasheets(omx):
    springs = torque.spring_servos(omx)
    assert springs is not None
    np.testing.assert_allclose(springs[0], STIFFNESS, rtol=1e-9)
    np.testing.assert_allclose(springs[1], BACK_EMF, rtol=1e-9)


def test_at_rest_the_path_is_the_sag(omx):
    for q in ([0.0, 0.0, 0.0, 0.0], [0.3, 0.5, -0.4, 0.8], [-1.0, -0.9, 1.2, 0.2]):
        traj = Trajectory(np.zeros(1), np.array([q]), np.zeros((1, 4)))
        path = predicted_path(omx, traj)
        assert path is not None
        sag = predicted_sag(omx, q)
        # one fixed-point step: gravity at the goal, not at the sagged joints (about 3% of the sag)
        np.testing.assert_allclose(path[0] - q, sag, atol=0.05 * np.abs(sag).max())
        assert np.linalg.norm(sag) > 1e-3


def test_at_speed_the_servo_lags_by_its_back_emf_and_friction(omx):
    """A base turn (no gravity on joint 1) at its cruise: an error of (friction + back-EMF x speed)
    / stiffness behind the plan, by hand 0.0955 rad at 2 rad/s."""
    traj = plan_joint_move(omx, [-1.5, 0.0, 0.0, 0.0], [1.5, 0.0, 0.0, 0.0], duration=2.0)
    qd = np.asarray(traj.qd)
    cruise = int(np.argmax(qd[:, 0]))
    qdd = np.gradient(qd[:, 0], np.asarray(traj.t))
    assert abs(qdd[cruise]) < 1e-6  # a sample where it neither speeds up nor slows down
    w = qd[cruise, 0]
    path = predicted_path(omx, traj)
    assert path is not None
    lag = np.asarray(traj.q)[cruise, 0] - path[cruise, 0]
    assert lag == pytest.approx((FRICTION + BACK_EMF * w) / STIFFNESS, rel=1e-6)
    by_hand = (FRICTION + BACK_EMF * 2.0) / STIFFNESS
    assert abs(by_hand - 0.0955) < 1e-4


def test_no_prediction_without_p_only_servos(omx):
    traj = plan_joint_move(omx, omx.pose("home"), [0.3, 0.2, 0.1, 0.0])
    assert predicted_path(omx, traj) is not None
    ur5e = robokin.load("ur5e")
    assert predicted_path(ur5e, plan_joint_move(ur5e, ur5e.pose("home"), np.zeros(6))) is None


def _origins(robot, q):
    """Every link frame's origin ``(K, L, 3)``: the points whose paths are compared."""
    return robot.fk_frames(np.asarray(q))[..., :3, 3]


def _dense(t, q, per=20):
    tt = np.linspace(t[0], t[-1], len(t) * per)
    return np.stack([np.interp(tt, t, q[:, i]) for i in range(q.shape[1])], axis=-1)


def _farthest(measured, path):
    """The farthest (m) any link origin of the measured run gets from the nearest point of ``path``'s."""
    worst = 0.0
    for j in range(measured.shape[1]):
        d = np.linalg.norm(measured[:, None, j] - path[None, :, j], axis=-1).min(axis=1)
        worst = max(worst, float(d.max()))
    return worst


def test_the_simulated_servos_follow_the_predicted_path_not_the_plan(omx, tmp_path):
    """MuJoCo's servo model, on moves at the robot file's speed: the plan misses where the links went
    by up to about 20 mm, the prediction by a few (the servos' transients and their friction band)."""
    rng = np.random.default_rng(2)
    from_plan, from_checked = [], []
    with SimBackend(omx, state_dir=tmp_path) as sim:
        while len(from_plan) < 5:
            goal = rng.uniform(0.7 * omx.lower, 0.7 * omx.upper)
            try:
                traj = robokin.motion.plan_joints(omx, sim.commanded_joints(), goal).trajectory
            except robokin.RobokinError:
                continue  # a goal in collision, say
            with RunSampler(sim, rate=200.0) as sampler:
                sim.execute(traj)
            run = _origins(omx, sampler.samples().q)
            t = np.asarray(traj.t)
            path = predicted_path(omx, traj)
            assert path is not None
            plan = _origins(omx, _dense(t, np.asarray(traj.q)))
            both = np.concatenate([plan, _origins(omx, _dense(t, path))])
            from_plan.append(_farthest(run, plan))
            from_checked.append(_farthest(run, both))
    assert max(from_plan) > 0.010  # the plan alone misses the arm by more than the 5 mm margin
    assert max(from_checked) < 0.006, from_checked  # the checked paths: within a few mm
    assert np.median(from_checked) < 0.5 * np.median(from_plan)


@pytest.fixture
def run(tmp_path):
    env = dict(os.environ, COLUMNS="120", ROBOKIN_STATE_DIR=str(tmp_path))
    env.pop("ROBOKIN_DEBUG", None)

    def go(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([*EXE, *args], capture_output=True, text=True, timeout=120, env=env, cwd=tmp_path)

    return go


def test_a_move_the_sag_takes_into_the_table_is_refused_and_nothing_moves(omx, run, tmp_path):
    assert run("home").returncode == 0
    before = json.loads(run("state", "--json").stdout)
    # by joints: the plan is clear, the path the servos would take is not
    goal = omx.ik([float(v) for v in LOW[:3]], math.radians(float(LOW[3])), near=omx.pose("home")).best
    assert goal is not None
    joints = [repr(v) for v in goal.tolist()]
    r = run("joints", *joints)
    assert r.returncode == 9, r.stdout + r.stderr
    assert "Traceback" not in r.stderr and r.stderr.count("\n") == 1
    assert "the plan clears everything, but its servos would carry the arm behind it" in r.stderr
    assert "finger_left would go" in r.stderr and "into the table" in r.stderr
    j = json.loads(run("joints", *joints, "--json").stdout)
    assert j["predicted"] is True and j["collision"] == ["finger_left", "table"]
    # by the tool's position: IK already flags the solution, where its servos' sag would settle it
    r = run("move", *LOW, "--deg")
    assert r.returncode == 9 and r.stderr.count("\n") == 1, r.stderr
    settles = r"finger_left 1\.[0-9] mm into the table where its servos' sag settles it"
    assert re.search(settles, r.stderr), r.stderr
    ik = run("ik", *LOW, "--deg", "--all")
    assert re.search("collides: " + settles, ik.stdout + ik.stderr), ik.stdout
    after = json.loads(run("state", "--json").stdout)
    assert after["q"] == before["q"] and after["holding"] == before["holding"]
    # 10 mm higher the sagged fingers clear the table by the margin, and the move is made
    assert run("move", "0.2", "0", "0.037", "90", "--deg").returncode == 0


def test_past_the_check_the_simulated_fingers_reach_the_table(omx, tmp_path, monkeypatch):
    """The refused move above, sent anyway (the prediction switched off): the plan keeps the fingers
    more than the margin off the table, but at the joints MuJoCo's servo model measured they reach it
    (the table's contact stops them there, where the prediction had them 1.6 mm deeper)."""
    target = np.array([0.2, 0.0, 0.027])
    with SimBackend(omx, state_dir=tmp_path) as sim:
        start = sim.commanded_joints()
        goal = omx.ik(target, math.pi / 2, near=start).best
        assert goal is not None
        with pytest.raises(CollisionError) as refused:
            plan_joint_move(omx, start, goal)
        assert refused.value.predicted and (refused.value.a, refused.value.b) == ("finger_left", "table")
        assert refused.value.distance < 0.0
        monkeypatch.setattr(torque, "predicted_path", lambda robot, traj: None)
        traj = plan_joint_move(omx, start, goal)  # the plan alone is clear
        with RunSampler(sim, rate=200.0) as sampler:
            sim.execute(traj)
        q = sampler.samples().q
    planned = measure(omx, _dense(np.asarray(traj.t), np.asarray(traj.q)))
    measured = measure(omx, q)
    p = measured.pairs.names.index(("finger_left", "table"))
    assert float(planned.distance[:, p].min()) >= omx.world.margin
    assert float(measured.distance[:, p].min()) < 0.0005
