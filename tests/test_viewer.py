"""The meshcat scene without a browser: recorded pages, animations, and the viewer's errors."""

import socket
import subprocess
import sys
import time

import numpy as np
import pytest
import umsgpack
from conftest import in_process

from rrp_arm.io.animation import ANIMATION_FPS, ArmScene, RecordingWindow, recorded_visualizer
from rrp_arm.io.writers import scenario_animation
from rrp_arm.study.config import RunConfig
from rrp_arm.study.scenarios import run_study


@pytest.fixture(scope="module")
def nominal():
    return run_study(RunConfig(), ["nominal"]).runs["nominal"]["open-loop"]


def test_scene_records_both_arms_and_the_paths(arm, nominal):
    vis = recorded_visualizer()
    scene = ArmScene(arm, vis)
    scene.draw_paths(nominal.samples.p, nominal.p_world_ee)
    tree = vis.window.tree["meshcat"]
    assert sorted(tree["arm"]["visuals"]) == ["link1_0", "link2_0", "link3_0", "payload_0"]
    assert sorted(tree["plan"]["visuals"]) == ["link1_0", "link2_0", "link3_0", "payload_0"]
    assert sorted(tree["paths"]) == ["plan", "simulated"]
    ghost = umsgpack.unpackb(tree["plan"]["visuals"]["link3_0"].object)
    material = ghost["object"]["materials"][0]
    assert material["transparent"] is True and material["opacity"] == pytest.approx(0.35)
    solid = umsgpack.unpackb(tree["arm"]["visuals"]["link3_0"].object)
    assert "opacity" not in solid["object"]["materials"][0] or (
        solid["object"]["materials"][0]["opacity"] == 1.0
    )


@pytest.mark.parametrize(
    ("text", "lines"),
    [("$\\frac{$ and $x^2$, as written", 1), ("a\udcffb", 1), ("", 1), ("word " * 40, 3)]
    + [("x" * 10_000, 8)],
    ids=["math-text", "surrogate", "empty", "three-lines", "at-most-eight-lines"],
)
def test_the_caption_panel_shows_any_text_and_grows_with_its_lines(arm, text, lines):
    vis = recorded_visualizer()
    ArmScene(arm, vis).show_caption(text)
    panel = umsgpack.unpackb(vis.window.tree["meshcat"]["caption"].object)["object"]
    width, height, _ = (panel["geometries"][0][k] for k in ("width", "height", "depth"))
    assert (width, height) == pytest.approx((1.0, 0.034 * (lines + 1)))
    assert panel["images"][0]["url"].startswith("data:image/png;base64,")


def test_display_places_the_payload_at_the_tip(arm, nominal):
    vis = recorded_visualizer()
    scene = ArmScene(arm, vis)
    q = nominal.simulation.q[700]
    scene.display(q)
    packed = vis.window.tree["meshcat"]["arm"]["visuals"]["payload_0"].transform
    T = np.array(umsgpack.unpackb(packed)["matrix"]).reshape(4, 4).T  # column-major
    np.testing.assert_allclose(T[:3, 3], nominal.p_world_ee[700], atol=1e-6)


def test_animation_is_decimated_to_50_frames_per_second(arm, nominal):
    scene = ArmScene(arm, recorded_visualizer())
    anim = scene.animation(nominal.simulation.q, nominal.samples.q, stride=20, fps=ANIMATION_FPS)
    clips = anim.lower()
    assert len(clips) == 8  # 4 bodies, arm and ghost
    for clip in clips:
        assert clip["clip"]["fps"] == 50
        for track in clip["clip"]["tracks"]:
            assert len(track["keys"]) == 101  # 0 .. 2 s every 20 ms


def test_animation_page_is_self_contained(nominal):
    html = scenario_animation(nominal)
    assert html.startswith("<!DOCTYPE html>")
    assert "new MeshCat.Viewer" in html
    assert 'fetch("data:application/octet-binary;base64,' in html
    assert "<script src=" not in html  # nothing to download
    assert 0.5e6 < len(html.encode()) < 3e6


def test_animation_page_is_the_same_from_run_to_run(arm, nominal):
    assert scenario_animation(nominal) == scenario_animation(nominal)
    # Ids are numbered; an object still names its own geometry and material.
    vis = recorded_visualizer()
    ArmScene(arm, vis).draw_paths(nominal.samples.p, nominal.p_world_ee)
    tree = vis.window.tree["meshcat"]
    lowered = [umsgpack.unpackb(tree["arm"]["visuals"][name].object)["object"]
               for name in ("link1_0", "payload_0")] + [
               umsgpack.unpackb(tree["paths"]["plan"].object)["object"]]  # fmt: skip
    ids = []
    for obj in lowered:
        assert obj["object"]["geometry"] == obj["geometries"][0]["uuid"]
        assert obj["object"]["material"] == obj["materials"][0]["uuid"]
        ids += [obj["object"]["uuid"], obj["object"]["geometry"], obj["object"]["material"]]
    assert all(i.startswith("00000000-0000-0000-0000-") for i in ids)
    assert len(set(ids)) == len(ids)


