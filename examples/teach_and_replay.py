"""Teach three waypoints to the simulated arm, save them, and replay them smoothly.

On a real arm, `robokin teach -o moves.yaml` turns the torque off and Enter records where you hold
the arm; here the "hand" is a list of typed joint values (degrees).

Run: python examples/teach_and_replay.py [moves.yaml]
"""

import io
import sys
import tempfile
from pathlib import Path

import robokin
from robokin.tasks.teach import teach
from robokin.tasks.teachfile import write_teach_file

path = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp()) / "moves.yaml"
typed = ["0 -60 60 0", "30 -20 40 10", "-30 -20 40 10", "q"]

with robokin.connect("sim") as arm:
    taught = teach(arm.backend, typed, io.StringIO(), degrees=True)  # torque off, move by hand, record
    write_teach_file(path, taught, arm.robot)
    print(f"taught {len(taught.waypoints)} waypoints:\n{path.read_text()}")
    plan = arm.plan_replay(path)  # the whole file read, checked and planned before anything moves
    print(f"replay: {plan.duration:.2f} s, {'smooth' if plan.smooth else 'stopping at each waypoint'}")
    arm.replay(path)
    print("joints at the end:", arm.commanded.round(3))  # where the servos hold (the arm sags off it)
