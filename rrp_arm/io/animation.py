"""The arm against the plan's ghost in meshcat: a live scene, or a self-contained page."""

from __future__ import annotations

import html
import io
import math
import re
import textwrap
import uuid
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rrp_arm.arm.model import ArmModel

if TYPE_CHECKING:
    from rrp_arm.study.scenarios import ScenarioResult

GHOST_RGBA = (0.55, 0.65, 0.80, 0.35)  # the plan's ghost arm, translucent
PLAN_PATH_COLOR = 0x2A6FDB  # planned tip path (blue)
SIM_PATH_COLOR = 0xD6336C  # simulated tip path (pink: not the orange of link 3)
ANIMATION_FPS = 50  # frames per second of an animation: every 20th sample of the 1 ms grid
CAMERA_TARGET = (0.15, 0.15, 0.40)  # [m], world
SCENE_NODES = ("arm", "plan", "paths", "floor", "/Axes")  # the axes are absolute
FLOOR_HALF_WIDTH, FLOOR_STEP = 0.8, 0.1  # [m]: a floor grid under the base, around its reach
FLOOR_COLOR = 0x9AA4B0
CAMERA_OFFSET = (0.9, -0.4, 0.3)  # [m], from the target, world axes
CAPTION_WIDTH, CAPTION_LINE = 1.0, 0.034  # [m]: the live viewer's caption panel, a line of it
CAPTION_CHARACTERS = 72  # a line of the panel at most
CAPTION_RISE = 0.5  # [m]: the panel's centre above the line of sight to the target


def meshcat_available() -> bool:
    """Whether the ``meshcat`` package can be imported (it is the ``viz`` extra)."""
    try:
        import meshcat  # noqa: F401
    except ImportError:
        return False
    return True


class RecordingWindow:
    """A stand-in for meshcat's ``ViewerWindow`` keeping the scene tree as its server does."""

    def __init__(self) -> None:
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()
        self._ids: dict[str, str] = {}

    def send(self, command) -> None:
        """Record one meshcat command (set_object, set_transform, ...)."""
        import umsgpack
        from meshcat.servers.tree import SceneTree, find_node

        data = command.lower()
        kind = data["type"]
        path = [p for p in data["path"].split("/") if p]
        if kind == "delete" and path:
            find_node(self.tree, path[:-1]).pop(path[-1], None)
        elif kind == "delete":
            self.tree = SceneTree()
        elif kind == "set_object":  # numbered ids: the same scene gives the same page
            data["object"] = _numbered_ids(data["object"], self._ids)
            node = find_node(self.tree, path)
            node.object = umsgpack.packb(data)
            node.properties = []
        elif kind == "set_property":
            find_node(self.tree, path).properties.append(umsgpack.packb(data))
        elif kind in ("set_transform", "set_animation"):
            setattr(find_node(self.tree, path), kind.removeprefix("set_"), umsgpack.packb(data))

    def get_image(self):
        """Images need a browser; a recording has none."""
        raise NotImplementedError("a recorded scene has no browser to render an image")

    def static_html(self, caption: str = "") -> str:
        """The recorded scene as one self-contained HTML page (the viewer's JS inlined).

        ``caption`` (HTML) is shown over the scene, with the animation's time.
        """
        from meshcat.servers.tree import walk
        from meshcat.servers.zmqserver import VIEWER_ROOT, create_command

        commands = []
        for node in walk(self.tree):
            packed = [node.object, *node.properties, node.transform, node.animation]
            commands += [create_command(p) for p in packed if p is not None]
        viewer_js = (Path(VIEWER_ROOT) / "main.min.js").read_text(encoding="utf-8")
        return _HTML.format(viewer_js=viewer_js, commands="".join(commands), caption=caption)


_UUID = re.compile(r"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}")


def _numbered_ids(tree: Any, ids: dict[str, str]) -> Any:
    """A copy (some of its dicts are the caller's) of a meshcat object, UUIDs numbered by ids."""
    if isinstance(tree, dict):
        return {key: _numbered_ids(value, ids) for key, value in tree.items()}
    if isinstance(tree, list):
        return [_numbered_ids(value, ids) for value in tree]
    if isinstance(tree, str) and _UUID.fullmatch(tree):
        return ids.setdefault(tree, str(uuid.UUID(int=len(ids) + 1)))
    return tree


