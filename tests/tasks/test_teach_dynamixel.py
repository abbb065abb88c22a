"""Teach on the DYNAMIXEL backend against the Protocol 2.0 emulator: the torque goes off while the
"hand" moves the servos, Enter records their present positions, the torque comes back on."""

from __future__ import annotations

import io
import time

import numpy as np
import pytest

import robokin
from robokin.backends.dynamixel import DynamixelBackend
from robokin.backends.dynamixel import ticks as tk
from robokin.tasks.teach import teach
from tests.support.dxl_emulator import DxlEmulator

JOINT_IDS = (11, 12, 13, 14)


@pytest.fixture
def emu():
    with DxlEmulator() as e:
        yield e


def test_teach_records_where_the_hand_put_the_limp_servos_and_turns_the_torque_back_on(emu):
    omx = robokin.load("omx")
    poses = [np.array([0.3, -0.5, 0.6, 0.1]), np.array([-0.2, 0.1, 0.2, -0.3])]
    torque_during: list[bool] = []

    said = io.StringIO()

    def hand():
        for k, q in enumerate(poses, start=1):
            torque_during.append(any(emu[i].torque for i in JOINT_IDS))
            with emu.lock:
                for i, v in zip(JOINT_IDS, q, strict=True):
                    emu[i].set("present_position", tk.rad_to_ticks(float(v)))
            yield ""  # Enter
            deadline = time.monotonic() + 10.0
            while f"waypoint {k}:" not in said.getvalue() and time.monotonic() < deadline:
                time.sleep(0.005)  # a person waits to see it recorded before moving on
        yield "q"

    b = DynamixelBackend(omx, port=emu.port, retries=4)
    b.connect()
    try:
        tf = teach(b, hand(), said)
        assert all(emu[i].torque for i in JOINT_IDS)  # holding again
        np.testing.assert_allclose(b.read_joints(), poses[-1], atol=2e-3)  # where the hand left it
    finally:
        b.close()
    assert torque_during == [False, False]
    assert len(tf.waypoints) == 2
    for wp, q in zip(tf.waypoints, poses, strict=True):
        np.testing.assert_allclose(wp.q, q, atol=2e-3)  # one tick is 1.5 mrad


def test_keeping_the_gripper_is_refused_until_the_backend_can_switch_servos_one_by_one(emu):
    b = DynamixelBackend(robokin.load("omx"), port=emu.port, retries=4)
    b.connect()
    try:
        with pytest.raises(robokin.RobokinError, match="turns every servo's torque off together"):
            teach(b, iter(["q"]), io.StringIO(), keep_gripper=True)
        assert emu.writes == []  # refused before anything reached the servos (connecting only reads)
        b.torque_on()
        with pytest.raises(robokin.RobokinError, match="turns every servo's torque off together"):
            teach(b, iter(["q"]), io.StringIO(), keep_gripper=True)
        assert all(emu[i].torque for i in JOINT_IDS)  # a holding arm keeps holding
    finally:
        b.close()
