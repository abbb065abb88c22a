"""One numeric IK start compiled by numba, when the accelerator is on (:mod:`robokin.accel`).

The function is :func:`robokin.ik.lm_loop_codegen.compiled_source`'s: the generated float loop of
the single solve (the same expressions, in the same order, as ``looper``'s ``start`` and ``run``),
compiled for one robot and one task. So a compiled start takes the same decisions and gives the
same answers as the pure-Python one (tested to 1e-12; the only difference can be the last bit of
``cos``, ``sin`` and ``atan2``, the C library's either way).

Compiling one kernel takes numba a few seconds, far more than the ~1 s the accelerator's switch
weighs (its kernels are compiled once per install), so the generated module is written to
:func:`cache_dir` under the hash of its text and numba caches the machine code next to it: a later
process loads it in milliseconds. A process only compiles a kernel it has not cached after it has
spent :data:`COMPILE_AFTER` seconds in pure-Python starts (rent or buy again), or when
:func:`prepare` asks for it; until then the pure-Python start runs. Nothing here imports numba
until a kernel is compiled or loaded.
"""

from __future__ import annotations

import hashlib
import os
import sys
import tempfile
import time
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any

from robokin.ik.lm_loop_codegen import compiled_source
from robokin.ik.problem import NumericModel
from robokin.ik.targets import Mask

#: seconds of pure-Python starts after which a process compiles a kernel it has not cached
COMPILE_AFTER = 2.0

Kernel = Callable[..., tuple[Any, ...]]

_spent = 0.0
_made: dict[str, Kernel] = {}  # by the name of the generated module


def spent(seconds: float) -> None:
    """Count ``seconds`` of pure-Python starts towards :data:`COMPILE_AFTER`."""
    global _spent
    _spent += seconds


def cache_dir() -> Path:
    """Where the generated modules and numba's cache of them live: ``$XDG_CACHE_HOME/robokin/lm``,
    else ``~/.cache/robokin/lm`` (created on first use)."""
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "robokin" / "lm"


def _source(model: NumericModel, mask: Mask) -> str:
    row = model.require_pitch() if mask == "position+pitch" else None
    return compiled_source(
        model.chain, mask, 1.0 / model.scale, model.pitch0, row, model.lower, model.upper, model.circular
    )


def _path(source: str) -> Path:
    return cache_dir() / f"lm_{hashlib.sha256(source.encode()).hexdigest()[:24]}.py"


def _write(path: Path, source: str) -> bool:
    """``source`` at ``path`` (atomically; an existing file has the same text); False when the
    directory is not writable."""
    if path.is_file():
        return True
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            f.write(source)
        os.replace(tmp, path)
    except OSError:
        return False
    return True


def _compile(model: NumericModel, mask: Mask, source: str, path: Path) -> Kernel:
    """The numba function of ``source`` (cached next to ``path`` when it can be written)."""
    made = _made.get(path.stem)
    if made is not None:  # the same kernel for another model of the same robot
        return made
    import numba

    cached = _write(path, source)
    # a module of its own in sys.modules: numba's cache finds the function's globals by module name
    name = f"robokin_generated_{path.stem}"
    module = sys.modules.get(name)
    if module is None:
        module = types.ModuleType(name)
        exec(compile(source, str(path) if cached else "<robokin lm>", "exec"), module.__dict__)  # noqa: S102
        sys.modules[name] = module
    ns = module.__dict__
    n, k = model.n, {"pose": 12, "position": 3, "position+pitch": 4}[mask]
    na = n * (n + 1) // 2
    f9, f3 = "UniTuple(float64, 9)", "UniTuple(float64, 3)"
    ns["near_pi_axis"] = numba.njit(f"{f3}({f9}, float64, {f3})", cache=cached, nogil=True)(ns["near_pi_axis"])
    result = f"Tuple(({'float64, ' * (n + 3)}int64, int64))"
    args = (
        f"UniTuple(float64, {n}), UniTuple(float64, {k}), UniTuple(float64, {na + n}), "
        "float64, float64, float64, float64, float64, int64, int64, int64, int64, float64, float64, boolean"
    )
    fn: Kernel = numba.njit(f"{result}({args})", cache=cached, nogil=True)(ns["lm"])
    if cached:
        _marker(path).touch()
    _made[path.stem] = fn
    return fn


def _marker(path: Path) -> Path:
    return path.with_suffix(".compiled")


def kernel(model: NumericModel, mask: Mask, force: bool = False) -> Kernel | None:
    """The compiled start of ``model`` and ``mask``: loaded when numba has it cached, compiled
    when ``force`` or past :data:`COMPILE_AFTER`; else None (run the pure-Python start)."""
    slot = model.compiled.get(mask)
    if slot is not None and slot[1] is not None:
        return slot[1]
    source = _source(model, mask) if slot is None else slot[0]
    path = _path(source)
    fn: Kernel | None = None
    if force or _spent >= COMPILE_AFTER or (slot is None and _marker(path).is_file()):
        fn = _compile(model, mask, source, path)
    model.compiled[mask] = (source, fn)
    return fn


def prepare(model: NumericModel, mask: Mask = "pose") -> None:
    """Compile (or load) the kernel of ``model`` and ``mask`` now: for a process that will make
    many single solves with the accelerator on and wants no pure-Python warm-up."""
    kernel(model, mask, force=True)


def timed_python(run: Callable[[], tuple[Any, ...]]) -> tuple[Any, ...]:
    """``run()``, its time counted towards :data:`COMPILE_AFTER`."""
    t0 = time.perf_counter()
    try:
        return run()
    finally:
        spent(time.perf_counter() - t0)
