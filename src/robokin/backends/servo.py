"""DYNAMIXEL-style position servos, as the simulator runs them (pure NumPy; no MuJoCo here).

A servo in position mode (XM430-W350 and its kin) works in its own units:

* positions in pulses, ``pulses_per_turn`` a turn (4096: 0.088 deg a pulse); what it reads of its
  joint is rounded to a pulse (the encoder), and so is every goal it is sent;
* each cycle of its controller the error ``e = goal - present`` (pulses) becomes a PWM command
  ``K_P e + K_I sum(e) + K_D (e - e_before)``, with ``K_P = P / 128``, ``K_I = I / 65536``,
  ``K_D = D / 16`` from the Position P/I/D Gain registers (800 / 0 / 0 out of the box), capped at
  the PWM Limit (885 = full duty);
* the duty ``u = PWM / 885`` drives a DC motor through the gear train, whose torque at the joint
  follows the torque-speed line ``stall_torque (u - speed / no_load_speed)``: at full duty it gives
  the stall torque at rest and nothing at the no-load speed. The simulator's MuJoCo model applies
  that line (``robokin.backends.mjcf``: an actuator of gain ``stall_torque`` on the duty and a
  velocity bias of ``-stall_torque / no_load_speed``, the back-EMF), with the gear train's
  reflected rotor inertia (armature) and friction on the joint.

With the integral gain at 0 the servo is a spring near its goal: full duty at
``885 / K_P = 142`` pulses (12.5 deg) of error, so ``stall_torque / 0.218 rad`` = about 19 N m/rad
for the XM430-W350 at 12 V (:attr:`robokin.model.Servo.stiffness`), and a loaded arm sags.

:class:`ServoBank` is the controllers of several joints at once. How the host streams goals to
them (100 Hz, one cycle late) is the simulator's business (:mod:`robokin.backends.sim`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from robokin.geometry import Array

if TYPE_CHECKING:
    from robokin.model import Servo


class ServoBank:
    """The position controllers of ``servos`` (one per driven joint), in their own units."""

    def __init__(self, servos: Sequence[Servo]) -> None:
        self.servos = tuple(servos)
        s = self.servos
        self.per_rad = np.array([x.pulses_per_turn / (2.0 * math.pi) for x in s])
        self.kp = np.array([x.p_gain / 128.0 for x in s])
        self.ki = np.array([x.i_gain / 65536.0 for x in s])
        self.kd = np.array([x.d_gain / 16.0 for x in s])
        self.pwm_limit = np.array([float(x.pwm_limit) for x in s])
        #: the PWM of full duty (XM430: 885), whatever the PWM Limit register says
        self.full_duty = 885.0
        self.reset()

    def reset(self) -> None:
        """Forget the integral and the last error (as a servo whose torque was just turned on)."""
        n = len(self.servos)
        self._sum = np.zeros(n)
        self._last = np.zeros(n)
        self._fresh = True

    def pulses(self, q: Array) -> Array:
        """Joint angles (rad) as the servos count them: whole pulses (float array)."""
        out: Array = np.rint(np.asarray(q, dtype=float) * self.per_rad)
        return out

    def duty(self, q: Array, goal: Array) -> Array:
        """One controller cycle: the duty in [-1, 1] each servo drives its motor with, at joint
        angles ``q`` (rad, read through the encoder) towards ``goal`` (pulses, :meth:`pulses`)."""
        e = goal - self.pulses(q)
        if self._fresh:
            self._last, self._fresh = e.copy(), False
        self._sum += e
        pwm = self.kp * e + self.ki * self._sum + self.kd * (e - self._last)
        self._last = e
        out: Array = np.clip(pwm, -self.pwm_limit, self.pwm_limit) / self.full_duty
        return out
