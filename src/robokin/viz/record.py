"""A film of what the simulator did: MuJoCo's own offscreen renderer, frames at a fixed rate of
simulated time, written as a GIF (Pillow) or an MP4 (imageio with its ffmpeg).

A :class:`SimRecorder` is an observer of a :class:`~robokin.backends.sim.SimBackend` (its
``observers``, called after every physics step): it renders the model the simulator runs, the arm's
real shapes, the table, the obstacles and any object of the scene (the pick-and-place cube), from a
free camera (:class:`Camera`, :func:`camera_for`) that frames the arm's reach, every ``1 / fps``
seconds of simulated time, whatever the wall clock does. It changes nothing of the physics: before a
frame it recomputes the kinematics from ``qpos`` (``mj_kinematics``), which the next ``mj_step``
recomputes anyway.

>>> from robokin.backends.sim import SimBackend
>>> with SimBackend(arm) as sim, SimRecorder(sim) as film:          # doctest: +SKIP
...     sim.execute(trajectory)
>>> film.save("run.gif")                                            # doctest: +SKIP

Rendering needs an OpenGL context without a display: on Linux robokin uses EGL (Mesa's
``libegl-mesa0`` and ``libgl1-mesa-dri`` on Debian) and sets ``MUJOCO_GL=egl`` when it is not set;
``MUJOCO_GL=osmesa`` (``libosmesa6``) or ``glfw`` (a display) are used when the user sets them.
Everything heavy (mujoco, Pillow, imageio) is imported inside the functions that use it.
"""

from __future__ import annotations

import math
import os
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from robokin import extras
from robokin.errors import BackendError, InputError
from robokin.geometry import Array
from robokin.viz.figure import output_path
from robokin.viz.watch import SimWatch

if TYPE_CHECKING:
    from robokin.backends.sim import SimBackend
    from robokin.model import Robot

#: the formats a recording is written in, from the file name's suffix
FORMATS = (".gif", ".mp4")
#: frames per second of simulated time
DEFAULT_FPS = 30.0
#: pixels (width, height): MuJoCo's default offscreen buffer, and a multiple of 16 for the MP4 encoder
DEFAULT_SIZE = (640, 480)
#: a GIF's frames last whole hundredths of a second, at least 2 (browsers slow shorter ones down)
MAX_GIF_FPS = 50.0
#: a recording longer than this many frames stops taking frames (about 10 minutes at 30 fps)
MAX_FRAMES = 18000
#: what to install when no OpenGL context can be made, by ``MUJOCO_GL``
GL_PACKAGES = {
    "egl": "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri (or set MUJOCO_GL=osmesa with libosmesa6)",
    "osmesa": "apt-get install libosmesa6 (or unset MUJOCO_GL to use EGL)",
    "glfw": "run it on a display, or set MUJOCO_GL=egl (apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri)",
}


class Camera(NamedTuple):
    """A MuJoCo free camera: it looks at ``lookat`` (world, m) from ``distance`` (m), turned
    ``azimuth`` degrees about the vertical and tilted ``elevation`` degrees (negative: from above)."""

    lookat: tuple[float, float, float]
    distance: float
    azimuth: float
    elevation: float


def camera_for(
    robot: Robot,
    configurations: object | None = None,
    *,
    azimuth: float = 125.0,
    elevation: float = -20.0,
    fovy: float = 45.0,
    aspect: float = DEFAULT_SIZE[0] / DEFAULT_SIZE[1],
) -> Camera:
    """A camera framing the arm: its whole reach (a sphere around the first joint, the chain's length
    in radius, seen from above the table), or, given ``configurations (K, n)``, the arm in each of
    them (every frame origin, with a margin of a fifth of the chain's length).

    ``fovy`` is the model's vertical field of view (MuJoCo's default 45 degrees), ``aspect`` the
    picture's width over its height."""
    from robokin.viz.arm import arm_size

    reach = arm_size(robot)
    if configurations is None:
        base = robot.fk_frames(np.zeros(robot.dof))[1, :3, 3]
        lo = base - np.array([0.8 * reach, 0.8 * reach, base[2]])
        hi = base + np.array([0.8 * reach, 0.8 * reach, 0.6 * reach])
    else:
        q = np.atleast_2d(np.asarray(configurations, dtype=float))
        P = robot.fk_frames(q)[..., :3, 3].reshape(-1, 3)
        lo, hi = P.min(axis=0) - 0.2 * reach, P.max(axis=0) + 0.2 * reach
        lo[2] = max(lo[2], 0.0)
    centre = (lo + hi) / 2.0
    radius = float(np.linalg.norm(hi - lo)) / 2.0
    # the sphere of ``radius`` fits the narrower of the two fields of view
    half = math.atan(math.tan(math.radians(fovy) / 2.0) * min(1.0, aspect))
    distance = radius / math.sin(half)
    lookat = (float(centre[0]), float(centre[1]), float(centre[2]))
    return Camera(lookat, distance, float(azimuth), float(elevation))


