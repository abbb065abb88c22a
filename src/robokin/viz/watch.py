"""What watches a simulated run: an observer of a :class:`~robokin.backends.sim.SimBackend`
(its ``observers``, called after every physics step) that can be started and stopped, or used
with ``with``. :class:`~robokin.viz.record.SimRecorder` and :class:`~robokin.viz.run_plot.RunSampler`
are ones."""

from __future__ import annotations

from types import TracebackType
from typing import TYPE_CHECKING, Self

if TYPE_CHECKING:
    from robokin.backends.sim import SimBackend


class SimWatch:
    """Attached to ``backend.observers`` between :meth:`start` and :meth:`stop`; a subclass
    implements ``__call__(t)`` (after each physics step) and :meth:`_begin` (before attaching)."""

    def __init__(self, backend: SimBackend) -> None:
        self.backend = backend
        self._attached = False

    def _begin(self) -> None:
        """Called by :meth:`start` before attaching (e.g. the first frame or sample); nothing by default."""

    def __call__(self, t: float) -> None:
        raise NotImplementedError

    def start(self) -> Self:
        """:meth:`_begin`, then watch every physics step (idempotent)."""
        if not self._attached:
            self._begin()
            self.backend.observers.append(self)
            self._attached = True
        return self

    def stop(self) -> None:
        """Stop watching (what was taken is kept)."""
        if self._attached:
            self.backend.observers.remove(self)
            self._attached = False

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None, tb: TracebackType | None) -> None:
        self.stop()
