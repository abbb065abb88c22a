"""Pick a cube up from the table and put it down elsewhere, in MuJoCo with contact physics.

Run: python examples/pick_and_place.py
"""

import robokin
from robokin import gripper
from robokin.tasks.pickplace import cube_position

with robokin.connect("sim", scene="pick-place") as arm:  # a table and a 25 mm cube
    report = arm.pick_and_place((0.2, 0.1), (0.15, -0.12))
    opening = gripper.width(gripper.of(arm.robot), report.held)  # report.held is the gripper joint's value
    print(f"cube lifted {report.lifted * 1000:.1f} mm, held with the fingers {opening * 1000:.1f} mm apart")
    print(f"cube now at {cube_position(arm.backend).round(4)} m: {report.error * 1000:.1f} mm from the goal")
    print("success" if report.success else "missed")