def check_output(path: str | os.PathLike[str]) -> Path:
    """``path`` checked as a recording's file (.gif or .mp4, a folder that exists, writable) and
    the extras its format needs installed; raises before anything moves."""
    if isinstance(path, str | os.PathLike) and Path(path).suffix.lower() not in FORMATS:
        raise InputError(
            f"cannot record to {str(path)!r}: a recording is a .gif or an .mp4 file (the format is taken from its name)"
        )
    p = output_path(path, FORMATS)
    extras.require_installed("mujoco", "recording the simulator", "sim")
    if p.suffix.lower() == ".gif":
        extras.require_installed("PIL", "recording a GIF", "viz")
    else:
        extras.require_installed("imageio", "recording an MP4", "viz")
        extras.require_installed("imageio_ffmpeg", "recording an MP4", "viz")
    return p


def gl_platform() -> str:
    """The OpenGL platform MuJoCo renders with: ``MUJOCO_GL`` when set, else ``egl`` on Linux (then
    set in the environment, so that MuJoCo and its child processes agree), else MuJoCo's default."""
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    if not chosen and sys.platform.startswith("linux"):
        os.environ["MUJOCO_GL"] = chosen = "egl"
    return chosen


def _gl_context(width: int, height: int) -> Any:
    """An OpenGL context for offscreen rendering, made current (the platform of :func:`gl_platform`)."""
    platform = gl_platform()
    try:
        if platform == "egl":
            from mujoco.egl import GLContext
        elif platform == "osmesa":
            from mujoco.osmesa import GLContext
        elif platform == "glfw":
            from mujoco.glfw import GLContext
        else:
            from mujoco import GLContext
        with warnings.catch_warnings():  # glfw warns before it fails: the error below says it once
            warnings.simplefilter("ignore")
            context = GLContext(width, height)
            context.make_current()
    except Exception as e:  # an ImportError, a ctypes or OpenGL error, MuJoCo's FatalError: all say the same
        raise render_error(platform, e) from None
    return context


def render_error(platform: str, e: BaseException) -> BackendError:
    """The one sentence for a failure to render with ``platform``: why, and what to install."""
    hint = GL_PACKAGES.get(platform, "set MUJOCO_GL=egl (apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri)")
    reason = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
    return BackendError(
        f"cannot render the simulator offscreen with MUJOCO_GL={platform or '(unset)'} ({reason}): {hint}"
    )


