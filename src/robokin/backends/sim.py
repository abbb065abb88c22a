"""The MuJoCo simulator backend (the ``sim`` extra; robokin's default backend).

The model is generated from the robot in its world (:mod:`robokin.backends.mjcf`): its collision
shapes, the table and the obstacles of ``robot.world`` (a robot's scene, e.g. from
``robokin.connect("sim", scene=Scene(...))`` or a scene file), and contacts on between the pairs
robokin's collision check measures, so what the check refuses is what the physics would collide.
Each joint is driven in one of two ways (``mode``, :data:`MODES`):

* ``"servo"``: the robot file's servo (an XM430-W350 on each OMX joint), as
  :mod:`robokin.backends.servo` describes: its position controller in its own units at every
  physics step, fed goals at its ``control_rate`` (100 Hz) one cycle late, driving the
  torque-speed line through armature and friction, with no gravity compensation: the arm sags
  and can stall as the real one does;
* ``"ideal"``: a PD servo that tracks the trajectory's position and velocity, tuned from the
  model's own inertia (natural frequency :data:`SERVO_HZ`, critically damped), gravity
  compensated through the actuators, no torque limit: for teaching, or robots without servo data.

Physics runs as fast as the computer allows unless ``realtime=True``.

After every command the arm's joints and gripper are saved (:mod:`robokin.backends.state`), so
that the next ``robokin`` command finds the arm where the last one left it. The state is the arm's
alone, whatever the scene: a scene is given with each connection, never saved.

Optional extras, off by default: a *scene builder* around the arm (a :data:`Scene`: a function
that turns the arm's tuned MJCF into the scene's, handed in by whoever wants it, e.g. the
pick-and-place task's free cube), a *recorder* called with MuJoCo's tool site at every physics
step of a move, and *teach mode* (:meth:`SimBackend.set_torque`; with the torque off the arm does
not execute trajectories and is moved "by hand" with :meth:`SimBackend.guide`).

The model is built once per connection from the robot (and its world) the backend was made with:
a task that checks its moves against another world for a while (:meth:`Backend.world`, the
pick-and-place cube as an obstacle) changes what is checked, not the physics.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from robokin import extras
from robokin.backends.base import Backend, Execution, Progress
from robokin.backends.mjcf import DEFAULT_TIMESTEP, FINGERS, TOOL_SITE, mjcf
from robokin.backends.servo import ServoBank
from robokin.backends.state import SimState, clear_state, load_state, remove_orphans, save_state
from robokin.errors import BackendError, InputError
from robokin.geometry import Array
from robokin.locking import ResourceLock, sim_lock
from robokin.model import Robot, Servo
from robokin.motion.trajectory import Trajectory
from robokin.paths import state_path

#: servo natural frequency (Hz): how stiffly each joint tracks the plan
SERVO_HZ = 12.0
#: physics steps between two checks for cancellation (and progress reports)
CHECK_EVERY = 5
#: a move has settled when every joint is this close to its goal (rad or m) ...
SETTLED_POSITION = 2e-5
#: ... and moves slower than this (rad/s or m/s)
SETTLED_VELOCITY = 2e-4
#: the longest a move may take to settle after its trajectory ends (s of simulated time)
SETTLE_TIME = 1.0
#: with the servo model, a move has settled when every joint has moved slower than
#: :data:`SETTLED_VELOCITY` for this long (s)
SERVO_STILL_TIME = 0.05
#: a scene builder around the arm: ``scene(robot, xml)`` is the MJCF the simulator runs, given
#: ``xml``, the arm's own tuned MJCF in its world (:func:`tuned_mjcf`: the table, the obstacles and
#: contacts are already there); it adds what robokin's check does not model, e.g. a free cube
Scene = Callable[[Robot, str], str]

#: called at every physics step of a move with the trajectory's time (s) and the tool site's
#: position (3,) in the world (m) at that time
Recorder = Callable[[float, Array], None]

#: called as ``observer(t)`` after every physics step the backend takes (a move, the settling after
#: it, a gripper command), with ``t`` the simulated time (s, MuJoCo's ``data.time``); it reads what
#: it wants from :attr:`SimBackend.model` and :attr:`SimBackend.data` (``qpos`` is the state after
#: the step, ``actuator_force`` the step's forces; kinematics such as ``xpos`` are those at the
#: step's start until ``mj_kinematics`` is called) and must not change them
Observer = Callable[[float], None]


#: what needs MuJoCo, as its error says
NEEDS_MUJOCO = "the simulator"


def _mujoco() -> Any:
    """MuJoCo, imported on first use (:class:`~robokin.errors.MissingExtraError` without it)."""
    return extras.require("mujoco", NEEDS_MUJOCO, "sim")


def _full_inertia(mj: Any, m: Any, d: Any, out: Array) -> None:
    """The joint-space inertia matrix into ``out`` (nv, nv), with MuJoCo 4's signature or 3's."""
    if hasattr(d, "qM"):
        mj.mj_fullM(m, out, d.qM)
    else:
        mj.mj_fullM(m, d, out)


def _compile(mj: Any, robot: Robot, xml: str) -> Any:
    try:
        return mj.MjModel.from_xml_string(xml)
    except ValueError as e:
        raise BackendError(f"MuJoCo cannot build a model of {robot.name}: {e}") from None


def servo_gains(robot: Robot, *, timestep: float = DEFAULT_TIMESTEP) -> dict[str, tuple[float, float]]:
    """``(kp, kv)`` of each joint's (and finger's) servo: natural frequency :data:`SERVO_HZ`,
    critically damped, for the largest diagonal inertia the joint sees over a few postures."""
    mj = _mujoco()
    m = _compile(mj, robot, mjcf(robot, timestep=timestep))
    d = mj.MjData(m)
    names = list(robot.joint_names) + (list(FINGERS) if robot.gripper is not None else [])
    qadr = [m.joint(n).qposadr[0] for n in robot.joint_names]
    vadr = [m.joint(n).dofadr[0] for n in names]
    postures = [initial_configuration(robot), *robot.random_configurations(8, np.random.default_rng(0))]
    inertia = np.zeros(m.nv)
    full = np.zeros((m.nv, m.nv))
    for q in postures:
        d.qpos[qadr] = q
        mj.mj_forward(m, d)
        _full_inertia(mj, m, d, full)
        inertia = np.maximum(inertia, np.diag(full))
    w = 2.0 * math.pi * SERVO_HZ
    return {n: (float(inertia[a] * w * w), float(2.0 * inertia[a] * w)) for n, a in zip(names, vadr, strict=True)}


#: the simulator's models of the servos: the robot file's servos (the default where it names them
#: for every joint), or ideal ones (gravity compensated, stiff, no torque limit)
MODES = ("servo", "ideal")
#: the model a simulator runs unless told (``"servo"`` needs every joint's servo in the robot file)
DEFAULT_MODE = "servo"


def sim_mode(robot: Robot, mode: str | None = None) -> str:
    """``mode`` checked (:data:`MODES`), or the default: :data:`DEFAULT_MODE`, ``"ideal"`` for a
    robot file that does not give every joint a servo."""
    known = all(s is not None for s in robot.servos)
    if mode is None:
        return "servo" if known and DEFAULT_MODE == "servo" else "ideal"
    if mode not in MODES:
        raise InputError(f"the simulator's servo model is one of {', '.join(MODES)}, not {mode!r}")
    if mode == "servo" and not known:
        missing = ", ".join(j for j, s in zip(robot.joint_names, robot.servos, strict=True) if s is None)
        raise InputError(
            f"{robot.name}'s robot file names no servo for {missing}: the simulator can only run it "
            "with ideal servos (--sim ideal)"
        )
    return mode


def robot_servos(robot: Robot) -> list[Servo]:
    """Every joint's servo (``sim_mode(robot, "servo")`` has checked there is one)."""
    out = [s for s in robot.servos if s is not None]
    if len(out) != robot.dof:
        sim_mode(robot, "servo")  # raises, saying which joints have none
    return out


