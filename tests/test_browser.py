"""The arm as a person sees it: meshcat pages rendered by headless Chromium.

Each test takes real screenshots (software WebGL) and looks for the orange of link 3 where the
camera model says it must be. Screenshots are kept under ``out/screenshots/``.
"""

from __future__ import annotations

import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pinocchio as pin
import pytest
from conftest import REPO

from rrp_arm.arm.model import COLORS
from rrp_arm.io.animation import CAMERA_OFFSET, CAMERA_TARGET
from rrp_arm.io.writers import write_output, write_study
from rrp_arm.motion.plan import line_plan
from rrp_arm.study.config import RunConfig
from rrp_arm.study.scenarios import run_study

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
SHOTS = REPO / "out" / "screenshots"
WIDTH, HEIGHT = 800, 600
FOV_DEG = 75.0  # meshcat's default camera
# [s] of real time for each try of a screenshot: Chromium now and then never ends a virtual-time
# budget on a page with an open websocket; a fresh try renders it, and later tries wait longer
# for a loaded machine.
SCREENSHOT_TRIES = (60, 180, 360)

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(CHROMIUM is None, reason="no Chromium found (Debian: apt install chromium)"),
]


def screenshot(url: str, name: str, budget_ms: int, tmp_path: Path) -> np.ndarray:
    """Render ``url`` in headless Chromium for ``budget_ms`` of virtual time; RGB in [0, 1]."""
    SHOTS.mkdir(parents=True, exist_ok=True)
    out = SHOTS / f"{name}.png"
    out.unlink(missing_ok=True)
    for timeout in SCREENSHOT_TRIES:
        try:
            subprocess.run(
                command(url, out, budget_ms, tmp_path / f"profile-{name}-{timeout}"),
                capture_output=True,
                timeout=timeout,
                check=False,
            )
            break
        except subprocess.TimeoutExpired:
            continue
    else:
        pytest.fail(f"Chromium wrote no screenshot of {url} in {len(SCREENSHOT_TRIES)} tries")
    assert out.exists(), f"Chromium wrote no screenshot of {url}"
    return mpimg.imread(out)[..., :3]


def command(url: str, out: Path, budget_ms: int, profile: Path) -> list[str]:
    """Headless Chromium rendering ``url`` for ``budget_ms`` of virtual time into ``out``."""
    return [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        f"--user-data-dir={profile}",
        f"--window-size={WIDTH},{HEIGHT}",
        f"--virtual-time-budget={budget_ms}",
        f"--screenshot={out}",
        url,
    ]


def link3_mask(image: np.ndarray) -> np.ndarray:
    """Pixels of link 3's orange rod (lit or shaded), not background, grid, paths or payload.

    One-pixel lines (the tip paths, the red-to-orange world x axis) are removed by requiring a
    pixel's 3 × 3 neighbourhood to match too: the rod is several pixels wide.
    """
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    target = np.array(COLORS["link3"][:3])
    # Shading scales the colour: compare hue-like ratios, not absolute values.
    mask = (r > 0.35) & (r - g > 0.5 * (target[0] - target[1]) * r) & (g - b > 0.2 * r) & (b < 0.4)
    eroded = mask.copy()
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            eroded &= np.roll(np.roll(mask, dr, axis=0), dc, axis=1)
    return eroded


def project(p_world: np.ndarray) -> tuple[float, float]:
    """Pixel (column, row) of a world point for the viewers' camera (look-at, z up)."""
    offset = np.asarray(CAMERA_OFFSET)
    d = np.asarray(p_world) - np.asarray(CAMERA_TARGET) - offset
    forward = -offset / np.linalg.norm(offset)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    x, y, z = d @ right, d @ up, d @ forward
    t = np.tan(np.radians(FOV_DEG / 2))
    return (x / (z * t * WIDTH / HEIGHT) + 1) / 2 * WIDTH, (1 - y / (z * t)) / 2 * HEIGHT


def link3_pixel(arm, q) -> np.ndarray:
    """Where the centre of link 3's rod appears on screen at q."""
    data, geom = arm.model.createData(), arm.visual_model.createData()
    pin.forwardKinematics(arm.model, data, np.asarray(q, dtype=float))
    pin.updateGeometryPlacements(arm.model, data, arm.visual_model, geom)
    k = arm.visual_model.getGeometryId("link3_0")
    return np.array(project(geom.oMg[k].translation))


def centroid(mask: np.ndarray) -> np.ndarray:
    rows, cols = np.nonzero(mask)
    return np.array([cols.mean(), rows.mean()])


@pytest.fixture(scope="module")
def animated(tmp_path_factory):
    results = run_study(RunConfig(), ["perturbed-start"])
    out = tmp_path_factory.mktemp("anim") / "out"
    write_output(out, lambda stage: write_study(results, stage, plots=False))
    page = out / "perturbed-start" / "open-loop" / "animation.html"
    return results.runs["perturbed-start"]["open-loop"], page