class SimRecorder(SimWatch):
    """Frames of a simulated run, rendered by MuJoCo every ``1 / fps`` s of simulated time.

    Parameters
    ----------
    backend : SimBackend
        An open simulator; its model is built if it is not yet.
    fps : float
        Frames per second of simulated time (and of the file written).
    size : (int, int)
        Width and height in pixels, at most the model's offscreen buffer (640 x 480 by default).
    camera : Camera, optional
        Default :func:`camera_for` the backend's robot (its whole reach).
    shadows : bool
        Shadows and reflections (off by default: they cost four times the rest on a software renderer).
    antialias : bool
        Multisampling as the model asks (off by default: it costs 2.5 times the rest on a software
        renderer, and a GIF's palette blurs the edges anyway).

    :meth:`start` (or entering ``with``) renders the first frame and attaches to
    ``backend.observers``; every physics step at or past the next frame's time (to the nearest
    step) renders one; :meth:`stop` (leaving ``with``) detaches. :attr:`frames` are ``(H, W, 3)``
    uint8 images and :attr:`times` their simulated times (s); :meth:`save` writes them.
    """

    def __init__(
        self,
        backend: SimBackend,
        *,
        fps: float = DEFAULT_FPS,
        size: tuple[int, int] = DEFAULT_SIZE,
        camera: Camera | None = None,
        shadows: bool = False,
        antialias: bool = False,
    ) -> None:
        if not (isinstance(fps, int | float) and math.isfinite(fps) and 0.0 < fps <= 240.0):
            raise InputError(f"a recording's frame rate must be between 0 and 240 frames a second, got {fps!r}")
        width, height = (int(v) for v in size)
        if width < 16 or height < 16:
            raise InputError(f"a recording's size must be at least 16 x 16 pixels, got {width} x {height}")
        super().__init__(backend)
        self.fps = float(fps)
        self.shadows = bool(shadows)
        self.antialias = bool(antialias)
        self.width, self.height = width, height
        self.camera = camera if camera is not None else camera_for(backend.robot, aspect=width / height)
        self.frames: list[Array] = []
        self.times: list[float] = []
        self._t0 = 0.0
        self._context: Any = None
        self._rendered = False

    # ------------------------------------------------------------------ rendering
    def _open(self) -> None:
        """The OpenGL context, MuJoCo's render context, scene and camera (once)."""
        if self._context is not None:
            return
        gl_platform()  # before MuJoCo is first imported, where it reads MUJOCO_GL
        m = self.backend.model
        mj = extras.require("mujoco", "recording the simulator", "sim")
        buffer = (int(m.vis.global_.offwidth), int(m.vis.global_.offheight))
        if self.width > buffer[0] or self.height > buffer[1]:
            raise InputError(
                f"a recording of {self.width} x {self.height} pixels is larger than the model's offscreen buffer, "
                f"{buffer[0]} x {buffer[1]}"
            )
        context = _gl_context(self.width, self.height)
        quality = m.vis.quality
        samples = int(quality.offsamples)
        try:
            # the multisampling of the offscreen buffer is read once, here; the model keeps its own
            quality.offsamples = samples if self.antialias else 0
            self._mjr = mj.MjrContext(m, mj.mjtFontScale.mjFONTSCALE_150.value)
            mj.mjr_setBuffer(mj.mjtFramebuffer.mjFB_OFFSCREEN.value, self._mjr)
        except Exception as e:
            context.free()
            raise render_error(gl_platform(), e) from None
        finally:
            quality.offsamples = samples
        self._mj, self._context = mj, context
        self._scene = mj.MjvScene(m, maxgeom=max(1000, 2 * int(m.ngeom)))
        self._option = mj.MjvOption()
        # no shadows nor reflections: 4 to 5 times faster on a software renderer (Mesa's llvmpipe)
        self._scene.flags[mj.mjtRndFlag.mjRND_SHADOW] = self.shadows
        self._scene.flags[mj.mjtRndFlag.mjRND_REFLECTION] = self.shadows
        self._cam = mj.MjvCamera()
        self._cam.type = mj.mjtCamera.mjCAMERA_FREE
        self._cam.lookat[:] = self.camera.lookat
        self._cam.distance = self.camera.distance
        self._cam.azimuth = self.camera.azimuth
        self._cam.elevation = self.camera.elevation
        self._rect = mj.MjrRect(0, 0, self.width, self.height)

    def render(self, *, segmentation: bool = False) -> Array:
        """The simulator as it is now: ``(H, W, 3)`` uint8 RGB, top row first; with ``segmentation``
        ``(H, W)`` int: the id of the geom seen at each pixel, -1 where none is (the background)."""
        self._open()
        mj, m, d = self._mj, self.backend.model, self.backend.data
        mj.mj_kinematics(m, d)  # xpos from qpos; the next mj_step recomputes it: the physics is unchanged
        self._context.make_current()
        mj.mjv_updateScene(m, d, self._option, None, self._cam, mj.mjtCatBit.mjCAT_ALL.value, self._scene)
        flags = self._scene.flags
        if segmentation:
            flags[mj.mjtRndFlag.mjRND_SEGMENT] = True
            flags[mj.mjtRndFlag.mjRND_IDCOLOR] = True
        try:
            mj.mjr_render(self._rect, self._scene, self._mjr)
            rgb = np.empty((self.height, self.width, 3), dtype=np.uint8)
            mj.mjr_readPixels(rgb, None, self._rect, self._mjr)
        finally:
            flags[mj.mjtRndFlag.mjRND_SEGMENT] = False
            flags[mj.mjtRndFlag.mjRND_IDCOLOR] = False
        self._rendered = True
        rgb = np.flipud(rgb)
        if not segmentation:
            return np.ascontiguousarray(rgb)
        code = rgb[..., 0].astype(np.int64) + (rgb[..., 1].astype(np.int64) << 8) + (rgb[..., 2].astype(np.int64) << 16)
        objects = code - 1  # MuJoCo paints scene object k as k + 1; 0 is the background
        ids = np.full(code.shape, -1, dtype=np.int64)
        seen = objects >= 0
        geoms = self._scene.geoms
        lookup = np.array(
            [geoms[k].objid if geoms[k].objtype == mj.mjtObj.mjOBJ_GEOM else -1 for k in range(self._scene.ngeom)]
        )
        valid = seen & (objects < lookup.size)
        ids[valid] = lookup[objects[valid]]
        return ids

    def project(self, points: object) -> Array:
        """Pixel coordinates ``(..., 2)`` (column, row from the top left) of world points ``(..., 3)``
        in this camera's picture (as of the last render); NaN behind the camera."""
        self._open()
        P = np.asarray(points, dtype=float)
        if not self._rendered:
            self.render()
        cams = [self._scene.camera[i] for i in range(2)]
        pos = np.mean([np.array(c.pos) for c in cams], axis=0)
        forward = np.array(cams[0].forward, dtype=float)
        up = np.array(cams[0].up, dtype=float)
        right = np.cross(forward, up)
        c = cams[0]
        near, bottom, top, centre = c.frustum_near, c.frustum_bottom, c.frustum_top, c.frustum_center
        halfwidth = c.frustum_width if c.frustum_width else 0.5 * (self.width / self.height) * (top - bottom)
        rel = P - pos
        z = rel @ forward
        with np.errstate(divide="ignore", invalid="ignore"):
            x = np.where(z > 0, (rel @ right) * near / z, np.nan)
            y = np.where(z > 0, (rel @ up) * near / z, np.nan)
        col = (x - (centre - halfwidth)) / (2.0 * halfwidth) * self.width
        row = (top - y) / (top - bottom) * self.height
        out: Array = np.stack([col, row], axis=-1)
        return out

    # ------------------------------------------------------------------ observing
    def _begin(self) -> None:
        """Render the first frame (the simulator as it is), before :meth:`start` attaches."""
        self.render()  # a platform that cannot render says so here, before anything moves
        d = self.backend.data
        self._t0 = float(d.time) - len(self.frames) / self.fps if self.frames else float(d.time)
        if not self.frames:
            self._take(float(d.time))

    def __call__(self, t: float) -> None:
        """After a physics step at simulated time ``t``: a frame when ``t`` is the step nearest the
        next frame's time."""
        if len(self.frames) >= MAX_FRAMES:
            return
        due = self._t0 + len(self.frames) / self.fps
        if t >= due - 0.5 * self.backend.timestep:
            self._take(t)

    def _take(self, t: float) -> None:
        self.frames.append(self.render())
        self.times.append(t)

    # ------------------------------------------------------------------ writing
    def close(self) -> None:
        """Free the OpenGL context (frames are kept)."""
        self.stop()
        if self._context is not None:
            self._mjr.free()
            self._context.free()
            self._context = None

    def save(self, path: str | os.PathLike[str]) -> int:
        """Write the frames to ``path`` (.gif or .mp4, at :attr:`fps`); returns how many."""
        return write_frames(self.frames, path, self.fps)


