"""The plan's figures: written, deterministic, and drawing the plan's own numbers."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure
from test_plots import assert_labels_fit

from rrp_arm.arm.parameters import JOINT_NAMES
from rrp_arm.io import plan_plots, plots
from rrp_arm.motion.timing import TOPP_GRIDPOINTS
from rrp_arm.study.config import RunConfig
from rrp_arm.study.engine import prepare

NAMES = ("path", "phase_plane", "limits")
POINTS = [[0.35, 0.0, 0.5], [0.3, 0.2, 0.6], [0.1, 0.3, 0.65], [0.0, 0.35, 0.7]]
PLANS = {
    "quintic line": {},
    "time-optimal line": {"profile": "time-optimal"},
    "waypoints": {"path": "waypoints", "points": POINTS, "T": 3.0},
}


def _draw(setup, folder) -> tuple[list, dict[str, Figure]]:
    """The files the plan's figures are written to, and the figures themselves."""
    figures: list[Figure] = []
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(plan_plots, "save", lambda f, d, n: figures.append(f) or plots.save(f, d, n))
        paths = plan_plots.plot_plan_figures(setup, folder)
    return paths, dict(zip(NAMES, figures, strict=True))


@pytest.fixture(scope="module")
def drawn(tmp_path_factory) -> dict:
    """Each plan's setup, files and figures, drawn once."""
    out = {}
    for name, plan in PLANS.items():
        setup = prepare(RunConfig(plan=plan))
        out[name] = (setup, *_draw(setup, tmp_path_factory.mktemp(name.replace(" ", "-"))))
    return out


def _data(ax, label: str) -> list:
    """The lines of ``ax`` called ``label`` (the curves' labels; legends are built apart)."""
    return [line for line in ax.get_lines() if line.get_label() == label]


@pytest.mark.parametrize("plan", PLANS)
def test_each_figure_is_written_as_png_and_svg(drawn, plan):
    _, paths, _ = drawn[plan]
    assert [p.name for p in paths] == [f"{n}.{ext}" for n in NAMES for ext in ("png", "svg")]
    for path in paths:
        head = path.read_bytes()[:8]
        assert head == b"\x89PNG\r\n\x1a\n" if path.suffix == ".png" else head.startswith(b"<?xml")
        assert path.stat().st_size > 10_000


def test_the_files_are_the_same_from_run_to_run(drawn, tmp_path):
    setup, paths, _ = drawn["waypoints"]
    again = plan_plots.plot_plan_figures(setup, tmp_path)
    for first, second in zip(paths, again, strict=True):
        assert first.read_bytes() == second.read_bytes(), first.name


@pytest.mark.parametrize("plan", PLANS)
def test_the_flat_figures_keep_their_labels_apart_and_off_the_data(drawn, plan):
    _, _, figures = drawn[plan]
    assert_labels_fit(figures["phase_plane"])
    assert_labels_fit(figures["limits"])


def test_the_path_is_the_tip_in_equal_axes_with_start_end_and_corners(drawn):
    setup, _, figures = drawn["waypoints"]
    tip_ax, *joint_axes = figures["path"].axes
    (tip,) = _data(tip_ax, "the tip's path")
    np.testing.assert_array_equal(np.array(tip.get_data_3d()).T, setup.samples.p)
    marks = {name: np.array(_data(tip_ax, name)[0].get_data_3d()).T for name in ("start", "end")}
    np.testing.assert_allclose(marks["start"], [POINTS[0]], atol=1e-12)
    np.testing.assert_allclose(marks["end"], [POINTS[-1]], atol=1e-12)
    corners = np.array(_data(tip_ax, "corner (the arm rests)")[0].get_data_3d()).T
    np.testing.assert_allclose(corners, POINTS[1:-1], atol=1e-12)
    spans = [np.ptp(tip_ax.get_w_lims()[2 * k : 2 * k + 2]) for k in range(3)]
    np.testing.assert_allclose(spans, spans[0], rtol=1e-12)  # one scale on x, y and z
    for k, ax in enumerate(joint_axes):
        (line,) = _data(ax, JOINT_NAMES[k])
        np.testing.assert_array_equal(line.get_ydata(), setup.samples.q[:, k])
        starts = [float(c.get_xdata()[0]) for c in _data(ax, "a segment starts")]
        np.testing.assert_allclose(starts, [seg.start for seg in setup.plan.segments[1:]])


