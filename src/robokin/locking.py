"""One process at a time per arm: an advisory lock on a small file that holds the owner's PID.

Every backend takes a :class:`ResourceLock` when it connects and releases it when it closes, so
that a second ``robokin`` process driving the same arm gets one clear error ("in use by PID n")
instead of interleaving its motion with the first one's. The lock is ``fcntl.flock`` on a lock
file: the kernel drops it when its owner exits, however it exits, so the lock of a process that
died (``kill -9``, a crash, a power cut of the process) is taken over by the next one; the file
itself is removed on a clean release.

API for backends (the simulator uses :func:`sim_lock`)::

    from robokin.locking import serial_lock, ros_lock, ResourceLock, LockedError

    lock = serial_lock("/dev/ttyUSB0")        # DYNAMIXEL: one lock per serial port (symlinks
    lock.acquire()                            #   such as /dev/serial/by-id/... share it)
    ...                                       # raises LockedError (a BackendError, exit code 6)
    lock.release()                            #   when another process holds it

    with ros_lock("/arm_controller", graph="ROS_DOMAIN_ID 0"):   # ROS: one lock per controller
        ...                                                      #   name and ROS graph

    ResourceLock(path, "what it protects")    # any other resource: a lock file at ``path``

Call :meth:`ResourceLock.acquire` in ``Backend._connect`` before touching the hardware and
:meth:`ResourceLock.release` in ``Backend._close`` (and when ``_connect`` fails after acquiring).
A lock is per open file, not per process: two backends of one process on the same arm exclude
each other too. Lock files live in :func:`robokin.paths.lock_dir` (serial ports and ROS
controllers); the lock of the simulator of robot ``omx`` is ``sim-omx.lock``, next to its state
file (:func:`robokin.paths.state_path`).
"""

from __future__ import annotations

import errno
import fcntl
import hashlib
import os
import re
import sys
from pathlib import Path
from types import TracebackType

from robokin.errors import BackendError
from robokin.paths import lock_dir

#: attempts to lock when the lock file is replaced under us (a release in between)
_ATTEMPTS = 20


class LockedError(BackendError):
    """The resource is in use by another process (or another backend of this one)."""

    def __init__(self, message: str, pid: int | None) -> None:
        super().__init__(message)
        self.pid = pid


def _safe(name: str) -> str:
    """``name`` as a file name: odd characters replaced, and a long one cut and made unique with
    a hash (a file name has at most 255 bytes)."""
    safe = re.sub(r"[^A-Za-z0-9_.-]", "_", name).strip("._") or "resource"
    if len(safe) <= 100:
        return safe
    return f"{safe[:60]}-{hashlib.sha256(name.encode('utf-8', 'surrogateescape')).hexdigest()[:16]}"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return True


def read_holder(path: Path) -> tuple[int | None, str]:
    """``(pid, command)`` written in the lock file ``path``; ``(None, "")`` when unreadable."""
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return None, ""
    first, _, rest = text.partition("\n")
    try:
        pid = int(first.strip())
    except ValueError:
        return None, ""
    return (pid if pid > 0 else None), rest.strip()


class ResourceLock:
    """An exclusive, non-blocking advisory lock on the file ``path``, protecting ``resource``
    (named in the error: "the sim backend of omx is in use by PID 4242 (robokin move ...)")."""

    def __init__(self, path: str | Path, resource: str) -> None:
        self.path = Path(path)
        self.resource = resource
        self._fd: int | None = None
        #: the PID of a dead owner whose lock :meth:`acquire` took over, if any
        self.took_over: int | None = None

    @property
    def held(self) -> bool:
        return self._fd is not None

    def acquire(self) -> None:
        """Take the lock, or raise :class:`LockedError` naming the PID that holds it (or
        BackendError when the lock file cannot be created). Idempotent while held."""
        if self._fd is not None:
            return
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            for _ in range(_ATTEMPTS):
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except OSError as e:
                    os.close(fd)
                    if e.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                        raise self._in_use() from None
                    raise
                if self._same_file(fd):
                    self._own(fd)
                    return
                os.close(fd)  # released and removed between our open and our lock: again
        except OSError as e:
            raise BackendError(f"cannot lock {self.resource} with {self.path}: {e.strerror or e}") from None
        raise BackendError(f"cannot lock {self.resource} with {self.path}: it keeps being replaced")

    def _same_file(self, fd: int) -> bool:
        try:
            on_disk = os.stat(self.path)
        except FileNotFoundError:
            return False
        mine = os.fstat(fd)
        return (mine.st_dev, mine.st_ino) == (on_disk.st_dev, on_disk.st_ino)

    def _own(self, fd: int) -> None:
        pid, _ = read_holder(self.path)
        self.took_over = pid if pid is not None and pid != os.getpid() else None
        command = " ".join(os.path.basename(a) if i == 0 else a for i, a in enumerate(sys.argv))[:200]
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n{command}\n".encode(errors="replace"), 0)
        self._fd = fd

    def _in_use(self) -> LockedError:
        pid, command = read_holder(self.path)
        if pid is None:
            who = "another process (it is starting up or shutting down)"
        elif pid == os.getpid():
            who = f"this process (PID {pid}): close the other backend first"
        elif not _alive(pid):
            who = f"a process that inherited it from PID {pid}, which has exited"
        else:
            who = f"PID {pid}" + (f" ({command})" if command else "")
        return LockedError(f"{self.resource} is in use by {who}; wait for it to finish or stop it", pid)

    def release(self) -> None:
        """Remove the lock file and drop the lock (idempotent)."""
        fd, self._fd = self._fd, None
        if fd is None:
            return
        try:
            if self._same_file(fd):
                self.path.unlink(missing_ok=True)  # while still holding it: see acquire's check
        except OSError:
            pass
        finally:
            os.close(fd)  # closing drops the flock

    def __enter__(self) -> ResourceLock:
        self.acquire()
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.release()

    def __del__(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def _lock_dir(directory: Path | None) -> Path:
    return directory if directory is not None else lock_dir()


def sim_lock(state_file: Path, robot_name: str) -> ResourceLock:
    """The lock of the simulated arm whose state is ``state_file`` (``sim-omx.json`` ->
    ``sim-omx.lock`` next to it)."""
    return ResourceLock(state_file.with_suffix(".lock"), f"the simulated {robot_name} ({state_file})")


def serial_lock(port: str, directory: Path | None = None) -> ResourceLock:
    """The lock of a serial port; every name of the same device (symlinks) shares it."""
    real = os.path.realpath(port)
    return ResourceLock(_lock_dir(directory) / f"serial-{_safe(real)}.lock", f"the serial port {port}")


def ros_lock(controller: str, directory: Path | None = None, *, graph: str | None = None) -> ResourceLock:
    """The lock of a ROS controller (or action server) name on this machine; ``graph`` names the
    ROS graph it belongs to ("the master http://127.0.0.1:11311", "ROS_DOMAIN_ID 0"), so that the
    same name on two graphs has two locks."""
    name = "/" + controller.strip("/")
    if not graph:
        return ResourceLock(_lock_dir(directory) / f"ros-{_safe(name)}.lock", f"the ROS controller {name}")
    return ResourceLock(
        _lock_dir(directory) / f"ros-{_safe(graph)}-{_safe(name)}.lock", f"the ROS controller {name} on {graph}"
    )


__all__ = ["LockedError", "ResourceLock", "read_holder", "ros_lock", "serial_lock", "sim_lock"]
