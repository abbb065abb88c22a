"""Issue 16, "watch what the simulator did": the film of a simulated run (robokin.viz.record) and
the measured-against-planned samples and plot (robokin.viz.run_plot).

Every film is rendered by MuJoCo offscreen (EGL by default on Linux); frames are small (192 x 144)
to keep the tests fast on two cores.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

import robokin
from robokin.backends.sim import SimBackend
from robokin.errors import InputError
from robokin.motion.plan import plan_joints
from robokin.viz.record import Camera, SimRecorder, camera_for, check_output, write_frames
from robokin.viz.run_plot import RunSampler, plot_run, torque_band

ARM = robokin.load("omx")
GOAL = (0.8, 0.3, -0.2, 0.5)
SIZE = (192, 144)  # multiples of 16, as the MP4 encoder wants
FPS = 20.0


def _sim(tmp_path: Path, mode: str = "servo", name: str = "a") -> SimBackend:
    sim = SimBackend(ARM, state_dir=tmp_path / name, mode=mode)
    sim.connect()
    return sim


@pytest.fixture
def sim(tmp_path: Path) -> Iterator[SimBackend]:
    backend = _sim(tmp_path)
    try:
        yield backend
    finally:
        backend.close()


def _film_a_move(sim: SimBackend, goal: tuple[float, ...] = GOAL) -> tuple[SimRecorder, float, float]:
    plan = plan_joints(ARM, sim.commanded_joints(), goal)
    film = SimRecorder(sim, fps=FPS, size=SIZE)
    t0 = float(sim.data.time)
    with film:
        sim.execute(plan.trajectory)
    return film, t0, float(sim.data.time)


def test_a_film_has_one_frame_per_frame_period_of_simulated_time(sim: SimBackend) -> None:
    film, t0, t1 = _film_a_move(sim)
    expected = (t1 - t0) * FPS + 1
    assert abs(len(film.frames) - expected) <= 1.0
    assert film.times[0] == t0
    assert np.allclose(np.diff(film.times), 1.0 / FPS, atol=sim.timestep)
    assert all(f.shape == (SIZE[1], SIZE[0], 3) and f.dtype == np.uint8 for f in film.frames)


def test_the_film_shows_the_arm_moving(sim: SimBackend) -> None:
    film, _, _ = _film_a_move(sim)
    first, last = (f.astype(int) for f in (film.frames[0], film.frames[-1]))
    changed = np.any(np.abs(first - last) > 30, axis=2)
    assert changed.mean() > 0.01  # the arm swung 46 degrees about joint 1: a good part of the picture changed
    middle = film.frames[len(film.frames) // 4].astype(int)
    assert np.any(np.abs(middle - first) > 30)  # and it was on its way before the end


def test_a_gif_decodes_to_the_frames_for_the_run_s_duration(sim: SimBackend, tmp_path: Path) -> None:
    from PIL import Image

    film, _, _ = _film_a_move(sim)
    n = film.save(tmp_path / "run.gif")
    assert n == len(film.frames)
    with Image.open(tmp_path / "run.gif") as im:
        assert im.size == SIZE
        durations = []
        for k in range(im.n_frames):
            im.seek(k)
            durations.append(im.info["duration"])
        last = np.asarray(im.convert("RGB"), dtype=int)
    # Pillow merges identical consecutive frames (the arm at rest) into one of their summed duration
    assert len(durations) <= n and len(durations) > n // 2
    assert sum(durations) == round(n * 100.0 / FPS) * 10
    assert np.mean(np.abs(last - film.frames[-1].astype(int))) < 6.0  # the palette's rounding only


def test_an_mp4_decodes_to_every_frame(sim: SimBackend, tmp_path: Path) -> None:
    import imageio.v2 as imageio

    film, _, _ = _film_a_move(sim)
    n = film.save(tmp_path / "run.mp4")
    reader = imageio.get_reader(tmp_path / "run.mp4", format="FFMPEG")
    try:
        frames = [np.asarray(f) for f in reader]
        fps = reader.get_meta_data()["fps"]
    finally:
        reader.close()
    assert len(frames) == n
    assert frames[0].shape == (SIZE[1], SIZE[0], 3)
    assert fps == pytest.approx(FPS)
    assert np.mean(np.abs(frames[-1].astype(int) - film.frames[-1].astype(int))) < 8.0  # H.264's loss only


def _arm_geoms(sim: SimBackend) -> set[int]:
    m = sim.model
    base = m.body("base").id
    arm = set()
    for g in range(m.ngeom):
        b = int(m.geom_bodyid[g])
        while b not in (0, base):
            b = int(m.body_parentid[b])
        if b == base and int(m.geom_group[g]) < 3:
            arm.add(g)
    return arm


def test_the_arm_is_drawn_where_its_kinematics_put_it(sim: SimBackend) -> None:
    """Segmentation: the geom seen at the pixel where each arm geom's centre projects is an arm geom,
    the table is seen where the table is, and where the tool was the arm is gone after a turn."""
    film = SimRecorder(sim, size=(320, 240))
    seg = film.render(segmentation=True)
    m, d = sim.model, sim.data
    arm = _arm_geoms(sim)
    centres = film.project(d.geom_xpos[sorted(arm)])
    inside = [(c, r) for c, r in centres if 0 <= c < 320 and 0 <= r < 240]
    assert len(inside) == len(arm)  # the default camera frames the whole arm
    hits = [int(seg[int(r), int(c)]) in arm for c, r in inside]
    assert np.mean(hits) >= 0.9  # a geom may hide behind another geom of the arm, never behind nothing
    table = m.geom("table").id
    corners = film.project([[x, y, 0.0] for x in (-0.3, 0.3) for y in (-0.3, 0.3)])
    far = corners[np.argmax(np.min(np.linalg.norm(corners[:, None] - centres[None], axis=2), axis=1))]
    assert 0 <= far[0] < 320 and 0 <= far[1] < 240
    assert seg[int(far[1]), int(far[0])] == table  # a point of the table away from the arm shows the table
    tool = film.project(sim.tool_pose()[:3, 3])
    window = seg[int(tool[1]) - 3 : int(tool[1]) + 4, int(tool[0]) - 3 : int(tool[0]) + 4]
    assert np.isin(window, list(arm)).any()
    plan = plan_joints(ARM, sim.commanded_joints(), (1.5, -1.0, 1.0, 0.0))
    sim.execute(plan.trajectory)
    after = film.render(segmentation=True)
    window = after[int(tool[1]) - 3 : int(tool[1]) + 4, int(tool[0]) - 3 : int(tool[0]) + 4]
    assert not np.isin(window, list(arm)).any()
    moved = film.project(sim.tool_pose()[:3, 3])
    window = after[int(moved[1]) - 3 : int(moved[1]) + 4, int(moved[0]) - 3 : int(moved[0]) + 4]
    assert np.isin(window, list(arm)).any()


def test_filming_does_not_change_the_simulation(tmp_path: Path) -> None:
    ends = []
    for name, filmed in (("plain", False), ("filmed", True)):
        sim = _sim(tmp_path, name=name)
        try:
            plan = plan_joints(ARM, sim.commanded_joints(), GOAL)
            if filmed:
                with SimRecorder(sim, fps=FPS, size=SIZE):
                    sim.execute(plan.trajectory)
            else:
                sim.execute(plan.trajectory)
            ends.append((sim.data.qpos.copy(), float(sim.data.time)))
        finally:
            sim.close()
    assert np.array_equal(ends[0][0], ends[1][0]) and ends[0][1] == ends[1][1]


def test_a_camera_frames_the_configurations_it_is_given() -> None:
    q = np.array([[0.0, -1.0, 1.0, 0.0], list(GOAL)])
    near, whole = camera_for(ARM, q), camera_for(ARM)
    assert isinstance(near, Camera) and near.distance < whole.distance
    tools = ARM.fk(q)[:, :3, 3]
    assert np.all(np.linalg.norm(tools - np.array(near.lookat), axis=1) < near.distance * np.sin(np.radians(22.5)))


def test_gif_frames_keep_the_frame_rate_in_hundredths_of_a_second() -> None:
    from robokin.viz.record import gif_durations

    assert gif_durations(6, 30.0) == [30, 40, 30, 30, 40, 30]
    assert sum(gif_durations(900, 30.0)) == 30_000
    assert gif_durations(3, 20.0) == [50, 50, 50]


def test_a_film_is_written_as_gif_or_mp4_only(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"a recording is a \.gif or an \.mp4 file"):
        check_output(tmp_path / "run.avi")
    with pytest.raises(InputError, match="does not exist"):
        check_output(tmp_path / "nowhere" / "run.gif")
    with pytest.raises(InputError, match="at most 50 frames a second"):
        write_frames([np.zeros((16, 16, 3), np.uint8)], tmp_path / "run.gif", 60.0)
    with pytest.raises(InputError, match="no frame"):
        write_frames([], tmp_path / "run.gif", 30.0)
    assert check_output(tmp_path / "RUN.MP4") == tmp_path / "RUN.MP4"


def test_a_film_refuses_a_bad_frame_rate_or_size(sim: SimBackend) -> None:
    for fps in (0.0, -1.0, float("nan"), 1000.0):
        with pytest.raises(InputError, match="frame rate"):
            SimRecorder(sim, fps=fps)
    with pytest.raises(InputError, match="offscreen buffer"):
        SimRecorder(sim, size=(4000, 3000)).render()


# ---------------------------------------------------------------------- measured against planned
def _sample_a_move(sim: SimBackend, rate: float = 200.0) -> tuple[RunSampler, object, float]:
    plan = plan_joints(ARM, sim.commanded_joints(), GOAL)
    sampler = RunSampler(sim, rate=rate)
    t0 = float(sim.data.time)
    with sampler:
        sim.execute(plan.trajectory)
    return sampler, plan, t0


def test_the_samples_start_on_the_plan_and_end_where_the_backend_reads(sim: SimBackend) -> None:
    sampler, plan, t0 = _sample_a_move(sim)
    run = sampler.samples()
    traj = plan.trajectory  # type: ignore[attr-defined]
    assert run.t[0] == t0 and np.array_equal(run.q[0], traj.q[0])
    assert np.array_equal(run.q[-1], sim.read_joints())
    assert abs(len(run.t) - ((float(sim.data.time) - t0) * 200.0 + 1)) <= 1.0
    # the servo model lags the plan mid-move (a position servo needs an error to push) and sags at the end
    middle = np.argmin(np.abs(run.t - t0 - traj.duration / 2))
    planned = np.array([np.interp(run.t[middle] - t0, traj.t, traj.q[:, i]) for i in range(ARM.dof)])
    assert np.max(np.abs(run.q[middle] - planned)) > 0.01
    assert np.max(np.abs(run.q[-1] - traj.q[-1])) < 0.05


def test_servo_torques_stay_on_the_servo_s_torque_speed_line(sim: SimBackend) -> None:
    sampler, _, _ = _sample_a_move(sim)
    run = sampler.samples()
    assert run.mode == "servo" and run.servos is not None
    for i, servo in enumerate(run.servos):
        lo, hi = torque_band(servo, run.speed[:, i])
        assert np.all(run.torque[:, i] >= lo - 1e-9) and np.all(run.torque[:, i] <= hi + 1e-9)
        assert np.max(np.abs(run.torque[:, i])) <= servo.stall_torque
    assert np.max(np.abs(run.torque[:, 1])) > 0.1  # joint 2 holds the arm against gravity


def test_the_run_plot_draws_measured_planned_error_and_torque(sim: SimBackend, tmp_path: Path) -> None:
    sampler, plan, t0 = _sample_a_move(sim)
    run = sampler.samples()
    traj = plan.trajectory  # type: ignore[attr-defined]
    fig = plot_run(ARM, run, traj.t + t0, traj.q, tmp_path / "run.png")
    assert (tmp_path / "run.png").stat().st_size > 10_000
    lines = {ln.get_gid(): ln for ax in fig.axes for ln in ax.get_lines() if ln.get_gid()}
    for i, name in enumerate(ARM.joint_names):
        measured = lines[f"measured:{name}"].get_ydata()
        assert np.allclose(measured, np.degrees(run.q[:, i]))
        assert np.allclose(lines[f"torque:{name}"].get_ydata(), run.torque[:, i])
        stall = run.servos[i].stall_torque  # type: ignore[index]
        assert lines[f"stall:{name}:upper"].get_ydata()[0] == pytest.approx(stall)
        assert lines[f"stall:{name}:lower"].get_ydata()[0] == pytest.approx(-stall)
        planned = lines[f"planned:{name}"].get_ydata()
        assert planned[0] == pytest.approx(np.degrees(traj.q[0, i])) and planned[-1] == pytest.approx(
            np.degrees(traj.q[-1, i])
        )
        error = lines[f"error:{name}"].get_ydata()
        assert np.allclose(error, (run.q[:, i] - np.radians(planned)) * 1000.0)


def test_the_ideal_servo_s_plot_says_it_has_no_torque_limit(tmp_path: Path) -> None:
    sim = _sim(tmp_path, mode="ideal")
    try:
        sampler, plan, t0 = _sample_a_move(sim, rate=100.0)
    finally:
        sim.close()
    run = sampler.samples()
    assert run.mode == "ideal" and run.servos is None
    traj = plan.trajectory  # type: ignore[attr-defined]
    fig = plot_run(ARM, run, traj.t + t0, traj.q)
    texts = [ax.get_title() for ax in fig.axes] + [
        t.get_text() for ax in fig.axes if ax.get_legend() for t in [ax.get_legend().get_title()]
    ]
    assert any("ideal servo: no torque limit" in t for t in texts)
    assert not any(str(ln.get_gid()).startswith("stall:") for ax in fig.axes for ln in ax.get_lines())
