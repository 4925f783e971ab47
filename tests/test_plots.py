"""Every figure shows its labels whole, inside the figure and apart; small maps are drawn."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure

from rrp_arm.io import plots, sweep_plots
from rrp_arm.study.config import RunConfig, from_dict
from rrp_arm.study.scenarios import prepare, run_scenario
from rrp_arm.study.sweep import noise_study, run_sweeps

TOLERANCE_PX = 2.0
"""How far [px] a label may stray past the figure's edge or into another before it counts."""

LONG_NAME = "a-scenario-whose-name-is-long-" * 3
GRIDS = {"dz_count": 3, "M_count": 3, "map_dz_count": 2, "map_M_count": 2, "gamma_count": 2}


def _in_view(labels, view: tuple[float, float], axis: int) -> list:
    """The tick labels whose tick lies within the view (the others are not drawn)."""
    low, high = sorted(view)
    return [t for t in labels if low <= t.get_position()[axis] <= high]


def drawn_texts(fig: Figure) -> list:
    """The figure drawn, and its visible texts: titles, axis, tick and legend labels."""
    fig.draw_without_rendering()
    texts, legends = [], []
    for panel in (fig, *fig.subfigs):
        texts += panel.texts  # the suptitle is one
        legends += panel.legends
    for ax in fig.axes:
        texts += [ax.title, ax.xaxis.get_label(), ax.yaxis.get_label()]
        texts += [ax.xaxis.get_offset_text(), ax.yaxis.get_offset_text()]
        texts += _in_view(ax.get_xticklabels(which="both"), ax.get_xlim(), 0)
        texts += _in_view(ax.get_yticklabels(which="both"), ax.get_ylim(), 1)
        legends.append(ax.get_legend())
    texts += [t for legend in legends if legend is not None for t in legend.get_texts()]
    return [t for t in texts if t.get_visible() and t.get_text().strip()]


def assert_labels_fit(fig: Figure) -> None:
    """Every visible text inside the figure, over no other text and off every plotting area."""
    texts = drawn_texts(fig)
    boxes = np.array([t.get_window_extent().extents for t in texts])
    names = [t.get_text() for t in texts]
    tol = TOLERANCE_PX
    x0, y0, x1, y1 = boxes.T
    width, height = fig.bbox.width, fig.bbox.height
    outside = (x0 < -tol) | (y0 < -tol) | (x1 > width + tol) | (y1 > height + tol)
    assert not outside.any(), [n for n, o in zip(names, outside, strict=True) if o]
    apart = (x1[:, None] <= x0[None, :] + tol) | (x1[None, :] <= x0[:, None] + tol)
    apart |= (y1[:, None] <= y0[None, :] + tol) | (y1[None, :] <= y0[:, None] + tol)
    np.fill_diagonal(apart, True)
    overlapping = [(names[i], names[j]) for i, j in zip(*np.nonzero(~apart), strict=True) if i < j]
    assert not overlapping, overlapping
    for ax in fig.axes:
        a = ax.bbox.extents
        off = (x1 <= a[0] + tol) | (x0 >= a[2] - tol) | (y1 <= a[1] + tol) | (y0 >= a[3] - tol)
        assert off.all(), [n for n, o in zip(names, off, strict=True) if not o]


@pytest.fixture(scope="module")
def setup():
    return prepare(RunConfig())


@pytest.fixture(scope="module")
def blow_up():
    # Scenario names may be 100 characters long and statuses name a blow-up: no layout can
    # shrink a title wider than the figure, so it is broken into lines first.
    scenarios = {LONG_NAME: {"M": 0.6}}
    changes = {"plan": {"T": 0.2}, "control": {"omega_n": 3000.0}, "sim": {"saturate": False}}
    config = from_dict({**changes, "scenarios": scenarios})
    result = run_scenario(prepare(config), LONG_NAME, "adaptive")
    assert result.status.startswith("blow-up")
    return result


@pytest.fixture(scope="module")
def sweeps():
    return run_sweeps(prepare(from_dict({"plan": {"T": 0.5}, "sweep": GRIDS})), threads=1)


def _figures(monkeypatch, draw) -> list[Figure]:
    """The figures ``draw()`` builds, kept instead of written."""
    drawn: list[Figure] = []
    for module in (plots, sweep_plots):
        monkeypatch.setattr(module, "save", lambda fig, folder, name: drawn.append(fig) or [])
    draw()
    return drawn


def test_plan_figures_fit(setup, tmp_path, monkeypatch):
    figures = _figures(monkeypatch, lambda: plots.plot_plan(setup, tmp_path))
    assert len(figures) == 2
    for fig in figures:
        assert_labels_fit(fig)


@pytest.mark.parametrize("controller", ["open-loop", "adaptive"])
def test_simulation_figures_fit(setup, tmp_path, monkeypatch, controller):
    # The heavy payload's open loop leaves the joint limits and its axes (marked and noted).
    result = run_scenario(setup, "heavy-payload", controller)
    kinds = [plots.plot_joints, plots.plot_ee_error, plots.plot_efforts]
    if controller == "adaptive":
        kinds.append(plots.plot_payload_estimate)
    figures = _figures(monkeypatch, lambda: [plot(result, tmp_path) for plot in kinds])
    for fig in figures:
        assert_labels_fit(fig)


