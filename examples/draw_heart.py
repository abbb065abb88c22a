"""Draw a heart on the table at 5 cm/s and report how closely MuJoCo's tool followed the path.

Run: python examples/draw_heart.py [out.png]   (with a file name: only a preview picture, no move)
"""

import sys

import robokin

with robokin.connect("sim") as arm:
    if len(sys.argv) > 1:
        from robokin.tasks.draw import preview

        drawing = arm.plan_drawing("heart", [0.2, 0.0, 0.05], 0.08)
        preview(arm.robot, drawing, sys.argv[1])
        print("wrote", sys.argv[1])
        raise SystemExit(0)
    result = arm.draw("heart", [0.2, 0.0, 0.05], 0.08, speed=0.05)  # 80 mm wide, pen pointing down
    stroke = result.drawing.stroke
    print(f"{stroke.length * 1000:.0f} mm of path in {stroke.trajectory.duration:.2f} s")
    t = result.tracking
    assert t is not None
    print(f"tracking error {t.path_rms * 1000:.3f} mm RMS (max {t.path_max * 1000:.3f} mm)")
    if t.sag_rms is not None and t.beyond_sag_rms is not None:  # the servo model (the default)
        print(f"  the servos' predicted sag {t.sag_rms * 1000:.3f} mm RMS, {t.beyond_sag_rms * 1000:.3f} mm beyond it")
    arm.draw("square", [0.2, 0.0, 0.15], 0.05, plane="vertical")  # on a wall in front of the arm
    arm.home()
