"""Fixed figure margins: what fits() catches, and save() laying a figure out when they fail."""

from __future__ import annotations

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from rrp_arm.io.figure_layout import fits, grid
from rrp_arm.io.plots import legend_below, save


def _figure(ylabel: str = "y [m]", left: float = 0.9) -> Figure:
    fig = Figure(figsize=(6, 4))
    ax = fig.subplots(gridspec_kw=grid(fig, left=left, bottom=0.8))
    (line,) = ax.plot(np.linspace(0, 2, 50), np.linspace(-0.5, 1.5, 50) ** 2)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.set_title("a title")
    legend_below(fig, [line], ["a curve"], ncol=1)
    return fig


def _drawn(fig: Figure) -> Figure:
    FigureCanvasAgg(fig)
    fig.canvas.draw()
    return fig


def test_generous_margins_fit():
    assert fits(_drawn(_figure()))


def test_a_label_cut_at_the_edge_does_not_fit():
    assert not fits(_drawn(_figure(left=0.1)))


def test_a_title_over_another_does_not_fit():
    fig = Figure(figsize=(6, 4))
    ax = fig.subplots(gridspec_kw=grid(fig, top=0.2))  # no room for two titles above it
    ax.set_title("the axes' title")
    fig.suptitle("the figure's title")
    assert not fits(_drawn(fig))


def test_a_label_over_a_plotting_area_does_not_fit():
    fig = Figure(figsize=(6, 4))
    left, right = fig.subplots(1, 2, gridspec_kw=grid(fig, 1, 2, wspace=0.05))
    right.set_ylabel("right's label, in left's plot")
    assert not fits(_drawn(fig))


def test_save_lays_out_a_figure_its_margins_do_not_fit(tmp_path):
    fig = _figure(left=0.1)
    paths = save(fig, tmp_path, "cramped")
    assert [p.name for p in paths] == ["cramped.png", "cramped.svg"]
    assert fits(_drawn(fig))  # drawn where constrained layout put the axes
    assert fig.axes[0].get_position().x0 > 0.1 / 6 + 0.05


def test_long_names_and_statuses_are_wrapped_inside_the_figure(tmp_path, monkeypatch):
    # Scenario names may be 100 characters long, statuses name a blow-up: no layout can shrink
    # a title wider than the figure, so it is broken into lines first.
    from rrp_arm.io import plots
    from rrp_arm.study.config import from_dict
    from rrp_arm.study.scenarios import prepare, run_scenario

    name = "a-scenario-whose-name-is-long-" * 3
    config = from_dict({"plan": {"T": 0.2}, "control": {"omega_n": 3000.0},
                        "scenarios": {name: {"M": 0.6}}})  # fmt: skip
    result = run_scenario(prepare(config), name, "adaptive")
    assert result.status.startswith("blow-up")
    drawn = []
    monkeypatch.setattr(plots, "save", lambda fig, folder, base: drawn.append(fig) or [])
    for plot in (plots.plot_joints, plots.plot_ee_error, plots.plot_payload_estimate):
        plot(result, tmp_path)
    for fig in drawn:  # with their own margins, without constrained layout
        assert fits(_drawn(fig)), fig.get_suptitle() or fig.axes[0].get_title()


def test_sweep_figures_fit_their_own_margins(tmp_path, monkeypatch):
    # The maps included: their colour bar is an axes of the grid, placed by margins too.
    from rrp_arm.io import sweep_plots
    from rrp_arm.study.config import from_dict
    from rrp_arm.study.scenarios import prepare
    from rrp_arm.study.sweep import run_sweeps

    grids = {"dz_count": 3, "M_count": 3, "map_dz_count": 2, "map_M_count": 2, "gamma_count": 2}
    sweeps = run_sweeps(prepare(from_dict({"plan": {"T": 0.5}, "sweep": grids})), threads=1)
    drawn = []
    monkeypatch.setattr(sweep_plots, "save", lambda fig, folder, base: drawn.append(fig) or [])
    for job in sweep_plots.sweep_figure_jobs(sweeps, tmp_path):
        job()
    assert len(drawn) == 6  # δz, M, two maps, linearisation, γ
    for fig in drawn:
        assert fig.get_layout_engine() is None
        assert fits(_drawn(fig)), fig.axes[0].get_title()


def test_a_map_of_one_cell_or_one_value_is_drawn(tmp_path, monkeypatch):
    # A colour scale of no width draws no cell, and one grid value has no neighbour to halve to.
    from rrp_arm.io import sweep_plots
    from rrp_arm.study.config import from_dict
    from rrp_arm.study.scenarios import prepare
    from rrp_arm.study.sweep import run_sweeps

    for values in ([2.0, 2.0], [0.0, 0.0], [np.nan, 1e-3], [np.nan, np.nan]):
        norm = sweep_plots._log_norm(np.array(values))  # noqa: SLF001
        assert 0.0 < norm.vmin < norm.vmax and np.isfinite(norm.vmax), values
    np.testing.assert_allclose(sweep_plots._cell_edges(np.array([-2.0]), 0.5), [-2.5, -1.5])  # noqa: SLF001
    np.testing.assert_allclose(sweep_plots._cell_edges(np.array([0.0, 1.0, 3.0]), 0.5),  # noqa: SLF001
                               [-0.5, 0.5, 2.0, 4.0])  # fmt: skip

    grids = {"dz_count": 3, "M_count": 3, "map_dz_count": 1, "map_M_count": 1, "gamma_count": 2}
    sweeps = run_sweeps(prepare(from_dict({"plan": {"T": 0.5}, "sweep": grids})), threads=1)
    fig = sweep_plots._map_figure(sweeps, "open-loop")  # noqa: SLF001
    mesh = fig.axes[0].collections[0]
    assert mesh.norm.vmin < mesh.norm.vmax
    assert fig.axes[0].get_xlim() == (-2.5, -1.5)  # one cell around δz = −2 cm
    assert fits(_drawn(fig))