def test_long_names_and_statuses_are_wrapped_inside_the_figure(blow_up, tmp_path, monkeypatch):
    kinds = (
        plots.plot_joints,
        plots.plot_ee_error,
        plots.plot_efforts,
        plots.plot_payload_estimate,
    )
    figures = _figures(monkeypatch, lambda: [plot(blow_up, tmp_path) for plot in kinds])
    assert len(figures) == 4
    for fig in figures:
        assert LONG_NAME[:20] in (fig.get_suptitle() or fig.axes[0].get_title())
        assert_labels_fit(fig)


def test_sweep_figures_fit(sweeps, tmp_path, monkeypatch):
    # The maps included: their colour bar is laid out with them.
    jobs = sweep_plots.sweep_figure_jobs(sweeps, tmp_path)
    figures = _figures(monkeypatch, lambda: [job() for job in jobs])
    assert len(figures) == 6  # δz, M, two maps, linearisation, γ
    for fig in figures:
        assert_labels_fit(fig)


def test_noise_figure_fits(setup):
    study = noise_study(setup, trials=2)
    assert_labels_fit(plots.noise_figure(study))
    # A longer title (a payload of many digits, more trials) is wrapped, not cut at the edge.
    assert_labels_fit(plots.noise_figure(study._replace(M=123.456789, trials=100000)))


def test_a_map_of_one_cell_or_one_value_is_drawn():
    # A colour scale of no width draws no cell, and one grid value has no neighbour to halve to.
    for values in ([2.0, 2.0], [0.0, 0.0], [np.nan, 1e-3], [np.nan, np.nan]):
        norm = sweep_plots._log_norm(np.array(values))  # noqa: SLF001
        assert 0.0 < norm.vmin < norm.vmax and np.isfinite(norm.vmax), values
    edges = sweep_plots._cell_edges  # noqa: SLF001
    np.testing.assert_allclose(edges(np.array([-2.0]), 0.5), [-2.5, -1.5])
    np.testing.assert_allclose(edges(np.array([0.0, 1.0, 3.0]), 0.5), [-0.5, 0.5, 2.0, 4.0])

    grids = GRIDS | {"map_dz_count": 1, "map_M_count": 1}
    sweeps = run_sweeps(prepare(from_dict({"plan": {"T": 0.5}, "sweep": grids})), threads=1)
    fig = sweep_plots._map_figure(sweeps, "open-loop")  # noqa: SLF001
    mesh = fig.axes[0].collections[0]
    assert mesh.norm.vmin < mesh.norm.vmax
    assert fig.axes[0].get_xlim() == (-2.5, -1.5)  # one cell around δz = −2 cm
    assert_labels_fit(fig)


def test_the_joint_that_leaves_its_limits_is_marked_in_its_own_panel(tmp_path, monkeypatch):
    free = prepare(RunConfig().with_changes(sim={"stops": False}))
    result = run_scenario(free, "perturbed-start", "open-loop")  # d3 leaves at 0.773 s
    (fig,) = _figures(monkeypatch, lambda: plots.plot_joints(result, tmp_path))
    marked = [ax for ax in fig.axes if any(line.get_linestyle() == ":" for line in ax.lines)]
    assert marked == [fig.axes[2]]  # the d3 position panel, not the five others
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "d3 went below its lower limit 0 m, t = 0.773 s" in labels
    notes = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert notes and all(n.startswith("outside the plotted range from t = ") for n in notes)


def test_the_error_axis_spans_the_data(setup, tmp_path, monkeypatch):
    result = run_scenario(setup, "perturbed-start", "computed-torque")  # starts at 1.87e-2
    (fig,) = _figures(monkeypatch, lambda: plots.plot_ee_error(result, tmp_path))
    bottom = fig.axes[0].get_ylim()[0]
    assert bottom == pytest.approx(result.ee_error_ratio.min(), rel=1e-12)
    assert bottom > 1e-8


def test_each_contact_is_marked_in_its_joints_panel(setup, tmp_path, monkeypatch):
    result = run_scenario(setup, "perturbed-start", "open-loop")  # d3, θ2, then d3 again
    (fig,) = _figures(monkeypatch, lambda: plots.plot_joints(result, tmp_path))
    marked = {
        ax: [line.get_xdata()[0] for line in ax.lines if line.get_linestyle() == ":"]
        for ax in fig.axes
    }
    times = [c.t for c in result.simulation.contacts]
    assert marked[fig.axes[1]] == [times[1]] and marked[fig.axes[2]] == [times[0], times[2]]
    assert not any(marked[ax] for ax in fig.axes if ax not in (fig.axes[1], fig.axes[2]))
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "contact with a stop (first: d3 reached its lower stop 0 m, t = 0.773 s)" in labels
