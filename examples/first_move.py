"""Your first move: connect to the simulated arm, move the tool, read where it is.

Run: python examples/first_move.py   (needs the sim extra: pip install "robokin[sim]")
"""

import math

import robokin

with robokin.connect("sim") as arm:  # or "dynamixel", port="/dev/ttyUSB0"; see robokin.backends.REGISTRY
    print("joints now:", arm.joints.round(3))
    arm.move_to([0.2, 0.0, 0.1], pitch=math.pi / 2)  # 200 mm ahead, 100 mm up, pointing down
    arm.line_to([0.2, 0.05, 0.1], pitch=math.pi / 2)  # a straight 50 mm line of the tool
    arm.gripper("open")
    print("servos hold:", arm.commanded.round(3), "(the plan's end)")
    print("tool at:", arm.position.round(4), "m (MuJoCo's tool site; the servos sag under the arm's weight)")
    try:
        arm.move_to([0.6, 0.0, 0.1], pitch=math.pi / 2)  # out of reach: refused, nothing moves
    except robokin.UnreachableError as e:
        print("refused:", e)
    result = arm.home()
    print("home:", result.execution.q.round(3), "completed:", result.completed)
