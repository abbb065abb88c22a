"""The live viewer, in a real headless Chromium (Debian's /usr/bin/chromium) driven by Playwright.

The page must load and draw the arm (checked in screenshot pixels at points projected with the
browser's own camera), the GUI must follow the gizmo (moved through viser's Python API and dragged
with the mouse), and the server must listen on 127.0.0.1 only unless told otherwise.
"""

from __future__ import annotations

import math
import os
import selectors
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request
from io import BytesIO
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import robokin
from robokin.backends import open_backend
from robokin.viz.scene import ARM_LINK, rotation
from robokin.viz.viewer import Viewer, backend_sender, check_host
from tests.support.servo_rest import FRICTION_BAND, rest

pytestmark = pytest.mark.slow

CHROMIUM = "/usr/bin/chromium"
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--use-gl=swiftshader",
    "--enable-unsafe-swiftshader",
]
VIEWPORT = {"width": 1000, "height": 700}
TOOL_RGB = np.array([255, 127, 14])


def wait_for(condition, timeout: float = 120.0, what: str = "condition"):  # a loaded 2-core machine renders slowly
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = condition()
        if value is not None and value is not False:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


@pytest.fixture(scope="module")
def omx_robot() -> robokin.Robot:
    return robokin.load("omx")


@pytest.fixture(scope="module")
def viewer(omx_robot):
    v = Viewer(omx_robot, port=0)
    yield v
    v.stop()


@pytest.fixture(scope="module")
def page(viewer):
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as profile, sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(
            profile, executable_path=CHROMIUM, args=ARGS, headless=True, viewport=VIEWPORT
        )
        pg = ctx.new_page()
        errors: list[str] = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        pg.goto(viewer.url)
        wait_for(lambda: viewer.server.get_clients() or None, what="the page to connect")
        client = next(iter(viewer.server.get_clients().values()))
        wait_for(lambda: client.camera.image_width > 0, what="the browser's camera")
        pg.errors = errors
        pg.client = client
        yield pg
        ctx.close()


def shot(pg) -> np.ndarray:
    # software WebGL on a loaded machine (two cores, load 5) takes up to ~40 s for a first frame
    return np.asarray(Image.open(BytesIO(pg.screenshot(timeout=120_000))).convert("RGB")).astype(int)


def project(camera, point) -> tuple[float, float]:
    """Pixel of a world point in the browser, from the client's camera (OpenCV convention, +z forward)."""
    R = rotation(camera.wxyz)
    pc = R.T @ (np.asarray(point, dtype=float) - np.asarray(camera.position))
    f = (camera.image_height / 2.0) / math.tan(camera.fov / 2.0)
    return camera.image_width / 2.0 + f * pc[0] / pc[2], camera.image_height / 2.0 + f * pc[1] / pc[2]


def colour_near(img, uv, colour, tol: float, r: int = 3) -> bool:
    c, w = round(float(uv[0])), round(float(uv[1]))
    patch = img[w - r : w + r + 1, c - r : c + r + 1].reshape(-1, 3)
    return bool(np.any(np.linalg.norm(patch - colour, axis=1) < tol))


def home(viewer, robot):
    viewer.set_target(robot.fk(robot.pose("home"))[:3, 3], 0.0)
    viewer.set_joints(robot.pose("home"))


def drawn(pg, robot, q):
    """A screenshot once the orange tool sphere shows at fk's tool point (projected with the
    browser's present camera), else None."""
    img = shot(pg)
    uv = project(pg.client.camera, robot.fk(q)[:3, 3])
    return img if colour_near(img, uv, TOOL_RGB, 60) else None


def gone(pg, robot, q):
    """A screenshot once the tool sphere no longer shows at fk's tool point, else None."""
    img = shot(pg)
    uv = project(pg.client.camera, robot.fk(q)[:3, 3])
    return None if colour_near(img, uv, TOOL_RGB, 60) else img