def tuned_mjcf(robot: Robot, *, timestep: float = DEFAULT_TIMESTEP, mode: str | None = None) -> str:
    """The MJCF of ``robot`` in its world (``robot.world``) that the simulator runs, ready for
    MuJoCo's own viewer (``python -m mujoco.viewer --mjcf=FILE``): with the robot's servo model
    (``mode="servo"``, the default where the robot file has one), or ideal servos tuned from the
    model's inertia (:func:`servo_gains`)."""
    if sim_mode(robot, mode) == "servo":
        return mjcf(robot, timestep=timestep, servos=robot_servos(robot), gains=finger_gains(robot, timestep))
    return mjcf(robot, timestep=timestep, gains=servo_gains(robot, timestep=timestep))


def finger_gains(robot: Robot, timestep: float) -> dict[str, tuple[float, float]]:
    """The fingers' ideal servos (the gripper is not modelled as a servo yet)."""
    if robot.gripper is None:
        return {}
    gains = servo_gains(robot, timestep=timestep)
    return {f: gains[f] for f in FINGERS}


def initial_configuration(robot: Robot) -> Array:
    """Where a fresh simulated arm stands: its ``home`` pose, else zeros moved within the limits."""
    if "home" in robot.poses:
        return robot.pose("home")
    return np.clip(np.zeros(robot.dof), robot.lower, robot.upper)