def test_numbered_ids_leave_the_callers_objects_alone():
    import meshcat.geometry as mg

    vis = recorded_visualizer()
    box = mg.Box([1.0, 1.0, 1.0])
    twin = {"twin": box.uuid}  # a material option that names an id: the caller's own dict
    material = mg.MeshPhongMaterial(userData=twin)
    vis["a"].set_object(box, material)
    vis["b"].set_object(box, material)
    assert twin == {"twin": box.uuid}
    a, b = (umsgpack.unpackb(vis.window.tree["meshcat"][k].object)["object"] for k in "ab")
    assert a["materials"][0]["userData"]["twin"] == b["materials"][0]["userData"]["twin"]
    assert a["materials"][0]["userData"]["twin"] == a["object"]["geometry"]


def test_recording_window_refuses_images():
    with pytest.raises(NotImplementedError):
        RecordingWindow().get_image()


def test_run_without_meshcat_skips_animations_with_one_warning(tmp_path):
    out = tmp_path / "out"
    code = (
        "import sys, importlib.abc\n"
        "class Block(importlib.abc.MetaPathFinder):\n"
        "    def find_spec(self, name, path, target=None):\n"
        "        if name == 'meshcat' or name.startswith('meshcat.'):\n"
        "            raise ImportError('blocked for the test')\n"
        "sys.meta_path.insert(0, Block())\n"
        "from rrp_arm.app.cli import main\n"
        f"sys.exit(main(['run', 'nominal', '--out', {str(out)!r}]))\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stderr.splitlines() == [
        "rrp-arm: warning: meshcat is not installed (the 'viz' extra): animations skipped"
    ]
    assert (out / "nominal" / "open-loop" / "simulation.csv").exists()
    assert not (out / "nominal" / "open-loop" / "animation.html").exists()


def view(*args, timeout=60):
    return subprocess.run(
        [sys.executable, "-m", "rrp_arm", "view", *args, "--no-open"],
        capture_output=True,
        text=True,
        stdin=subprocess.DEVNULL,
        timeout=timeout,
    )


def test_view_refuses_a_port_in_use():
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        result = view("--port", str(port))
    assert result.returncode == 2
    assert result.stderr.splitlines() == [
        f"rrp-arm: error: port {port} is already in use on 127.0.0.1"
    ]


def test_view_gives_up_on_a_silent_zmq_url():
    with socket.socket() as s:  # a port nobody answers on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    start = time.monotonic()
    result = view("--zmq-url", f"tcp://127.0.0.1:{port}")
    assert result.returncode == 2
    assert result.stderr.splitlines() == [
        f"rrp-arm: error: no meshcat server answers at tcp://127.0.0.1:{port} within 3 s"
    ]
    assert time.monotonic() - start < 20


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["wobbly"], "unknown scenario 'wobbly': expected one of nominal, perturbed-start"),
        (["--speed", "0"], "argument --speed: expected a number > 0, got 0"),
        (["--zmq-url", "localhost"], "invalid --zmq-url 'localhost': expected tcp://HOST:PORT"),
        (["--controller", "pid"], "argument --controller: invalid choice: 'pid'"),
    ],
)
def test_view_bad_arguments(capsys, args, message):
    code, _, err = in_process(capsys, ["view", *args, "--no-open"])
    assert code == 2
    lines = err.splitlines()
    assert len(lines) == 1 and message in lines[0], err


@pytest.mark.parametrize("url", ["tcp://[::1", "tcp://127.0.0.1:99999", "tcp://host", "tcp:// x:1"])
def test_a_malformed_zmq_url_is_refused_at_once(capsys, monkeypatch, url):
    def never(*args, **kwargs):
        raise AssertionError("the work started before the URL was checked")

    monkeypatch.setattr("rrp_arm.study.scenarios.prepare", never)
    code, _, err = in_process(capsys, ["view", "nominal", "--zmq-url", url, "--no-open"])
    assert code == 2
    assert err.splitlines() == [
        f"rrp-arm: error: invalid --zmq-url {url!r}: expected tcp://HOST:PORT"
    ]