def test_the_page_loads_and_draws_the_arm_where_fk_puts_it(viewer, page, omx_robot):
    home(viewer, omx_robot)
    img = wait_for(lambda: drawn(page, omx_robot, viewer.q), what="the orange tool sphere at fk's tool point")
    cam = page.client.camera
    frames = omx_robot.fk_frames(viewer.q)
    canvas = img[:, : int(0.6 * img.shape[1])]  # the 3D view, left of the GUI panel
    assert np.mean(np.any(canvas < 240, axis=2)) > 0.05, "the 3D view is blank"
    # a link (joint2 -> joint3, the longest) is drawn in the link colour, shaded
    mid = project(cam, (frames[2, :3, 3] + frames[3, :3, 3]) / 2)
    assert colour_near(img, mid, np.array(ARM_LINK), 60), img[int(mid[1]), int(mid[0])]
    # hiding the arm and its ghosts removes those pixels
    viewer.arm.set_visible(False)
    viewer.show_ghosts.value = False
    try:
        bare = wait_for(lambda: gone(page, omx_robot, viewer.q), what="the arm to disappear")
    finally:
        viewer.arm.set_visible(True)
        viewer.show_ghosts.value = True
    changed = np.any(np.abs(img - bare) > 30, axis=2)
    assert changed.mean() > 0.005
    assert not page.errors, page.errors


def test_moving_the_gizmo_through_the_api_updates_sliders_and_every_branch(viewer, page, omx_robot):
    target, pitch = np.array([0.2, 0.05, 0.1]), math.pi / 2
    result = viewer.set_target(target, pitch)
    np.testing.assert_allclose(viewer.gizmo.position, target)
    assert viewer.pitch_slider.value == pytest.approx(90.0)
    shown = [s.value for s in viewer.sliders]
    np.testing.assert_allclose(shown, np.degrees(result.best), atol=1e-3)
    np.testing.assert_allclose(omx_robot.fk(np.radians(shown))[:3, 3], target, atol=1e-4)
    # every branch has a ghost, coloured by its limits; missing branches are hidden
    by_branch = {s.branch: s for s in result.solutions}
    assert len(by_branch) == 4
    for ghost, label in zip(viewer.ghosts.arms, viewer.ghosts.labels, strict=True):
        s = by_branch[label.text.replace(" (breaks limits)", "")]
        assert ghost.nodes[0].visible
        assert tuple(ghost.parts[0].color) == ((40, 200, 90) if s.within_limits else (230, 50, 50))
        np.testing.assert_allclose(ghost.nodes[-1].position, target, atol=1e-9)
    assert "(best)" in viewer.solutions.content and "breaks" in viewer.solutions.content
    # a named branch that breaks a limit is not followed; an unreachable target hides every ghost
    viewer.choice.value = "back, elbow down"
    before = [s.value for s in viewer.sliders]
    viewer.set_target(target, pitch)
    assert [s.value for s in viewer.sliders] == before
    viewer.choice.value = "nearest allowed"
    viewer.set_target([1.0, 0.0, 0.1], pitch)
    assert not any(g.nodes[0].visible for g in viewer.ghosts.arms)
    assert "unreachable" in viewer.solutions.content
    assert [s.value for s in viewer.sliders] == before


def test_dragging_the_gizmo_with_the_mouse_moves_the_arm(viewer, page, omx_robot):
    home(viewer, omx_robot)
    cam = page.client.camera
    wait_for(
        lambda: colour_near(shot(page), project(cam, omx_robot.fk(viewer.q)[:3, 3]), TOOL_RGB, 60),
        what="the arm at home",
    )
    start = np.asarray(viewer.gizmo.position, dtype=float).copy()
    before = [s.value for s in viewer.sliders]
    updates = viewer.updates
    # grab the gizmo's blue (z) arrow near its tip and pull it up the screen
    z = rotation(viewer.gizmo.wxyz)[:, 2]
    scale = 0.45 * viewer.size
    a, b = np.array(project(cam, start + 0.88 * scale * z)), np.array(project(cam, start + 1.3 * scale * z))
    d = (b - a) / np.linalg.norm(b - a)
    page.mouse.move(*a)
    page.mouse.down()
    for k in range(1, 11):
        page.mouse.move(*(a + 4.0 * k * d))
        time.sleep(0.03)
    page.mouse.up()
    wait_for(lambda: np.asarray(viewer.gizmo.position)[2] > start[2] + 0.01, what="the dragged gizmo")
    wait_for(lambda: viewer.updates > updates + 2, what="IK updates from the drag")
    time.sleep(0.3)
    p = np.asarray(viewer.gizmo.position, dtype=float)
    np.testing.assert_allclose(p[:2], start[:2], atol=2e-3)  # pulled along z only
    shown = np.radians([s.value for s in viewer.sliders])
    assert not np.allclose(shown, np.radians(before))
    np.testing.assert_allclose(omx_robot.fk(shown)[:3, 3], viewer.target[0], atol=1e-4)
    assert viewer.pitch_slider.value == pytest.approx(0.0, abs=1e-6)  # a move keeps the pitch