def test_a_single_segment_marks_no_corner(drawn):
    _, _, figures = drawn["quintic line"]
    for name in ("a segment starts", "corner (the arm rests)"):
        assert not any(_data(ax, name) for fig in figures.values() for ax in fig.axes)
    assert [h.get_label() for h in figures["path"].legends[0].legend_handles] == [
        "the tip's path",
        "start",
        "end",
        "its shadow on x-y",
    ]


def test_the_time_optimal_profile_runs_under_the_mvc_and_touches_it(drawn):
    _, _, figures = drawn["time-optimal line"]
    (ax,) = figures["phase_plane"].axes
    (mvc,), (profile,) = _data(ax, "MVC"), _data(ax, "profile")
    s_mvc, sd_max = mvc.get_xdata(), mvc.get_ydata()
    assert len(s_mvc) == TOPP_GRIDPOINTS + 1
    sd = np.interp(s_mvc, profile.get_xdata(), profile.get_ydata())  # at the stages
    assert np.all(sd <= sd_max * (1 + 1e-3))
    assert np.max(sd / sd_max) >= 0.99
    assert profile.get_ydata()[[0, -1]] == pytest.approx([0.0, 0.0], abs=1e-12)  # rest to rest


def test_the_quintic_profile_peaks_at_15_over_8_T_below_the_mvc(drawn):
    setup, _, figures = drawn["quintic line"]
    (ax,) = figures["phase_plane"].axes
    (mvc,), (profile,) = _data(ax, "MVC"), _data(ax, "profile")
    # ṡ = 30 x² (1 − x)² / T, largest at x = 1/2 (t = 1 s, on the grid): 15 / (8 T).
    assert profile.get_ydata().max() == pytest.approx(15 / (8 * setup.plan.T), rel=1e-12)
    # Mid-path the MVC is θ1's margined velocity limit, 0.9 · 3 rad/s over θ1' = 2 rad: 1.35,
    # so the quintic comes to 0.9375 / 1.35 = 25/36 of it there, and less elsewhere.
    sd = np.interp(mvc.get_xdata(), profile.get_xdata(), profile.get_ydata())
    ratio = sd / mvc.get_ydata()
    assert ratio.max() == pytest.approx(25 / 36, rel=1e-6)
    assert mvc.get_xdata()[np.argmax(ratio)] == pytest.approx(0.5, abs=1e-12)


def test_the_phase_plane_has_one_panel_per_segment_from_rest_to_rest(drawn):
    setup, _, figures = drawn["waypoints"]
    axes = figures["phase_plane"].axes
    assert len(axes) == len(setup.plan.segments) == 3
    for ax, seg in zip(axes, setup.plan.segments, strict=True):
        (profile,) = _data(ax, "profile")
        s = profile.get_xdata()
        assert (s[0], s[-1]) == pytest.approx((0.0, 1.0), abs=1e-12)
        assert np.all(np.diff(s) >= 0)
        # The share of T by length: the middle of the segment at 15 / (8 T_k).
        assert profile.get_ydata().max() == pytest.approx(15 / (8 * seg.timing.T), rel=1e-5)


def test_the_time_optimal_efforts_reach_the_margin_and_no_further(drawn):
    setup, _, figures = drawn["time-optimal line"]
    margin = setup.config.plan.margin
    velocity_ax, effort_ax = figures["limits"].axes
    efforts = np.array([_data(effort_ax, name)[0].get_ydata() for name in JOINT_NAMES])
    assert margin * 0.99 <= efforts.max() <= margin * (1 + 1e-3)
    velocities = np.array([_data(velocity_ax, name)[0].get_ydata() for name in JOINT_NAMES])
    limit = setup.arm.model.velocityLimit
    np.testing.assert_allclose(velocities, np.abs(setup.samples.qd).T / limit[:, None], rtol=1e-15)
    assert margin * 0.99 <= velocities.max() <= margin * (1 + 1e-3)
    for ax in (velocity_ax, effort_ax):
        assert _data(ax, "margin")[0].get_ydata()[0] == margin
        assert _data(ax, "limit")[0].get_ydata()[0] == 1.0


def test_the_quintic_line_stays_well_inside_the_limits(drawn):
    setup, _, figures = drawn["quintic line"]
    _, effort_ax = figures["limits"].axes
    efforts = np.array([_data(effort_ax, name)[0].get_ydata() for name in JOINT_NAMES])
    expected = np.abs(setup.dynamics.tau).T / setup.arm.effort_limit[:, None]
    np.testing.assert_allclose(efforts, expected, rtol=1e-15)
    assert efforts.max() == pytest.approx(0.43194304, rel=1e-6)  # θ2, holding the arm up
