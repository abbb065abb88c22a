"""Code generation for the numeric solver: one whole Levenberg-Marquardt start as one function, on Python floats.

The loop of :func:`robokin.ik.numeric.iterate`, with the step (freeze joints on a limit, LDL^T
solve, scale to :data:`~robokin.ik.settings.MAX_STEP`, clip into the box), the evaluation at the
trial (kernel and residual) and the normal equations written out inline from the pieces of
:mod:`robokin.ik.lm_codegen`: the state lives in local variables, no tuple is built per step, and
``A`` and ``g`` are only formed for accepted steps. The arithmetic is that of the vector path
(:mod:`robokin.ik.numeric_batch`), expression for expression.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from robokin.chain import Chain
from robokin.chain_codegen import exec_function
from robokin.ik import settings
from robokin.ik.lm_codegen import environment, evaluation_lines, ldl_lines, upper_index


def _indent(lines: Sequence[str], by: int) -> list[str]:
    pad = " " * by
    return ["\n".join(pad + part for part in line.split("\n")) for line in lines]


def _step(
    n: int,
    a_names: Sequence[str],
    g_names: Sequence[str],
    lower: Sequence[float],
    upper: Sequence[float],
    circular: Sequence[bool],
    stationary: str,
) -> list[str]:
    """The lines of one step from ``z`` (the accepted ``q``) with ``A``, ``g`` and ``lam``: the
    trial ``v0 ..`` and the predicted decrease ``pred``, ending the start with the statement
    ``stationary`` when the step is below ``STEP_MIN``."""
    na = n * (n + 1) // 2
    index = upper_index(n)
    boxed = [i for i in range(n) if not circular[i]]
    direct = ldl_lines(n, lambda i, j: a_names[index[i, j]], g_names.__getitem__, "d")
    direct.append("    dg = " + " + ".join(f"d{i} * g{i}" for i in range(n)))
    body: list[str] = []
    if boxed:  # a joint on a limit that g pushes outward holds still: its row of A is I's, its g 0
        for i in boxed:
            body.append(f"    f{i} = (z{i} <= {lower[i]!r} and g{i} < 0.0) or (z{i} >= {upper[i]!r} and g{i} > 0.0)")
        held = [f"    {', '.join(f'w{k}' for k in range(na))}, = {', '.join(a_names)}"]
        held.append(f"    {', '.join(f'h{i}' for i in range(n))}, = {', '.join(g_names)}")
        for i in boxed:
            zero = "".join(f"w{index[i, j]} = " for j in range(n) if j != i)
            held.append(f"    if f{i}:\n        {zero}h{i} = 0.0\n        w{index[i, i]} = 1.0 - lam")
        held += ldl_lines(n, lambda i, j: f"w{index[i, j]}", "h{}".format, "d")
        held.append("    dg = " + " + ".join(f"d{i} * h{i}" for i in range(n)))
        body.append("    if " + " or ".join(f"f{i}" for i in boxed) + ":")
        body += _indent(held, 4)
        body.append("    else:")
        body += _indent(direct, 4)
    else:
        body += direct
    body.append("    dm = abs(d0)")
    for i in range(1, n):
        body.append(f"    x = abs(d{i})\n    if x > dm:\n        dm = x")
    body.append("    sc = MAX_STEP / dm if dm > MAX_STEP else 1.0")
    body.append("    dd = " + " + ".join(f"d{i} * d{i}" for i in range(n)))
    body.append("    pred = sc * dg - 0.5 * sc * sc * (dg - lam * dd)")
    for i in range(n):
        body.append(f"    v{i} = z{i} + sc * d{i}")
        if not circular[i]:
            lo, hi = repr(lower[i]), repr(upper[i])
            body.append(f"    if v{i} < {lo}:\n        v{i} = {lo}\n    elif v{i} > {hi}:\n        v{i} = {hi}")
    body.append("    big = abs(v0 - z0)")
    for i in range(1, n):
        body.append(f"    x = abs(v{i} - z{i})\n    if x > big:\n        big = x")
    body.append(f"    if big <= STEP_MIN:\n        {stationary}")
    return body


def looper(
    chain: Chain,
    mask: str,
    weight: float,
    pitch0: float,
    pitch_row: Sequence[float] | None,
    lower: Sequence[float],
    upper: Sequence[float],
    circular: Sequence[bool],
) -> tuple[Callable[..., tuple[Any, ...]], Callable[..., tuple[Any, ...]]]:
    """``(run, start)``, both returning ``(q, E, ep, eo, it, converged, why)`` when the start ends.

    ``run(q, t, E, ep, eo, ag, lam, nu, slow, flat, it, limit, tol, tol_a)`` steps on from an
    evaluated state (the fields of :class:`robokin.ik.numeric.State`); ``start(q, t, limit, tol,
    tol_a)`` evaluates ``q`` first (a new start: damping ``LAM_INIT`` times the largest diagonal
    entry of ``A``)."""
    n = chain.dof
    na = n * (n + 1) // 2
    index = upper_index(n)
    head, normal, outs = evaluation_lines(
        chain, mask, weight, pitch0, pitch_row, False, qsrc="v{}".format, out=("Et", "ept", "eot")
    )
    z = [f"z{i}" for i in range(n)]
    a_names, g_names = outs[:na], outs[na:]
    state = f"[{', '.join(z)}]"

    def done(converged: bool, why: str) -> str:
        return f"return {state}, E, ep, eo, it, {converged}, {why!r}"

    body = _step(n, a_names, g_names, lower, upper, circular, done(False, "stationary"))
    body.append("    it += 1")
    body += head
    body.append("    if Et < E:")
    accept = [
        "    rho = (E - Et) / pred if pred > 0.0 else 0.0",
        "    slow = slow + 1 if E - Et < SLOW * E else 0",
        "    flat = flat + 1 if pred < FLAT * E else 0",
        f"    {', '.join(z)}, = {', '.join(f'v{i}' for i in range(n))}",
        "    E, ep, eo = Et, ept, eot",
        f"    if ep <= tol and eo <= tol_a:\n        {done(True, '')}",
        f"    if slow >= SLOW_STEPS or flat >= FLAT_STEPS:\n        {done(False, 'local minimum')}",
        *normal,
        "    uu = 2.0 * rho - 1.0",
        "    lam = max(lam * max(LAM_DOWN, 1.0 - uu * uu * uu), LAM_MIN)",
        "    nu = 2.0",
    ]
    body += _indent(accept, 4)
    body.append("    else:")
    body += _indent(
        ["    lam *= nu", "    nu *= 2.0", f"    if lam > LAM_MAX:\n        {done(False, 'no descent')}"], 4
    )
    loop = ["    while it < limit:", *_indent(body, 4), f"    {done(False, 'iterations')}"]
    run = ["def run(q, t, E, ep, eo, ag, lam, nu, slow, flat, it, limit, tol, tol_a):"]
    run += [f"    {', '.join(z)}, = q", f"    {', '.join(outs)}, = ag", *loop]
    start = ["def start(q, t, limit, tol, tol_a):", f"    {', '.join(z)}, = q"]
    start.append(f"    {', '.join(f'v{i}' for i in range(n))}, = q")
    start += head
    start += [
        "    E, ep, eo = Et, ept, eot",
        "    it = 0",
        f"    if ep <= tol and eo <= tol_a:\n        {done(True, '')}",
    ]
    start += normal
    diagonal = [a_names[index[i, i]] for i in range(n)]
    largest = f"max({', '.join(diagonal)})" if n > 1 else diagonal[0]
    start += [f"    lam = max(LAM_INIT * {largest}, LAM_MIN)", "    nu = 2.0", "    slow = flat = 0", *loop]
    env = environment(False)
    for name in ("MAX_STEP", "STEP_MIN", "SLOW", "SLOW_STEPS", "FLAT", "FLAT_STEPS", "LAM_DOWN", "LAM_MIN", "LAM_MAX"):
        env[name] = getattr(settings, name)
    env["LAM_INIT"] = settings.LAM_INIT
    return exec_function("run", "\n".join(run) + "\n", env), exec_function("start", "\n".join(start) + "\n", env)


#: why a compiled start ended, by the code it returns (0: it met the tolerances)
WHY = ("", "stationary", "local minimum", "no descent", "iterations")

_NEAR_PI = """\
def near_pi_axis(m, c, v):
    d0 = m[0]
    d1 = m[4]
    d2 = m[8]
    i = 0 if d0 >= d1 and d0 >= d2 else (1 if d1 >= d2 else 2)
    one_c = 1.0 - c
    ai = sqrt(max(m[4 * i] - c, 0.0) / one_c)
    a0 = ai if i == 0 else (m[i] + m[3 * i]) * 0.5 / (one_c * ai)
    a1 = ai if i == 1 else (m[3 + i] + m[3 * i + 1]) * 0.5 / (one_c * ai)
    a2 = ai if i == 2 else (m[6 + i] + m[3 * i + 2]) * 0.5 / (one_c * ai)
    if a0 * v[0] + a1 * v[1] + a2 * v[2] < 0.0:
        return -a0, -a1, -a2
    return a0, a1, a2