def test_turning_the_gizmo_changes_the_pitch(viewer, page, omx_robot):
    home(viewer, omx_robot)

    # what a browser turn about the gizmo's green (pitch) axis sends: the same position, pitched 30°
    p = np.asarray(viewer.gizmo.position, dtype=float)
    wxyz = viewer.target_wxyz(p, math.radians(30))
    viewer.gizmo.wxyz = wxyz  # the browser turns the handle, then reports where it is
    viewer.move_gizmo(viewer.gizmo.position, viewer.gizmo.wxyz)
    assert viewer.pitch_slider.value == pytest.approx(30.0)
    assert float(omx_robot.pitch(viewer.q)) == pytest.approx(math.radians(30), abs=1e-12)
    assert float(omx_robot.pitch(np.radians([s.value for s in viewer.sliders]))) == pytest.approx(
        math.radians(30), abs=1e-5
    )


def test_sliders_frames_and_dh_checkboxes(viewer, page, omx_robot):
    q = np.array([0.4, -0.3, 0.5, 0.2])
    for s, v in zip(viewer.sliders, np.degrees(q), strict=True):
        s.value = float(v)
    np.testing.assert_allclose(viewer.q, q, atol=1e-12)
    frames = omx_robot.fk_frames(q)
    for node, T in zip(viewer.arm.nodes, frames, strict=True):
        np.testing.assert_allclose(node.position, T[:3, 3], atol=1e-9)
        np.testing.assert_allclose(rotation(node.wxyz), T[:3, :3], atol=1e-9)
    assert "tool (" in viewer.readout.content
    viewer.show_frames.value = True
    viewer.show_dh.value = True
    assert all(n.visible for n in viewer.frame_axes + viewer.dh_axes)
    dh = viewer.dh_robot.fk_frames(q)
    np.testing.assert_allclose(viewer.dh_axes[-1].position, dh[-1, :3, 3], atol=1e-9)
    np.testing.assert_allclose(dh[-1, :3, 3], frames[-1, :3, 3], atol=1e-9)  # the DH model agrees with fk
    viewer.show_frames.value = False
    viewer.show_dh.value = False
    assert not any(n.visible for n in viewer.frame_axes + viewer.dh_axes)


def test_update_rate_while_dragging(viewer, page):
    n = 60
    t0 = time.perf_counter()
    for k in range(n):
        a = 2 * math.pi * k / n
        viewer.set_target([0.2 + 0.03 * math.cos(a), 0.05 * math.sin(a), 0.1 + 0.02 * math.sin(a)], math.radians(60))
    rate = n / (time.perf_counter() - t0)
    print(f"viewer: {rate:.0f} IK + redraw updates per second (4 branches, browser connected)")
    assert rate > 10


def test_send_passes_the_chosen_solution_to_the_callback(omx_robot):
    sent = []
    v = Viewer(omx_robot, port=0, send=lambda q: sent.append(q.copy()) or None)
    try:
        v.follow.value = False
        r = v.set_target([0.2, 0.0, 0.1], math.pi / 2)
        np.testing.assert_allclose(v.q, omx_robot.pose("home"), atol=1e-12)  # not following: the arm stays
        v.send()
        np.testing.assert_allclose(sent[-1], r.best)
        np.testing.assert_allclose(v.q, r.best)
        assert "sent" in v.status.content
    finally:
        v.stop()


