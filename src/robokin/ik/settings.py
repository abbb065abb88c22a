"""The constants of the Levenberg-Marquardt iteration (see :mod:`robokin.ik.numeric`).

Damping is relative to ``A = J^T J`` of the weighted residual (position rows divided by the
chain's length, so entries are about 1).
"""

from __future__ import annotations

#: initial damping, relative to the largest diagonal entry of J^T J
LAM_INIT = 1e-3
#: damping floor: keeps redundant (rank-deficient) problems from amplifying rounding
LAM_MIN = 1e-10
#: damping at which a start is abandoned (every step got rejected)
LAM_MAX = 1e10
#: the most the damping may fall in one accepted step
LAM_DOWN = 0.1
#: the largest joint motion (rad or m) of one step; longer steps are scaled down to it
MAX_STEP = 0.8
#: steps shorter than this (rad or m, largest joint) end a start: a stationary point
STEP_MIN = 1e-13
#: accepted steps lowering E by less than this fraction count as slow ...
SLOW = 1e-3
#: ... and this many in a row end a start
SLOW_STEPS = 6
#: steps whose model predicts a decrease below this fraction of E count as flat (the start is
#: near a stationary point that is not a solution) ...
FLAT = 1e-4
#: ... and this many in a row end a start
FLAT_STEPS = 2
