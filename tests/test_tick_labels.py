"""Log-axis tick labels in plain text: the same ticks and values as Matplotlib's, no mathtext."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from rrp_arm.io.tick_labels import PlainPowers, plain_log_labels, plain_power


@pytest.mark.parametrize(
    ("label", "plain"),
    [
        (r"$\mathdefault{10^{-4}}$", "10⁻⁴"),
        (r"$\mathdefault{10^{0}}$", "10⁰"),
        (r"$\mathdefault{10^{16}}$", "10¹⁶"),
        (r"$\mathdefault{2\times10^{-3}}$", "2×10⁻³"),
        (r"$\mathdefault{-10^{2}}$", "−10²"),
        (r"$\mathdefault{0.5}$", "0.5"),
        (r"$\mathdefault{-3}$", "−3"),
        ("", ""),
        # Not a plain power: left to mathtext.
        (r"$\mathdefault{10^{1.50}}$", r"$\mathdefault{10^{1.50}}$"),
        (r"$\theta_1$ [rad]", r"$\theta_1$ [rad]"),
    ],
)
def test_plain_power(label, plain):
    assert plain_power(label) == plain


def _log_figure(low: float, high: float) -> Figure:
    fig = Figure(figsize=(6, 4))
    ax = fig.subplots()
    ax.semilogy(np.linspace(0.0, 1.0, 50), np.geomspace(low, high, 50))
    return fig


def _labels(fig: Figure) -> tuple[list[float], list[str]]:
    FigureCanvasAgg(fig)
    fig.canvas.draw()
    ticks = fig.axes[0].yaxis._update_ticks()  # noqa: SLF001 (the ticks the draw showed)
    shown = [(t.get_loc(), t.label1.get_text()) for t in ticks if t.label1.get_text()]
    return [loc for loc, _ in shown], [text for _, text in shown]


@pytest.mark.parametrize(("low", "high"), [(1e-16, 1.0), (1e-3, 1e2), (0.2, 0.9)])
def test_same_ticks_as_matplotlib_without_mathtext(low, high):
    reference_locs, reference = _labels(_log_figure(low, high))
    fig = _log_figure(low, high)
    plain_log_labels(fig)
    plain_log_labels(fig)  # idempotent: not wrapped twice
    assert isinstance(fig.axes[0].yaxis.get_major_formatter(), PlainPowers)
    assert not isinstance(fig.axes[0].yaxis.get_major_formatter().inner, PlainPowers)
    locs, labels = _labels(fig)
    assert locs == reference_locs  # same ticks labelled, minor ones included
    assert labels == [plain_power(text) for text in reference]
    assert not any("$" in text for text in labels)


def test_linear_axes_are_left_alone():
    fig = Figure()
    ax = fig.subplots()
    ax.plot([0, 1], [0, 1])
    formatter = ax.yaxis.get_major_formatter()
    plain_log_labels(fig)
    assert ax.yaxis.get_major_formatter() is formatter