def test_send_to_the_simulator_backend(omx_robot, tmp_path, monkeypatch):
    monkeypatch.setenv("ROBOKIN_STATE_DIR", str(tmp_path))
    with open_backend("sim", omx_robot) as sim:
        v = Viewer(omx_robot, port=0, send=backend_sender(omx_robot, sim), backend_name="sim", q=sim.read_joints())
        try:
            v.follow.value = False
            r = v.set_target([0.2, 0.05, 0.12], math.radians(70))
            v.send()
            np.testing.assert_allclose(sim.commanded_joints(), r.best, rtol=0, atol=1e-9)  # the servos hold it
            np.testing.assert_allclose(sim.read_joints(), rest(omx_robot, r.best), atol=FRICTION_BAND)  # sagged
            np.testing.assert_allclose(v.q, sim.read_joints())  # the drawing shows the measured joints
        finally:
            v.stop()


def listeners(port: int) -> set[str]:
    """Local addresses listening on ``port`` (hex, as in /proc/net/tcp{,6})."""
    out = set()
    for name in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(name).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            addr, p = local.split(":")
            if int(p, 16) == port and state == "0A":
                out.add(addr)
    return out


def test_the_server_listens_on_loopback_only_unless_asked(viewer, omx_robot):
    assert listeners(viewer.port) == {"0100007F"}  # 127.0.0.1 and nothing else
    for host in ("0.0.0.0", "::", "192.168.1.20", "example.org"):
        with pytest.raises(robokin.InputError, match="--allow-remote"):
            Viewer(omx_robot, host=host, port=0)
    for host in ("127.0.0.1", "localhost", "::1", "127.0.0.2"):
        assert check_host(host) == host
    assert check_host("0.0.0.0", allow_remote=True) == "0.0.0.0"


def test_cli_view_serves_prints_its_port_and_refuses_remote_hosts():
    env = dict(os.environ)
    env.pop("ROBOKIN_DEBUG", None)
    r = subprocess.run(
        [sys.executable, "-m", "robokin", "view", "--host", "0.0.0.0"],
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
    )
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--allow-remote" in r.stderr
    proc = subprocess.Popen(
        [sys.executable, "-m", "robokin", "view", "--port", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        sel = selectors.DefaultSelector()
        sel.register(proc.stdout, selectors.EVENT_READ)
        port, end = None, time.monotonic() + 60
        while port is None and time.monotonic() < end:
            if sel.select(timeout=1.0):
                line = proc.stdout.readline()
                assert line, proc.stderr.read()
                if line.startswith("robokin view:"):
                    port = int(line.split("(port ")[1].split(")")[0])
        assert port, "no port printed"
        page = urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10).read().decode()
        assert "<html" in page.lower()
        assert listeners(port) == {"0100007F"}
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    assert proc.returncode == 130
    assert "robokin: interrupted" in proc.stderr.read()


def test_an_arm_without_closed_form_gets_sliders_but_no_gizmo():
    ur5e = robokin.load("ur5e")
    v = Viewer(ur5e, port=0)
    try:
        assert v.gizmo is None and v.ghosts is None and len(v.sliders) == 6
        q = [0.3, -1.2, 1.3, -0.5, 1.2, 0.0]
        v.set_joints(q)
        np.testing.assert_allclose([s.value for s in v.sliders], np.degrees(q), atol=1e-3)
        np.testing.assert_allclose(v.arm.nodes[-1].position, ur5e.fk(q)[:3, 3], atol=1e-12)
        with pytest.raises(robokin.RobokinError, match="no closed-form IK"):
            v.set_target([0.3, 0.0, 0.3], 0.0)
        with pytest.raises(robokin.InputError, match="expected 6 joint values"):
            v.set_joints([0.0, 0.0])
    finally:
        v.stop()