_HTML = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>rrp_arm animation</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#caption {{ position: absolute; left: 8px; bottom: 8px; max-width: 70vw; padding: 4px 8px;
font: 13px sans-serif; color: #fff; background: rgba(0, 0, 0, 0.45); }}
</style></head>
<body>
<div id="meshcat-pane"></div>
<div id="caption">{caption} <span id="clock"></span></div>
<script>
{viewer_js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
{commands}
setInterval(function () {{
  var a = viewer.animator, t = a.duration > 0 ? a.time % a.duration : a.time;
  document.getElementById("clock").textContent = "t = " + t.toFixed(2) + " s";
}}, 50);
</script>
</body>
</html>
"""


class ArmScene:
    """The arm, the plan's ghost and the tip paths in a (live or recorded) meshcat visualizer."""

    def __init__(self, arm: ArmModel, visualizer) -> None:
        import meshcat.geometry as mg
        import meshcat.transformations as tf
        from pinocchio.visualize import MeshcatVisualizer

        self.vis = visualizer
        self.robot = MeshcatVisualizer(arm.model, None, arm.visual_model)
        self.robot.initViewer(viewer=visualizer)
        self.robot.loadViewerModel(rootNodeName="arm")
        self.ghost = MeshcatVisualizer(arm.model, None, arm.visual_model)
        self.ghost.initViewer(viewer=visualizer)
        self.ghost.loadViewerModel(rootNodeName="plan", visual_color=list(GHOST_RGBA))
        # meshcat's own grid is far wider than the arm and hard to place: a floor of our own,
        # at z = 0 under the base.
        visualizer["/Grid"].set_property("visible", False)
        visualizer["floor"].set_object(
            mg.LineSegments(
                mg.PointsGeometry(_floor_points()), mg.LineBasicMaterial(color=FLOOR_COLOR)
            )
        )
        # meshcat's orbit controls always look at the origin: the scene is shifted instead.
        shift = tf.translation_matrix([-c for c in CAMERA_TARGET])
        for node in SCENE_NODES:
            visualizer[node].set_transform(shift)
        # The camera object lives in meshcat's y-up frame: (x, y, z)_world -> (x, z, -y).
        x, y, z = CAMERA_OFFSET
        visualizer["/Cameras/default/rotated/<object>"].set_property("position", [x, z, -y])

    def display(self, q: Sequence[float], q_plan: Sequence[float] | None = None) -> None:
        """Place the arm at ``q`` and the ghost at ``q_plan`` (default: with the arm)."""
        self.robot.display(np.asarray(q, dtype=float))
        self.ghost.display(np.asarray(q if q_plan is None else q_plan, dtype=float))

    def show_caption(self, text: str) -> None:
        """Show ``text`` on a panel facing the default camera, above the arm.

        The live viewer's caption: its page is meshcat's, with no room of ours for text.
        """
        import meshcat.geometry as mg

        lines = textwrap.wrap(text, CAPTION_CHARACTERS, max_lines=8, placeholder=" …") or [""]
        width, height = CAPTION_WIDTH, CAPTION_LINE * (len(lines) + 1)
        image = mg.PngImage(_text_png("\n".join(lines), width / height))
        material = mg.MeshBasicMaterial(map=mg.ImageTexture(image), transparent=True)
        self.vis["caption"].set_object(mg.Box([width, height, 1e-4]), material)
        # Its faces span the camera's right and up axes; the camera sits at CAMERA_OFFSET from
        # the target, the scene shifted so that the target is at the origin.
        forward = -np.asarray(CAMERA_OFFSET) / np.linalg.norm(CAMERA_OFFSET)
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        pose = np.eye(4)
        pose[:3, :3] = np.column_stack([right, up, -forward])
        pose[:3, 3] = CAPTION_RISE * up
        self.vis["caption"].set_transform(pose)

    def draw_paths(self, p_plan: np.ndarray, p_simulated: np.ndarray | None = None) -> None:
        """Draw the planned (and simulated) tip paths, shape (n, 3) [m], as lines."""
        import meshcat.geometry as mg

        for name, points, color in (
            ("plan", p_plan, PLAN_PATH_COLOR),
            ("simulated", p_simulated, SIM_PATH_COLOR),
        ):
            if points is None or len(points) < 2:
                continue
            geometry = mg.PointsGeometry(np.asarray(points, dtype=np.float32).T)
            self.vis["paths"][name].set_object(
                mg.Line(geometry, mg.LineBasicMaterial(color=color, linewidth=2))
            )

    def animation(self, q: np.ndarray, q_plan: np.ndarray, *, stride: int, fps: float):
        """A ``meshcat.animation.Animation`` of the arm along ``q`` and the ghost along ``q_plan``.

        ``q`` (n, 3) and ``q_plan`` (m, 3), m >= n: the arm holds its last state while the ghost
        finishes the plan; a frame every ``stride`` samples, ``fps`` of them a second.
        """
        import meshcat.animation

        anim = meshcat.animation.Animation(default_framerate=fps)
        for frame, k in enumerate(range(0, len(q_plan), stride)):
            with anim.at_frame(self.vis, frame) as recorder:
                for viz, qk in ((self.robot, q[min(k, len(q) - 1)]), (self.ghost, q_plan[k])):
                    # Pinocchio places each body through its viewer: record them as key frames.
                    live = viz.viewer
                    viz.viewer = recorder
                    try:
                        viz.display(np.asarray(qk, dtype=float))
                    finally:
                        viz.viewer = live
        return anim

    def play(self, result: ScenarioResult, *, speed: float = 1.0, repetitions: float = 1) -> float:
        """Play a simulation, its plan's ghost and both tip paths; return how long it lasts [s]."""
        dt = float(result.samples.t[1] - result.samples.t[0])
        stride = max(1, round(1.0 / (ANIMATION_FPS * dt)))
        self.draw_paths(result.samples.p, result.p_world_ee)
        self.display(result.simulation.q[0], result.samples.q[0])
        anim = self.animation(
            result.simulation.q, result.samples.q, stride=stride, fps=speed / (stride * dt)
        )
        self.vis.set_animation(anim, play=True, repetitions=repetitions)
        return float(result.samples.t[-1] - result.samples.t[0]) / speed


def _floor_points() -> np.ndarray:
    """The floor grid's segments as point pairs (3, 2 m) [m], world frame, on z = 0."""
    ticks = np.arange(-FLOOR_HALF_WIDTH, FLOOR_HALF_WIDTH + 1e-9, FLOOR_STEP)
    ends = np.full_like(ticks, FLOOR_HALF_WIDTH)
    pairs = [(ticks, -ends, ticks, ends), (-ends, ticks, ends, ticks)]  # along y, then along x
    starts = np.concatenate([np.stack([x0, y0]) for x0, y0, _, _ in pairs], axis=1)
    stops = np.concatenate([np.stack([x1, y1]) for _, _, x1, y1 in pairs], axis=1)
    xy = np.stack([starts, stops], axis=2).reshape(2, -1)  # start, stop, start, stop, ...
    return np.vstack([xy, np.zeros(xy.shape[1])]).astype(np.float32)


def _text_png(text: str, aspect: float) -> bytes:
    """``text``'s lines in white on a dark panel of width/height ``aspect``, as a PNG."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    text = text.encode("utf-8", "replace").decode("utf-8")  # a lone surrogate cannot be drawn
    figure = Figure(figsize=(12.0, 12.0 / aspect), dpi=100, facecolor=(0.12, 0.14, 0.18))
    figure.text(0.02, 0.5, text, color="white", fontsize=21, va="center", parse_math=False)
    buffer = io.BytesIO()
    FigureCanvasAgg(figure).print_png(buffer)
    return buffer.getvalue()


def caption(result: ScenarioResult) -> str:
    """What an animation shows: the run, and what the arm, the ghost and the two paths are."""
    contacts = result.simulation.contacts
    stops = ""
    if contacts:
        first = contacts[0]
        stops = f"; {len(contacts)} contacts with the stops, the first at t = {first.t:.3f} s"
    return (
        f"{result.name}, {result.controller} (simulated payload {result.payload:g} kg, "
        f"{result.status}{stops}). Solid: the simulated arm; translucent: the plan; "
        "thin blue line: the planned tip path; thin pink line: the simulated tip path."
    )


def recorded_visualizer():
    """A ``meshcat.Visualizer`` on a :class:`RecordingWindow` (no server, no network)."""
    import meshcat

    return meshcat.Visualizer(window=RecordingWindow())


def scenario_animation(result: ScenarioResult) -> str:
    """The self-contained page that plays a simulation against the plan's ghost, looping."""
    vis = recorded_visualizer()
    ArmScene(result.arm, vis).play(result, repetitions=math.inf)  # three.js counts repetitions
    return vis.window.static_html(html.escape(caption(result)))
