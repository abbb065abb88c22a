"""Closed-form IK for arms made of one yaw joint followed by three parallel pitch joints.

That is the OpenMANIPULATOR-X family. Given the tool position and its pitch (the downward tilt of
the tool about the pitch axes), there are up to four solutions: the arm faces the target
(``front``, ``q1 = atan2(y, x)``) or reaches back over its base (``back``, ``q1 = atan2(y, x) + pi``,
the case the seed paper misses), each with the elbow up or down.

The geometry is read from the chain at q = 0 (see :meth:`PlanarArm.from_chain`), so the solver
serves any arm of the family, with any link lengths, offsets and axis signs; nothing here knows the
OMX's numbers.

In the arm's plane, with ``r`` along the arm and ``z`` up, a vector at elevation ``psi`` turns to
``psi - t`` when a pitch joint turns by ``t`` about the "down" axis ``u``. With ``a_k`` the elevation
of link ``k`` at q = 0, ``sigma_k = +-1`` the sign of joint ``k``'s axis along ``u``:

* wrist point ``W = target - L4 (cos, sin)(a4 - beta)``, ``beta = pitch - pitch0``
* ``delta = atan2(W - P2)``, ``D = |W - P2|``, ``g2 = acos((D^2 + L2^2 - L3^2) / (2 L2 D))`` (the
  angle at joint 2), ``g3`` the angle at the wrist between ``W - P2`` and link 3; elbow ``e = +-1``:
  link 2 at ``psi2 = delta + e g2``, link 3 at ``psi3 = delta - e g3``
* ``q2 = a2 - psi2``, ``q3 = sigma3 (a3 - (a2 - psi2) - psi3)``,
  ``q4 = sigma4 (beta - sigma2 q2 - sigma3 q3)``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robokin.angles import wrap as _wrap
from robokin.chain import Chain
from robokin.geometry import Array, wrap_angle
from robokin.ik.result import IKBatch, IKResult

#: targets closer than this to joint 1's axis (m) leave q1 free: it keeps the ``near`` value
ON_AXIS = 1e-12
#: out-of-reach distances below this (m) are rounding, not a miss: the arm is stretched exactly
REACH_TOLERANCE = 1e-10

#: targets per chunk in the batched solver
CHUNK = 16384

BRANCHES = ("front, elbow up", "front, elbow down", "back, elbow up", "back, elbow down")
_FRONT, _BACK = BRANCHES[:2], BRANCHES[2:]


def _norm2(a: Array, b: Array) -> tuple[Array, Array]:
    """``(sqrt(a^2 + b^2), a^2 + b^2)`` elementwise, fast. Where the squares overflow (a target
    ~1e154 m away or more) the norm comes from ``hypot`` and the square is capped at 1e300: those
    targets are far out of reach, and only the norm is used for them."""
    with np.errstate(over="ignore"):
        sq = a * a + b * b
    n = np.sqrt(sq)
    big = np.isinf(sq)
    if big.any():
        n = np.where(big, np.hypot(a, b), n)
        sq = np.where(big, 1e300, sq)
    return n, sq


def _num(v: float, digits: int) -> str:
    """A number for a message: fixed point, or 4 significant digits when huge."""
    return f"{v:.{digits}f}" if abs(v) < 1e9 else f"{v:.4g}"


def _times(c: float, expr: str) -> str:
    """The source of ``c * expr`` (``expr`` a name, a call or parenthesised), folding c = +-1."""
    return expr if c == 1.0 else f"-{expr}" if c == -1.0 else f"{c!r} * {expr}"


def _plus(expr: str, c: float) -> str:
    """The source of ``expr + c``, folding c = 0."""
    return expr if c == 0.0 else f"{expr} + {c!r}"


def _minus(expr: str, c: float) -> str:
    """The source of ``expr - c``, folding c = 0."""
    return expr if c == 0.0 else f"{expr} - {c!r}"


def _from(c: float, name: str) -> str:
    """The source of ``c - name``, folding c = 0 (``name`` a name: its negation binds first)."""
    return f"-{name}" if c == 0.0 else f"{c!r} - {name}"


def _shift_into(v: float, lower: float, upper: float) -> float:
    """``v`` moved by a whole turn when that brings it within [lower, upper] (for joints whose
    range is wider than (-pi, pi])."""
    tau = 2.0 * math.pi
    if v < lower and v + tau <= upper:
        return v + tau
    if v > upper and v - tau >= lower:
        return v - tau
    return v


@dataclass(frozen=True)
class PlanarArm:
    """The planar geometry of a yaw + three-pitch arm, measured from its chain at q = 0.

    Lengths in metres, angles in radians; ``(r2, z2)`` is joint 2's axis in the arm plane relative
    to joint 1's axis; ``a2, a3, a4`` are the elevations of the links joint2->joint3,
    joint3->joint4 and joint4->tool point.
    """

    x1: float
    y1: float
    psi0: float
    sigma: tuple[float, float, float, float]
    r2: float
    z2: float
    L2: float
    a2: float
    L3: float
    a3: float
    L4: float
    a4: float
    pitch0: float
    _c: tuple[float, ...] = field(init=False, repr=False, compare=False)

    @classmethod
    def from_chain(cls, chain: Chain) -> tuple[PlanarArm | None, str]:
        """The geometry, or None and the reason the chain is not of this family."""
        if chain.dof != 4 or any(j.kind != "revolute" for j in chain.joints):
            return None, "the closed form needs exactly 4 revolute joints"
        T = chain.base
        points, axes = [], []
        for j in chain.joints:
            T = T @ j.origin
            points.append(T[:3, 3].copy())
            axes.append(T[:3, :3] @ j.axis)
        tool = T @ chain.tool
        up = np.array([0.0, 0.0, 1.0])
        if abs(abs(axes[0] @ up) - 1.0) > 1e-9:
            return None, "joint 1 is not a vertical (yaw) axis"
        u = axes[1]
        if abs(u @ up) > 1e-9:
            return None, "joint 2 is not horizontal"
        if any(abs(abs(a @ u) - 1.0) > 1e-9 for a in axes[2:]):
            return None, "joints 2, 3 and 4 are not parallel"
        fwd = np.cross(u, up)  # the arm's forward direction at q = 0
        p1 = points[0]
        if abs((tool[:3, 3] - p1) @ u) > 1e-9:
            return None, "the tool point is offset sideways from the arm's plane"

        def planar(p: Array) -> tuple[float, float]:
            return float((p - p1) @ fwd), float(p[2])

        P2, P3, P4, Pt = (planar(p) for p in (points[1], points[2], points[3], tool[:3, 3]))

        def link(a: tuple[float, float], b: tuple[float, float]) -> tuple[float, float]:
            return math.hypot(b[0] - a[0], b[1] - a[1]), math.atan2(b[1] - a[1], b[0] - a[0])

        L2, a2 = link(P2, P3)
        L3, a3 = link(P3, P4)
        L4, a4 = link(P4, Pt)
        if min(L2, L3) < 1e-9:
            return None, "a link between the pitch joints has zero length"
        x_tool = tool[:3, 0]
        pitch0 = 0.0 if abs(x_tool @ u) > 1e-9 else -math.atan2(float(x_tool @ up), float(x_tool @ fwd))
        sigma = (float(np.sign(axes[0] @ up)), 1.0, float(np.sign(axes[2] @ u)), float(np.sign(axes[3] @ u)))
        psi0 = math.atan2(float(fwd[1]), float(fwd[0]))
        return cls(float(p1[0]), float(p1[1]), psi0, sigma, *P2, L2, a2, L3, a3, L4, a4, pitch0), ""

    @property
    def reach(self) -> tuple[float, float]:
        """Smallest and largest distance from joint 2 to the wrist (joint 4)."""
        return abs(self.L2 - self.L3), self.L2 + self.L3

    def pitch(self, q: Any) -> Any:
        """The tool pitch of configurations ``(..., 4)``: ``pitch0 + sum(sigma_k q_k)``, wrapped.

        One configuration given as a list gives a float; arrays give arrays.
        """
        s = self.sigma
        if isinstance(q, list):
            return _wrap(self.pitch0 + s[1] * q[1] + s[2] * q[2] + s[3] * q[3])
        qa = np.asarray(q, dtype=float)
        return wrap_angle(self.pitch0 + s[1] * qa[..., 1] + s[2] * qa[..., 2] + s[3] * qa[..., 3])

    def _solve(
        self, x: Array, y: Array, z: Array, pitch: Array, q1_near: Array
    ) -> tuple[list[tuple[Any, ...]], list[Any], list[Any]]:
        """Vectorised candidates ``[(q1, q2, q3, q4, reachable)] * 4`` in BRANCHES order (not yet
        wrapped); per side (front, back), the miss (m) and the distance from joint 2 to the wrist.

        :meth:`solve` is the same computation on floats, written out for speed; a test checks that
        the two agree.
        """
        s1, _, s3, s4 = self.sigma
        L2, L3 = self.L2, self.L3
        lo, hi = self.reach
        dx, dy = x - self.x1, y - self.y1
        rho, _ = _norm2(dx, dy)
        theta = np.where(rho < ON_AXIS, self.psi0 + s1 * q1_near, np.arctan2(dy, dx))
        beta = pitch - self.pitch0
        a4 = self.a4 - beta
        rt = self.L4 * np.cos(a4) + self.r2
        dz = z - self.L4 * np.sin(a4) - self.z2
        out = []
        misses, dists = [], []
        for side, r in ((0.0, rho), (math.pi, -rho)):
            q1 = s1 * (theta + side - self.psi0)
            dr = r - rt
            D, D2 = _norm2(dr, dz)
            D = np.maximum(D, 1e-300)
            miss = np.maximum(np.maximum(D - hi, lo - D), 0.0)
            misses.append(miss)
            dists.append(D)
            ok = miss <= REACH_TOLERANCE
            cg = np.clip((D2 + L2 * L2 - L3 * L3) / (2.0 * L2 * D), -1.0, 1.0)
            sg = np.sqrt(1.0 - cg * cg)
            g2 = np.arctan2(sg, cg)  # angle at joint 2 between link 2 and the line to the wrist
            g3 = np.arctan2(L2 * sg, D - L2 * cg)  # that line's angle with link 3, at the wrist
            delta = np.arctan2(dz, dr)
            up = np.where(dr >= 0.0, 1.0, -1.0)  # "elbow up": the elbow above the joint2-wrist line
            for e in (up, -up):
                tilt2 = self.a2 - delta - e * g2  # = sigma2 q2 (sigma2 = +1)
                tilt3 = self.a3 - tilt2 - delta + e * g3  # = sigma3 q3
                out.append((q1, tilt2, s3 * tilt3, s4 * (beta - tilt2 - tilt3), ok))
        return out, misses, dists

    def __post_init__(self) -> None:
        # the numbers solve() reads, as one tuple: one unpacking per call
        s1, _, s3, s4 = self.sigma
        L2, L3 = self.L2, self.L3
        c = (s1, s3, s4, L2, self.a2, self.a3, abs(L2 - L3), L2 + L3, L2 * L2 - L3 * L3, self.x1, self.y1,
             self.psi0, self.pitch0, self.a4, self.L4, self.r2, self.z2)  # fmt: skip
        object.__setattr__(self, "_c", c)

    # ------------------------------------------------------------------ one target
    def solve(self, chain: Chain, x: float, y: float, z: float, pitch: float, near: list[float]) -> IKResult:
        """Every solution for one target, flagged against ``chain``'s limits; best nearest ``near``.

        :meth:`_solve` is the same computation on arrays; this one is written out on floats,
        wrapping, limits and the nearest branch included, for speed (a test holds the two to the
        same answers)."""
        s1, s3, s4, L2, a2, a3, lo, hi, k, x1, y1, psi0, pitch0, a4c, L4, r2, z2 = self._c
        bounds, wide = chain.bounds, chain.wide_range
        (l1, h1), (l2, h2), (l3, h3), (l4, h4) = bounds
        n1, n2, n3, n4 = near
        pi = math.pi
        atan2, hypot, wrap = math.atan2, math.hypot, _wrap
        dx, dy = x - x1, y - y1
        rho = hypot(dx, dy)  # hypot: no overflow for huge targets (they are only out of reach)
        theta = psi0 + s1 * n1 if rho < ON_AXIS else atan2(dy, dx)
        beta = pitch - pitch0
        a4 = a4c - beta
        rt = L4 * math.cos(a4) + r2
        dz = z - L4 * math.sin(a4) - z2
        raw: list[tuple[list[float], bool, str]] = []
        best, best_d = None, math.inf
        miss, dist = math.inf, 0.0
        for side, r, names in ((0.0, rho, _FRONT), (pi, -rho, _BACK)):
            dr = r - rt
            D = hypot(dr, dz)
            if D < 1e-300:
                D = 1e-300
            m = D - hi if D - hi > lo - D else lo - D
            if m < 0.0:
                m = 0.0
            if m < miss:
                miss, dist = m, D
            if m > REACH_TOLERANCE:
                continue
            q1 = s1 * (theta + side - psi0)
            if not -pi < q1 <= pi:
                q1 = wrap(q1)
            ok1 = l1 <= q1 <= h1
            e1 = q1 - n1
            d1 = e1 * e1
            cg = (D * D + k) / (2.0 * L2 * D)
            cg = -1.0 if cg < -1.0 else 1.0 if cg > 1.0 else cg
            sg = math.sqrt(1.0 - cg * cg)
            g2 = atan2(sg, cg)
            g3 = atan2(L2 * sg, D - L2 * cg)
            delta = atan2(dz, dr)
            a2d = a2 - delta
            # "elbow up" is e = +1 when the wrist is ahead of joint 2 (dr >= 0): q2 = a2 - delta - e g2
            up2, up3 = (g2, g3) if dr >= 0.0 else (-g2, -g3)
            # a straight elbow (g2 = 0) gives one solution, not two equal ones
            for eg2, eg3, branch in (
                ((up2, up3, names[0]), (-up2, -up3, names[1])) if g2 > 1e-12 else ((up2, up3, names[0]),)
            ):
                q2 = a2d - eg2
                tilt3 = a3 - q2 - delta + eg3
                q3 = s3 * tilt3
                q4 = s4 * (beta - q2 - tilt3)
                if not -pi < q2 <= pi:
                    q2 = wrap(q2)
                if not -pi < q3 <= pi:
                    q3 = wrap(q3)
                if not -pi < q4 <= pi:
                    q4 = wrap(q4)
                q = [q1, q2, q3, q4]
                if ok1 and l2 <= q2 <= h2 and l3 <= q3 <= h3 and l4 <= q4 <= h4:
                    e2, e3, e4 = q2 - n2, q3 - n3, q4 - n4
                    d = d1 + e2 * e2 + e3 * e3 + e4 * e4  # products: inf for a huge near, no OverflowError
                    if best is None or d < best_d:
                        best, best_d = len(raw), d
                    raw.append((q, True, branch))
                    continue
                ok = False
                if wide:  # a joint whose range passes +-pi may be in range a turn away
                    q = [_shift_into(v, lo_, hi_) for v, (lo_, hi_) in zip(q, bounds, strict=True)]
                    ok = l1 <= q[0] <= h1 and l2 <= q[1] <= h2 and l3 <= q[2] <= h3 and l4 <= q[3] <= h4
                    if ok:
                        e1_, e2, e3, e4 = q[0] - n1, q[1] - n2, q[2] - n3, q[3] - n4
                        d = e1_ * e1_ + e2 * e2 + e3 * e3 + e4 * e4
                        if best is None or d < best_d:
                            best, best_d = len(raw), d
                raw.append((q, ok, branch))
        joints = chain.joints
        if best is not None:
            return IKResult(raw, joints, best, True, None)
        where = f"at pitch {math.degrees(pitch):.1f}° ({pitch:.4f} rad)"
        if not raw:
            how = "beyond reach" if dist > self.reach[1] else "too close to joint 2 (inside the inner reach)"
            by = f"{_num(miss * 1000, 1)} mm" if miss < 1e6 else f"{miss:.4g} m"
            reason = f"target ({_num(x, 4)}, {_num(y, 4)}, {_num(z, 4)}) m is {by} {how} {where}"
            return IKResult(raw, joints, None, False, reason)
        result = IKResult(raw, joints, None, True, None)
        mildest = min(result.solutions, key=lambda s: max(v.excess for v in s.violations))
        worst = max(mildest.violations, key=lambda v: v.excess)
        result.reason = (
            f"all {len(raw)} solutions {where} break joint limits; in the closest ({mildest.branch}), "
            + worst.describe()
        )
        return result

    def _solver_lines(self, chain: Chain, near: str) -> list[str]:
        """The body of :meth:`fast_solver`'s function (4 spaces in), for floats ``x, y, z, pitch``
        and the name ``near`` of the sequence of 4 the answer should be near; it returns the
        :class:`IKResult`."""
        s1, s3, s4, L2, a2, a3, lo, hi, k, x1, y1, psi0, pitch0, a4c, L4, r2, z2 = self._c
        bounds = chain.bounds
        pi = math.pi
        r = repr
        sign = {1.0: "", -1.0: "-"}
        # the constants folded where they are 0 or 1: x - 0.0 and 1.0 * x are x exactly; x + 0.0
        # and 0.0 - x are x and -x up to the sign of a zero, which moves no angle off its turn
        lines = [
            f"    n1, n2, n3, n4 = {near}",
            f"    dx, dy = {_minus('x', x1)}, {_minus('y', y1)}",
            "    rho = hypot(dx, dy)",
            f"    theta = {_plus(_times(s1, 'n1'), psi0)} if rho < {r(ON_AXIS)} else atan2(dy, dx)",
            f"    beta = {_minus('pitch', pitch0)}",
            f"    a4 = {_from(a4c, 'beta')}",
            f"    rt = {_plus(_times(L4, 'cos(a4)'), r2)}",
            f"    dz = {_minus('z - ' + _times(L4, 'sin(a4)'), z2)}",
            "    raw = []",
            "    best = None",
            "    best_d = inf",
        ]
        always = [False] * 4  # joint j within its limits whatever its value in (-pi, pi]

        def wrapped(v: str, j: int, indent: str) -> list[str]:
            """The wrap of ``v`` and the check of joint ``j``'s limits, setting ``ok{j}``."""
            lo_, hi_ = bounds[j]
            if lo_ <= -pi and pi <= hi_:  # a whole turn: any wrapped value is allowed
                always[j] = True
                return [f"{indent}if not -pi < {v} <= pi:", f"{indent}    {v} = wrap({v})"]
            if -pi < lo_ and hi_ <= pi:  # within the limits: within (-pi, pi] already
                return [
                    f"{indent}ok{j} = {r(lo_)} <= {v} <= {r(hi_)}",
                    f"{indent}if not ok{j} and not -pi < {v} <= pi:",
                    f"{indent}    {v} = wrap({v})",
                    f"{indent}    ok{j} = {r(lo_)} <= {v} <= {r(hi_)}",
                ]
            return [
                f"{indent}if not -pi < {v} <= pi:",
                f"{indent}    {v} = wrap({v})",
                f"{indent}ok{j} = {r(lo_)} <= {v} <= {r(hi_)}",
            ]

        for side, rho, names in (("0.0", "rho", _FRONT), ("pi", "-rho", _BACK)):
            lines += [
                f"    dr = {rho} - rt",
                "    D = hypot(dr, dz)",
                "    if D < 1e-300:",
                "        D = 1e-300",
                # max(D - hi, lo - D) <= tolerance, as two comparisons
                f"    if D - {r(hi)} <= {r(REACH_TOLERANCE)} and {r(lo)} - D <= {r(REACH_TOLERANCE)}:",
                f"        q1 = {_times(s1, '(' + _minus(f'theta + {side}' if side != '0.0' else 'theta', psi0) + ')')}",
                *wrapped("q1", 0, "        "),
                "        e1 = q1 - n1",
                "        d1 = e1 * e1",
                f"        cg = (D * D + {r(k)}) / ({r(2.0 * L2)} * D)",
                "        cg = -1.0 if cg < -1.0 else 1.0 if cg > 1.0 else cg",
                "        sg = sqrt(1.0 - cg * cg)",
                "        g2 = atan2(sg, cg)",
                f"        g3 = atan2({r(L2)} * sg, D - {r(L2)} * cg)",
                "        delta = atan2(dz, dr)",
                f"        a2d = {_from(a2, 'delta')}",
                "        if dr >= 0.0:",
                "            up2, up3 = g2, g3",
                "        else:",
                "            up2, up3 = -g2, -g3",
            ]
            for e, branch, indent in (("", names[0], "        "), ("-", names[1], "            ")):
                if e:
                    lines.append("        if g2 > 1e-12:  # a straight elbow gives one solution, not two equal ones")
                plus, minus = ("+", "-") if e else ("-", "+")
                lines += [
                    f"{indent}q2 = a2d {plus} up2",
                    # q3 = s3 * tilt3 (written in place when s3 = 1), q4 = s4 * (beta - q2 - tilt3)
                    *(
                        [
                            f"{indent}q3 = {_from(a3, 'q2')} - delta {minus} up3",
                            f"{indent}q4 = {sign[s4]}(beta - q2 - q3)",
                        ]
                        if s3 == 1.0
                        else [
                            f"{indent}tilt3 = {_from(a3, 'q2')} - delta {minus} up3",
                            f"{indent}q3 = {sign[s3]}tilt3",
                            f"{indent}q4 = {sign[s4]}(beta - q2 - tilt3)",
                        ]
                    ),
                ]
                for j, v in ((1, "q2"), (2, "q3"), (3, "q4")):
                    lines += wrapped(v, j, indent)
                allowed = " and ".join(f"ok{j}" for j in range(4) if not always[j]) or "True"
                lines += [
                    f"{indent}if {allowed}:",
                    f"{indent}    e2, e3, e4 = q2 - n2, q3 - n3, q4 - n4",
                    f"{indent}    d = d1 + e2 * e2 + e3 * e3 + e4 * e4",
                    f"{indent}    if best is None or d < best_d:",
                    f"{indent}        best, best_d = len(raw), d",
                    f"{indent}    raw.append(([q1, q2, q3, q4], True, {branch!r}))",
                    f"{indent}else:",
                    f"{indent}    raw.append(([q1, q2, q3, q4], False, {branch!r}))",
                ]
        lines += [
            "    if best is None:  # no allowed solution: the general path says why",
            f"        return solve(chain, x, y, z, pitch, {near})",
            "    return IKResult(raw, joints, best, True, None)",
        ]
        return lines

    @staticmethod
    def _functions(chain: Chain, solve: Any) -> dict[str, Any]:
        """The globals of the generated solvers."""
        return {
            "hypot": math.hypot,
            "atan2": math.atan2,
            "cos": math.cos,
            "sin": math.sin,
            "sqrt": math.sqrt,
            "wrap": _wrap,
            "pi": math.pi,
            "inf": math.inf,
            "IKResult": IKResult,
            "joints": chain.joints,
            "solve": solve,
            "chain": chain,
        }

    def fast_solver(self, chain: Chain) -> Any:
        """:meth:`solve` for ``chain`` as generated straight-line Python: ``f(x, y, z, pitch, near)``
        (floats, ``near`` a sequence of 4) to the same :class:`IKResult`. The geometry and the limits
        are constants in the code, the two sides and two elbows are written out, and a joint whose
        limits lie within (-pi, pi] is checked against them before it is wrapped (a value within
        them needs no wrap). When no solution is allowed it returns what :meth:`solve` returns
        (that path builds the reason), and always for a joint range wider than (-pi, pi]."""
        from robokin.chain_codegen import exec_function

        if chain.wide_range:  # a turn away may be in range: the general path
            lines = ["def solve1(x, y, z, pitch, near):", "    return solve(chain, x, y, z, pitch, near)"]
        else:
            lines = ["def solve1(x, y, z, pitch, near):", *self._solver_lines(chain, "near")]
        return exec_function("solve1", "\n".join(lines) + "\n", self._functions(chain, self.solve))

    def fast_entry(self, chain: Chain, home: list[float], general: Any) -> Any:
        """A robot's whole ``ik`` for its common call, as generated Python with ``Robot.ik``'s
        signature: a list of 3 finite numbers, a float pitch in ``(-pi, pi]``, ``near`` None (then
        ``home``) or a list of 4 finite numbers, no rotation, mask or numeric keywords, and a solver
        that may be the closed form, answered by :meth:`fast_solver`'s code inline; anything else
        by ``general`` (``Robot.ik`` itself), with the same arguments. None for a joint range wider
        than (-pi, pi] (the general path answers those)."""
        from robokin.chain_codegen import exec_function

        if chain.wide_range:
            return None
        call = "general(target, pitch, near=near, q0=q0, solver=solver, rotation=rotation, mask=mask, **numeric)"
        lines = [
            'def ik(target, pitch=None, *, near=None, q0=None, solver="auto", rotation=None, mask=None, **numeric):',
            "    if (",
            "        numeric",
            "        or type(target) is not list",
            "        or type(pitch) is not float",
            "        or len(target) != 3",
            "        or rotation is not None",
            "        or mask is not None",
            '        or not (solver == "auto" or solver == "closed-form")',
            "        or not -pi < pitch <= pi",
            "    ):",
            f"        return {call}",
            "    try:",
            "        if near is None:",
            "            nr = home",
            "        elif type(near) is list and len(near) == 4 and isfinite(fsum(near)):",
            "            nr = near",
            "        else:",
            f"            return {call}",
            "        x, y, z = target",
            "        if isfinite(x + y + z):  # a finite sum => every value is a finite number",
            "            x, y, z = float(x), float(y), float(z)",
            *("        " + line for line in self._solver_lines(chain, "nr")),
            "    except (TypeError, ValueError, OverflowError):",
            "        pass",
            f"    return {call}",
        ]
        env = self._functions(chain, self.solve)
        env.update(general=general, home=list(home), isfinite=math.isfinite, fsum=math.fsum)
        return exec_function("ik", "\n".join(lines) + "\n", env)

    # ------------------------------------------------------------------ many targets
    def solve_batch(self, chain: Chain, xyz: Array, pitch: Array, near: Array) -> IKBatch:
        """Vectorised :meth:`solve`: ``xyz (N, 3)``, ``pitch (N,)``, ``near (N, 4)``.

        Targets are processed in chunks so that the temporaries stay in cache.
        """
        from robokin import accel

        if accel.enabled():
            out = accel.kinematics().ik_batch(
                self, np.array(chain.bounds), chain.wide_range, xyz, pitch, near, ON_AXIS, REACH_TOLERANCE
            )
            return IKBatch(*out)
        t0 = time.perf_counter()
        result = self._solve_numpy(chain, xyz, pitch, near)
        accel.spent(time.perf_counter() - t0)
        return result

    def _solve_numpy(self, chain: Chain, xyz: Array, pitch: Array, near: Array) -> IKBatch:
        """:meth:`solve_batch` on NumPy arrays (the reference)."""
        N = xyz.shape[0]
        q = np.empty((N, 4, 4))
        reach = np.empty((N, 4), dtype=bool)
        inside = np.empty((N, 4), dtype=bool)
        best = np.empty((N, 4))
        has = np.empty(N, dtype=bool)
        miss = np.empty(N)
        for a in range(0, N, CHUNK):
            b = min(a + CHUNK, N)
            self._solve_chunk(
                chain, xyz[a:b], pitch[a:b], near[a:b], q[a:b], reach[a:b], inside[a:b], best[a:b], has[a:b], miss[a:b]
            )
        return IKBatch(q, reach, inside, best, has, miss)

    def _solve_chunk(
        self,
        chain: Chain,
        xyz: Array,
        pitch: Array,
        near: Array,
        q_out: Array,
        reach_out: Array,
        inside_out: Array,
        best_out: Array,
        has_out: Array,
        miss_out: Array,
    ) -> None:
        cands, misses, _ = self._solve(xyz[:, 0], xyz[:, 1], xyz[:, 2], pitch, near[:, 0])
        near = np.clip(near, -1e150, 1e150)  # a huge near: finite distances (all tie, as in solve())
        bounds, wide = chain.bounds, chain.wide_range
        best_d = np.full(len(xyz), np.inf)
        best_k = np.zeros(len(xyz), dtype=np.intp)
        wrapped: dict[int, Array] = {}  # q1 is one array for both elbows of a side: wrap it once
        for k, (*angles, ok) in enumerate(cands):
            inside = ok.copy()
            d = np.zeros(len(xyz))
            for j, (v, (lo, hi)) in enumerate(zip(angles, bounds, strict=True)):
                w = wrapped.get(id(v)) if j == 0 else None
                if w is None:
                    w = wrap_angle(v)
                    if wide:
                        w = np.where(w < lo, w + 2.0 * math.pi, w)
                        w = np.where(w > hi, w - 2.0 * math.pi, w)
                    if j == 0:
                        wrapped[id(v)] = w
                inside &= (w >= lo) & (w <= hi)
                d += (w - near[:, j]) ** 2
                q_out[:, k, j] = w
            reach_out[:, k] = ok
            inside_out[:, k] = inside
            d[~inside] = np.inf
            better = d < best_d
            best_d = np.where(better, d, best_d)
            best_k = np.where(better, k, best_k)
        has_out[:] = np.isfinite(best_d)
        best_out[:] = q_out[np.arange(len(xyz)), best_k]
        best_out[np.logical_not(has_out)] = np.nan
        q_out[np.logical_not(reach_out)] = np.nan  # a branch that does not reach has no angles
        miss_out[:] = np.where(reach_out.any(axis=1), 0.0, np.minimum(misses[0], misses[1]))
