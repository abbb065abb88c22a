"""Tasks people do with an arm: draw shapes, pick and place, teach and replay.

Each task is planned and validated whole before anything moves. The modules import nothing heavy
(MuJoCo and matplotlib only inside the functions that need them).
"""