def write_frames(frames: Sequence[Array], path: str | os.PathLike[str], fps: float) -> int:
    """``frames`` ``(H, W, 3)`` uint8 to ``path``: a looping GIF (Pillow, one palette for every frame,
    so that colours do not flicker) or an H.264 MP4 (imageio-ffmpeg); returns how many frames."""
    p = check_output(path)
    if p.suffix.lower() == ".gif" and fps > MAX_GIF_FPS:
        raise InputError(f"a GIF plays at most {MAX_GIF_FPS:g} frames a second, not {fps:g}; write an .mp4")
    if not frames:
        raise InputError(f"nothing to write to {str(p)!r}: the recording has no frame")
    try:
        if p.suffix.lower() == ".gif":
            Image = extras.require("PIL.Image", "recording a GIF", "viz")
            images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
            palette = _palette(Image, images)
            quantized = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
            quantized[0].save(
                p,
                save_all=True,
                append_images=quantized[1:],
                duration=gif_durations(len(frames), fps),
                loop=0,
                optimize=False,
            )
        else:
            imageio = extras.require("imageio.v2", "recording an MP4", "viz")
            extras.require("imageio_ffmpeg", "recording an MP4", "viz")
            with imageio.get_writer(p, format="FFMPEG", mode="I", fps=fps, codec="libx264", quality=7) as writer:
                for f in frames:
                    writer.append_data(np.asarray(f, dtype=np.uint8))
    except OSError as e:
        raise InputError(f"cannot write {str(p)!r}: {e.strerror or e}") from None
    return len(frames)


def gif_durations(count: int, fps: float) -> list[int]:
    """Each frame's duration (ms) in a GIF, which counts in hundredths of a second: 30 fps is 30, 30
    and 40 ms in turn, so that frame k starts at ``round(k * 100 / fps)`` hundredths whatever the rate."""
    ends = np.round(np.arange(count + 1) * 100.0 / fps).astype(int)
    return [int(v) * 10 for v in np.diff(ends)]


def _palette(Image: Any, images: list[Any]) -> Any:
    """One 255-colour palette from the first and the last frame side by side (every colour of the
    scene, the arm where it starts and where it ends)."""
    first, last = images[0], images[-1]
    both = Image.new("RGB", (first.width * 2, first.height))
    both.paste(first, (0, 0))
    both.paste(last, (first.width, 0))
    return both.quantize(colors=255, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)


__all__ = [
    "DEFAULT_FPS",
    "DEFAULT_SIZE",
    "FORMATS",
    "Camera",
    "SimRecorder",
    "camera_for",
    "check_output",
    "gl_platform",
    "write_frames",
]