def test_animation_file_is_self_contained_and_small(animated):
    _, page = animated
    text = page.read_text()
    assert "http://" not in text.split("<script>", 2)[2][:2000]  # commands are data: URIs
    assert "MeshCat.Viewer" in text
    assert page.stat().st_size < 3_000_000


def test_the_floor_lies_under_the_base_and_the_caption_names_the_run(animated, tmp_path):
    result, page = animated
    text = page.read_text()
    assert "perturbed-start, open-loop (simulated payload 0.5 kg, diverged; 3 contacts" in text
    assert 'id="clock"' in text  # the animation's time, beside the caption
    image = screenshot(page.as_uri(), "animation-floor", 400, tmp_path)
    floor = np.all(np.abs(image - np.array([0x9A, 0xA4, 0xB0]) / 255) < 0.08, axis=-1)
    floor[:30] = False  # meshcat's "Open Controls" bar
    rows, cols = np.nonzero(floor)
    assert rows.size > 500, "no floor grid drawn"
    # Seen from above, the floor at z = 0 stays below joint 2 on screen, and runs under the base.
    _, joint2_row = project(np.array([0.0, 0.0, 0.4]))
    assert rows.min() > joint2_row
    base = np.array(project(np.zeros(3)))
    assert np.hypot(cols - base[0], rows - base[1]).min() < 15


def test_animation_draws_the_arm_where_it_is_and_moves(animated, tmp_path):
    result, page = animated
    early = screenshot(page.as_uri(), "animation-early", 400, tmp_path)
    late = screenshot(page.as_uri(), "animation-late", 1200, tmp_path)
    expected = np.array([link3_pixel(result.arm, q) for q in result.simulation.q[::20]])
    centres = []
    for image in (early, late):
        mask = link3_mask(image)
        assert mask.sum() > 60, "link 3 is not drawn"
        c = centroid(mask)
        # On the path that link 3's centre takes on screen, within a few pixels.
        assert np.linalg.norm(expected - c, axis=1).min() < 25
        centres.append(c)
    assert np.linalg.norm(centres[1] - centres[0]) > 10, "the arm did not move"
    assert np.abs(early - late).sum() > 100


@pytest.fixture()
def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_view(*args, port):
    proc = subprocess.Popen(
        [sys.executable, "-m", "rrp_arm", "view", *args, "--no-open", "--port", str(port)],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    lines = []
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        lines.append(line)
        if line.startswith(("playing", "showing")):
            return proc, lines
        if proc.poll() is not None:
            break
    proc.kill()
    pytest.fail(f"rrp-arm view did not start: {lines} {proc.stderr.read()}")


def stop_view(proc) -> tuple[int, str]:
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    return proc.returncode, proc.stderr.read()


def test_live_viewer_shows_the_arm_at_the_plan_start(tmp_path, free_port, arm, params):
    proc, lines = start_view(port=free_port)
    try:
        url = f"http://127.0.0.1:{free_port}/static/"
        assert f"meshcat viewer: {url}\n" in lines
        image = screenshot(url, "live-start", 2500, tmp_path)
    finally:
        code, err = stop_view(proc)
    # Ctrl-C closes the viewer and its server; like every command, it then exits with 130.
    assert code == 130 and "interrupted by SIGINT" in err and "Traceback" not in err
    plan = line_plan(params, (0.35, 0.0, 0.5), (0.0, 0.35, 0.7))
    mask = link3_mask(image)
    assert mask.sum() > 60
    np.testing.assert_allclose(centroid(mask), link3_pixel(arm, plan.joint(0.0)[0]), atol=12)


def test_live_viewer_plays_a_scenario(tmp_path, free_port):
    proc, lines = start_view("nominal", port=free_port)
    try:
        image = screenshot(f"http://127.0.0.1:{free_port}/static/", "live-nominal", 3500, tmp_path)
    finally:
        code, _ = stop_view(proc)
    assert code == 130
    # The terminal carries the caption: the run, and what the arm, the ghost and the paths are.
    playing = [line for line in lines if line.startswith("playing ")]
    assert playing and "nominal, open-loop (simulated payload 0.5 kg, tracked)" in playing[0]
    assert "translucent: the plan; thin blue line: the planned tip path" in playing[0]
    assert link3_mask(image).sum() > 60
    # The scene carries it too: a dark panel above the arm, in the top third of the view.
    panel = np.all(np.abs(image - np.array([0.12, 0.14, 0.18])) < 0.03, axis=-1)
    rows, _ = np.nonzero(panel)
    assert rows.size > 12_000 and rows.max() < HEIGHT / 3