"""


def compiled_source(
    chain: Chain,
    mask: str,
    weight: float,
    pitch0: float,
    pitch_row: Sequence[float] | None,
    lower: Sequence[float],
    upper: Sequence[float],
    circular: Sequence[bool],
) -> str:
    """The source of a module for numba (:mod:`robokin.ik.lm_compiled`): the constants of
    :mod:`robokin.ik.settings` and :mod:`robokin.ik.residual` as literals, ``near_pi_axis`` (the
    formula of :func:`robokin.ik.residual.near_pi_axis`) and

    ``lm(q, t, ag, E, ep, eo, lam, nu, slow, flat, it, limit, tol, tol_a, fresh)``, one start of
    :func:`looper`'s loop with the same expressions in the same order: with ``fresh`` it evaluates
    ``q`` first, as ``start`` does (the state arguments are then unused), else it steps on from the
    state, as ``run`` does. ``q``, ``t`` and ``ag`` are tuples of floats. It returns
    ``(*q, E, ep, eo, it, code)``, ``code`` an index of :data:`WHY`. The kernel's expressions appear
    once (numba's compile time grows with the code)."""
    n = chain.dof
    na = n * (n + 1) // 2
    index = upper_index(n)
    head, normal, outs = evaluation_lines(
        chain, mask, weight, pitch0, pitch_row, False, qsrc="v{}".format, out=("Et", "ept", "eot")
    )
    z = [f"z{i}" for i in range(n)]
    a_names, g_names = outs[:na], outs[na:]

    def done(code: int) -> str:
        return f"return ({', '.join(z)}, E, ep, eo, it, {code})"

    step = _step(n, a_names, g_names, lower, upper, circular, done(WHY.index("stationary")))
    diagonal = [a_names[index[i, i]] for i in range(n)]
    largest = f"max({', '.join(diagonal)})" if n > 1 else diagonal[0]
    converged = f"    if ep <= tol and eo <= tol_a:\n        {done(0)}"
    body = [
        "    if not fresh:",
        f"        if it >= limit:\n            {done(WHY.index('iterations'))}",
        *_indent(step, 4),
        "        it += 1",
        *head,
        "    if fresh:",
        *_indent(["    E, ep, eo = Et, ept, eot", "    it = 0", converged], 4),
        "    elif Et < E:",
        *_indent(
            [
                "    rho = (E - Et) / pred if pred > 0.0 else 0.0",
                "    slow = slow + 1 if E - Et < SLOW * E else 0",
                "    flat = flat + 1 if pred < FLAT * E else 0",
                f"    {', '.join(z)}, = {', '.join(f'v{i}' for i in range(n))}",
                "    E, ep, eo = Et, ept, eot",
                converged,
                f"    if slow >= SLOW_STEPS or flat >= FLAT_STEPS:\n        {done(WHY.index('local minimum'))}",
            ],
            4,
        ),
        "    else:",
        "        lam *= nu",
        "        nu *= 2.0",
        f"        if lam > LAM_MAX:\n            {done(WHY.index('no descent'))}",
        "        continue",
        *normal,
        "    if fresh:",
        f"        lam = max(LAM_INIT * {largest}, LAM_MIN)",
        "        nu = 2.0",
        "        slow = flat = 0",
        "        fresh = False",
        "    else:",
        "        uu = 2.0 * rho - 1.0",
        "        lam = max(lam * max(LAM_DOWN, 1.0 - uu * uu * uu), LAM_MIN)",
        "        nu = 2.0",
    ]
    env = environment(False)
    consts = {k: env[k] for k in ("SIN_EPS", "TAU", "PI")}
    for name in ("MAX_STEP", "STEP_MIN", "SLOW", "SLOW_STEPS", "FLAT", "FLAT_STEPS", "LAM_INIT", "LAM_DOWN",
                 "LAM_MIN", "LAM_MAX"):  # fmt: skip
        consts[name] = getattr(settings, name)
    lines = [
        f"# robokin: the Levenberg-Marquardt start of a {n}-joint chain, task {mask!r} (generated, for numba)",
        "from math import atan2, cos, sin, sqrt",
        "",
        *(f"{k} = {v!r}" for k, v in consts.items()),
        "",
        "",
        _NEAR_PI,
        "",
        "def lm(q, t, ag, E, ep, eo, lam, nu, slow, flat, it, limit, tol, tol_a, fresh):",
        f"    {', '.join(z)}, = q",
        f"    {', '.join(outs)}, = ag",
        f"    {', '.join(f'v{i}' for i in range(n))}, = q",
        "    while True:",
        *_indent(body, 4),
    ]
    return "\n".join(lines) + "\n"