def initial_gripper(robot: Robot) -> float | None:
    g = robot.gripper
    return None if g is None else min(max(0.0, g.lower), g.upper)


class SimBackend(Backend):
    """A simulated arm in MuJoCo.

    Parameters
    ----------
    robot : Robot
    state_dir : str or Path, optional
        Where to keep the arm's state between processes (default
        :func:`robokin.paths.state_dir`).
    realtime : bool
        Pace the physics at wall-clock speed instead of as fast as possible.
    timestep : float
        Physics step (s).
    scene : Scene, optional
        A scene builder around the arm (see :data:`Scene`; default: the arm in ``robot.world``,
        its table and obstacles). ``robokin.connect("sim", scene="pick-place")`` names the scenes
        robokin's tasks bring.
    recorder : callable, optional
        ``recorder(t, position)`` at every physics step of :meth:`execute` (see :data:`Recorder`);
        it may also be set later as the ``recorder`` attribute.
    mode : {"servo", "ideal"}, optional
        The servos' model (:data:`MODES`; default :func:`sim_mode`): ``"servo"`` runs each joint's
        servo from the robot file (:mod:`robokin.backends.servo`: its position controller in its own
        units at every physics step, the torque-speed line, armature and friction, no gravity
        compensation), streamed goals at its ``control_rate`` one cycle late; ``"ideal"`` a stiff,
        gravity-compensated PD servo with no torque limit, for teaching.
    """

    name = "sim"
    tool_pose_source = "MuJoCo's tool site"

    def __init__(
        self,
        robot: Robot,
        *,
        state_dir: str | Path | None = None,
        realtime: bool = False,
        timestep: float = DEFAULT_TIMESTEP,
        scene: Scene | None = None,
        recorder: Recorder | None = None,
        mode: str | None = None,
    ) -> None:
        super().__init__(robot)
        self.mode = sim_mode(robot, mode)
        if scene is not None and not callable(scene):
            raise InputError(
                f"a simulator scene is a function (robot, the arm's MJCF) -> the scene's MJCF, not {scene!r}; "
                "robokin.connect('sim', scene=NAME) takes a scene's name"
            )
        self.scene = scene
        self._arm = robot  # what the physics is built from (see the module)
        self.recorder = recorder
        #: :data:`Observer` s called after every physics step (a recording, a plot of the run)
        self.observers: list[Observer] = []
        self._torque = True
        self._torque_gripper = True
        #: in teach mode, the joints a person's hand holds the limp arm at (see :meth:`guide`)
        self._hand: Array | None = None
        self.path = state_path(robot.name, None if state_dir is None else Path(state_dir))
        self.lock = sim_lock(self.path, robot.name)
        self.realtime = bool(realtime)
        self.timestep = float(timestep)
        self._mj: Any = None
        self._model: Any = None
        self._data: Any = None
        self._clock = (0.0, 0.0)
        self._rest: tuple[Array, float | None] = (initial_configuration(robot), initial_gripper(robot))
        #: the joints the servos were last sent (rad or m), which the next plan starts from
        self._sent = self._rest[0].copy()

    # ------------------------------------------------------------------ model
    @property
    def model(self) -> Any:
        """The ``mujoco.MjModel`` (after :meth:`connect`)."""
        self._physics()
        return self._model

    @property
    def data(self) -> Any:
        """The ``mujoco.MjData`` (after :meth:`connect`)."""
        self._physics()
        return self._data

    def _connect(self) -> None:
        """Read where the arm rests. MuJoCo itself is loaded on first use (:meth:`_physics`), so
        that a command refused while planning never pays for it. :meth:`connect` has taken the
        arm's lock (:meth:`_resource_lock`) before this runs."""
        extras.require_installed("mujoco", NEEDS_MUJOCO, "sim")  # before anything is touched
        remove_orphans(self.path)  # temporary files of writers killed mid-write (we hold the lock)
        self._rest, self._sent = self._restore()

    def _resource_lock(self) -> ResourceLock:
        """One process at a time per simulated arm: ``sim-ROBOT.lock`` next to its state."""
        return self.lock

    def _physics(self) -> None:
        """Build the MuJoCo model and put the arm where it rests (once per connection)."""
        self._require_open()
        if self._model is not None:
            return
        mj = _mujoco()
        xml = tuned_mjcf(self._arm, timestep=self.timestep, mode=self.mode)
        if self.scene is not None:
            xml = self.scene(self._arm, xml)
        model = _compile(mj, self._arm, xml)
        self._mj, self._model, self._data = mj, model, mj.MjData(model)
        names = self.robot.joint_names
        self._qadr = np.array([model.joint(n).qposadr[0] for n in names])
        self._vadr = np.array([model.joint(n).dofadr[0] for n in names])
        if self.mode == "servo":
            self._aduty = np.array([model.actuator(f"{n}/duty").id for n in names])
            self._bank = ServoBank(robot_servos(self._arm))
            self._goal = np.zeros(len(names))
        else:
            self._apos = np.array([model.actuator(f"{n}/q").id for n in names])
            self._avel = np.array([model.actuator(f"{n}/qd").id for n in names])
        self._site = model.site(TOOL_SITE).id
        if self.robot.gripper is not None:
            self._fq = np.array([model.joint(f).qposadr[0] for f in FINGERS])
            self._fa = np.array([model.actuator(f"{f}/q").id for f in FINGERS])
        self._place(*self._rest, goal=self._sent)

    def _restore(self) -> tuple[tuple[Array, float | None], Array]:
        """Where the state file says the arm rests (or where a fresh arm stands): (joints, gripper)
        and the joints its servos hold (with the servo model, the goal it sags short of)."""
        saved = load_state(self.path)
        q, g = initial_configuration(self.robot), initial_gripper(self.robot)
        goal = q
        if saved is not None:
            if saved.joints != self.robot.joint_names:
                raise BackendError(
                    f"the simulator state {self.path} is of a robot with joints {', '.join(saved.joints)}, "
                    f"not {', '.join(self.robot.joint_names)}; run `robokin sim reset` to start over"
                )
            q = goal = np.array(saved.q)
            if saved.goal is not None and self.mode == "servo":
                goal = np.array(saved.goal)
            if saved.gripper is not None and g is not None:
                g = saved.gripper
        return (q, g), goal.copy()

    def _place(self, q: Array, gripper: float | None, *, goal: Array | None = None) -> None:
        """The arm at joints ``q`` and ``gripper``, at rest, its servos sent ``goal`` (default ``q``)."""
        mj, m, d = self._mj, self._model, self._data
        mj.mj_resetData(m, d)
        d.qpos[self._qadr] = q
        if self.mode == "servo":
            self._bank.reset()
        self._command(q if goal is None else goal)
        if gripper is not None:
            d.qpos[self._fq] = gripper
            d.ctrl[self._fa] = gripper
        mj.mj_forward(m, d)

    def _command(self, q: Array, qd: Array | None = None) -> None:
        """Send the joints' servos the goal ``q`` (and, ideal servos, the velocity ``qd``)."""
        self._sent = np.array(q, dtype=float)
        if self.mode == "servo":
            self._goal = self._bank.pulses(q)
        else:
            self._data.ctrl[self._apos] = q
            self._data.ctrl[self._avel] = 0.0 if qd is None else qd

    def _control(self) -> None:
        """One cycle of the servos' own controllers (servo model), before a physics step."""
        if self.mode == "servo":
            self._data.ctrl[self._aduty] = self._bank.duty(self._data.qpos[self._qadr], self._goal)

    def _save(self) -> None:
        self._mj.mj_forward(self._model, self._data)
        g = float(self._data.qpos[self._fq[0]]) if self.robot.gripper is not None else None
        goal = tuple(self._sent) if self.mode == "servo" else None
        save_state(self.path, SimState(self.robot.name, self.robot.joint_names, tuple(self._read_joints()), g, goal))

    def reset(self) -> None:
        """Start over: the arm back where a fresh one stands, and no saved state."""
        self._require_open()
        clear_state(self.path)
        self._rest = (initial_configuration(self.robot), initial_gripper(self.robot))
        self._sent = self._rest[0].copy()
        if self._model is not None:
            self._place(*self._rest)

    def _close(self) -> None:
        self._model = self._data = None

    # ------------------------------------------------------------------ reading
    def _read_joints(self) -> Array:
        if self._model is None:
            return self._rest[0].copy()
        out: Array = self._data.qpos[self._qadr].copy()
        return out

    @property
    def sags(self) -> bool:
        """True with the servo model (no gravity compensation, P-only servos), False with ideal servos."""
        return self.mode == "servo"

    def _commanded_joints(self) -> Array:
        """With the servo model and the torque on, the goal the servos hold (the arm sags short of
        it); otherwise the measured joints (an ideal servo rests on its goal; a limp arm holds nothing)."""
        if self.mode == "servo" and self._torque:
            return self._sent.copy()
        return self._read_joints()

    def _read_gripper(self) -> float:
        if self._model is None:
            g = self._rest[1]
            return 0.0 if g is None else g
        return float(self._data.qpos[self._fq[0]])

    def tool_pose(self) -> Array:
        """``(4, 4)`` ``T_world_tool`` from MuJoCo's own kinematics (the ``tool`` site)."""
        self._physics()
        self._mj.mj_kinematics(self._model, self._data)
        T = np.eye(4)
        T[:3, :3] = self._data.site_xmat[self._site].reshape(3, 3)
        T[:3, 3] = self._data.site_xpos[self._site]
        return T

    # ------------------------------------------------------------------ moving
    def _start_clock(self) -> None:
        """Mark the start of a command, for :meth:`_pace`."""
        self._clock = (float(self._data.time), time.perf_counter())

    def _pace(self) -> None:
        """In real-time mode, wait until the wall clock has caught up with the simulation."""
        if self.realtime:
            sim0, wall0 = self._clock
            ahead = (self._data.time - sim0) - (time.perf_counter() - wall0)
            if ahead > 0.0:
                time.sleep(ahead)

    def _run(self, steps: int, before: Callable[[int], None], cancelled: Callable[[], bool]) -> int:
        """Step physics ``steps`` times, calling ``before(k)`` ahead of step k and checking
        ``cancelled()`` every :data:`CHECK_EVERY` steps; returns how many steps ran."""
        mj, m, d = self._mj, self._model, self._data
        for k in range(steps):
            if k % CHECK_EVERY == 0:
                self._pace()
                if cancelled():
                    return k
            before(k)
            self._control()
            mj.mj_step(m, d)
            if self._hand is not None:  # teach mode: the hand holds the limp arm where it put it
                d.qpos[self._qadr] = self._hand
                d.qvel[self._vadr] = 0.0
            for observe in self.observers:
                observe(float(d.time))
        self._pace()
        return steps

    def _settle(self, goal: Array) -> None:
        """Hold ``goal`` until the arm rests on it (at most :data:`SETTLE_TIME`); with the servo
        model, until it rests where its servos hold it (sagging under gravity, short of the goal
        by the pulse its controllers cannot resolve, held by friction)."""
        d = self._data
        self._command(goal)
        still = 0
        for _ in range(math.ceil(SETTLE_TIME / self.timestep / CHECK_EVERY)):
            slow = np.max(np.abs(d.qvel)) < SETTLED_VELOCITY
            if self.mode == "servo":
                still = still + 1 if slow else 0
                if still * CHECK_EVERY * self.timestep >= SERVO_STILL_TIME:
                    return
            elif np.max(np.abs(d.qpos[self._qadr] - goal)) < SETTLED_POSITION and slow:
                return
            self._run(CHECK_EVERY, lambda k: None, lambda: False)

    def _execute(
        self, trajectory: Trajectory, progress: Progress | None, cancelled: Callable[[], bool]
    ) -> tuple[bool, float]:
        self._physics()
        d, dt = self._data, self.timestep
        T = trajectory.duration
        steps = math.ceil(T / dt - 1e-9)
        record, site = self.recorder, self._site
        if self.mode == "servo":
            # the host streams goals at the servos' control rate; each takes effect a cycle later
            servo = robot_servos(self._arm)[0]
            period, latency = 1.0 / servo.control_rate, servo.latency
            ticks = np.minimum(np.arange(math.ceil(T / period) + 1) * period, T)
            stream = trajectory.interpolate(ticks)[0]
            sent = self._bank.pulses(stream)
            held = self._goal.copy()
            cycle = (np.floor(np.arange(steps) * dt / period + 1e-9).astype(int)) - latency

            def command(k: int) -> None:
                j = cycle[k]
                if j >= 0:
                    j = min(j, len(sent) - 1)
                    self._goal, self._sent = sent[j], stream[j]
                else:
                    self._goal = held

        else:
            qref, qdref = trajectory.interpolate((np.arange(steps) + 1.0) * dt)
            apos, avel = self._apos, self._avel

            def command(k: int) -> None:
                d.ctrl[apos] = qref[k]
                d.ctrl[avel] = qdref[k]

        def before(k: int) -> None:
            if record is not None and k > 0:  # mj_step's kinematics are those at its start: t = (k - 1) dt
                record((k - 1) * dt, d.site_xpos[site].copy())
            command(k)
            if progress is not None and k % CHECK_EVERY == 0:
                progress(k * dt / T)

        self._start_clock()
        try:
            ran = self._run(steps, before, cancelled)
            done = ran == steps
            # stopped early, the servo model holds the last goal streamed (a host that stops
            # sending); an ideal servo holds where the arm is
            held = self._sent if self.mode == "servo" else self._read_joints()
            self._settle(trajectory.goal if done else held)
            if done and progress is not None:
                progress(1.0)
            return done, min(ran * dt, T)
        finally:
            self._save()

    def _halt(self) -> None:
        """Nothing to send: the stepping loop polls the stop flag and holds where the arm is."""

    # ------------------------------------------------------------------ teach mode
    @property
    def torque_enabled(self) -> bool:
        """False in teach mode (see :meth:`set_torque`)."""
        return self._torque

    def set_torque(self, enabled: bool, *, keep_gripper: bool = False) -> None:
        """Teach mode: with the torque off the arm executes nothing and is moved by hand
        (:meth:`guide`); ``keep_gripper`` keeps the gripper driven meanwhile."""
        self._require_open()
        if enabled and not self._torque:  # the servos hold where the hand left the arm
            self._hand = None
            if self._model is None:
                self._sent = self._read_joints()
            else:
                self._command(self._read_joints())
        elif not enabled and self._torque:
            self._hand = self._read_joints()
        self._torque = bool(enabled)
        self._torque_gripper = bool(enabled) or bool(keep_gripper)

    def guide(self, q: object) -> Array:
        """Move the arm by hand to joints ``q`` (within the limits) while the torque is off: the
        simulated stand-in for a person moving a limp arm. Returns the joints."""
        from robokin.motion.limits import goal_configuration

        self._require_open()
        if self._torque:
            raise BackendError("the arm is holding its position; turn the torque off (teach mode) to move it by hand")
        goal = goal_configuration(self.robot, q)
        self._physics()
        d = self._data
        d.qpos[self._qadr] = goal
        self._command(goal)
        self._hand = goal.copy()
        d.qvel[:] = 0.0
        self._save()
        return self._read_joints()

    def execute(
        self,
        trajectory: Trajectory,
        *,
        progress: Progress | None = None,
        cancel: threading.Event | None = None,
    ) -> Execution:
        """:meth:`Backend.execute`, with the model built first so that its wall time is the run's."""
        if not self._torque:
            raise BackendError("the torque is off (teach mode); turn it on before the arm can move")
        self._physics()
        return Backend.execute(self, trajectory, progress=progress, cancel=cancel)

    def _gripper(self, position: float) -> float:
        g = self.robot.gripper
        assert g is not None  # checked by Backend.gripper
        if not self._torque_gripper:
            raise BackendError("the gripper's torque is off (teach mode); turn it on, or keep the gripper driven")
        self._physics()
        d, dt = self._data, self.timestep
        start = float(d.ctrl[self._fa[0]])
        steps = math.ceil(abs(position - start) / g.velocity / dt)
        ramp = start + (position - start) * np.minimum((np.arange(steps) + 1.0) / max(steps, 1), 1.0)

        def before(k: int) -> None:
            d.ctrl[self._fa] = ramp[k]

        self._start_clock()
        try:
            self._run(steps, before, lambda: False)
            d.ctrl[self._fa] = position
            self._settle_fingers(position)
        finally:
            self._save()
        return self._read_gripper()

    def _settle_fingers(self, position: float) -> None:
        d = self._data
        for _ in range(math.ceil(SETTLE_TIME / self.timestep / CHECK_EVERY)):
            if np.max(np.abs(d.qpos[self._fq] - position)) < SETTLED_POSITION and np.max(np.abs(d.qvel)) < 1e-3:
                return
            self._run(CHECK_EVERY, lambda k: None, lambda: False)
