"""Figures of the sweeps: error against δz and M per controller, the maps, the linearisation, γ."""

from __future__ import annotations

from collections.abc import Callable
from math import ceil
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

from rrp_arm.io.plots import ERROR_FLOOR, labelled, legend_below, save
from rrp_arm.study.scenarios import TRACKING_THRESHOLD
from rrp_arm.study.sweep import SweepResults


def _branches(ax: Axes, dz: np.ndarray, values: np.ndarray, *args, **kwargs) -> list:
    """Plot the δz < 0 and δz > 0 branches apart: a log axis cannot show the 0 at δz = 0."""
    lines = []
    for side in (dz < 0.0, dz > 0.0):
        if np.any(side):
            marker = {"marker": "o", "ms": 3} if np.sum(side) == 1 else {}  # a point is no line
            lines += ax.semilogy(dz[side], values[side], *args, **kwargs, **marker)
    return lines[:1]  # one legend entry for both


def _error_figure(results: SweepResults, key: str, unit: str, scale: float) -> Figure:
    """Final and max error ratio of each controller against δz or M."""
    result = results.dz if key == "dz" else results.M
    fig = Figure(figsize=(9.6, 5.6), layout="constrained")  # wide enough for five columns
    ax = fig.subplots()
    handles: list[Any] = []
    labels, maxima = [], []
    for k, controller in enumerate(results.config.controllers):
        cols = result.columns(controller)
        x = np.array([getattr(result.specs[i], key) for i in cols]) * scale
        final, worst = (
            np.maximum(e[cols], ERROR_FLOOR) for e in (result.final_error, result.max_error)
        )
        handles += ax.semilogy(x, final, "o-", ms=3, color=f"C{k}")
        labels.append(f"{controller}, final")
        maxima += ax.semilogy(x, worst, "--", lw=1, color=f"C{k}")
    # Where the start error is a run's largest, the maxima coincide: one entry, which says so.
    handles.append(tuple(maxima))
    labels.append("each one's max, dashed\n(coinciding curves hide each other)")
    if key == "dz" and "open-loop" in results.config.controllers:
        table = results.linear_comparison()
        branch = _branches(ax, table[:, 0] * scale, table[:, 1], ":", color="k")
        handles += branch  # none if δz = 0 is the only value
        labels += ["open-loop, final, linearised (0 at δz = 0)"] * len(branch)
    handles.append(ax.axhline(TRACKING_THRESHOLD, color="0.5", lw=0.8, ls="-."))
    labels.append(f"{TRACKING_THRESHOLD * 100:g} % threshold")
    labelled(ax, unit, "end-effector error ratio [-]", "both")
    # Two entries a column: the controllers' finals, then the maxima and the references.
    legend_below(fig, handles, labels, ncol=ceil(len(handles) / 2))
    duration = float(result.t[-1] - result.t[0])
    ax.set_title(f"Error ratio against the {unit.split(' [')[0]} ({duration:g} s motion)")
    return fig


def _cell_edges(centres: np.ndarray, half: float) -> np.ndarray:
    """Edges of the cells around grid values, halfway between them; ``± half`` for one value."""
    if len(centres) == 1:
        return np.array([centres[0] - half, centres[0] + half])
    middle = 0.5 * (centres[1:] + centres[:-1])
    return np.concatenate([[2 * centres[0] - middle[0]], middle, [2 * centres[-1] - middle[-1]]])


def _log_norm(values: np.ndarray) -> LogNorm:
    """A colour scale over the finite values, floored; a decade around them if they are equal."""
    shown = np.maximum(values[np.isfinite(values)], ERROR_FLOOR)
    low, high = (float(shown.min()), float(shown.max())) if shown.size else (ERROR_FLOOR, 1.0)
    if high <= low * (1.0 + 1e-9):  # a colour bar of no width draws no cell
        low, high = low / np.sqrt(10.0), high * np.sqrt(10.0)
    return LogNorm(vmin=low, vmax=high)


def _map_figure(results: SweepResults, controller: str) -> Figure:
    """Final error ratio of one controller over the (δz, M) grid."""
    map_dz, map_M = results.map_dz, results.map_M
    cols = results.map.columns(controller)
    final = results.map.final_error[cols].reshape(len(map_M), len(map_dz))
    fig = Figure(figsize=(7, 5.5), layout="constrained")
    ax = fig.subplots()
    dz_edges, M_edges = _cell_edges(map_dz * 100.0, 0.5), _cell_edges(map_M, 0.1)
    shown = np.maximum(final, ERROR_FLOOR)
    mesh = ax.pcolormesh(
        dz_edges, M_edges, shown, shading="flat", norm=_log_norm(final), cmap="viridis"
    )
    fig.colorbar(mesh, ax=ax, label="final end-effector error ratio [-]")
    ax.set_xlabel("start offset δz [cm]")
    ax.set_ylabel("payload M [kg]")
    ax.set_title(f"{controller}: final error ratio over (δz, M)")
    return fig


def _linearisation_figure(results: SweepResults) -> Figure:
    """Open loop: e(t) simulated and linearised at a few δz, and e(T) against δz."""
    histories = results.open_loop_histories((0.001, 0.005, 0.01, 0.02))
    fig = Figure(figsize=(12, 5.6), layout="constrained")
    left, right = fig.subfigures(1, 2, squeeze=False)[0]
    ax_t, ax_dz = left.subplots(), right.subplots()
    t = results.dz.t
    handles, labels = [], []
    for k, (dz, (simulated, predicted)) in enumerate(histories.items()):
        handles += ax_t.semilogy(t, np.maximum(simulated, ERROR_FLOOR), color=f"C{k}")
        labels.append(f"δz = {dz * 100:g} cm, simulated")
        if not np.any(predicted > 0.0):  # δz = 0: the prediction is 0 throughout, off the axis
            labels[-1] += " (linearised: 0)"
            continue
        handles += ax_t.semilogy(t, np.maximum(predicted, ERROR_FLOOR), "--", color=f"C{k}")
        labels.append(f"δz = {dz * 100:g} cm, linearised")
    labelled(ax_t, "t [s]", "open-loop error ratio [-]", "both")
    ax_t.set_title("Linear growth until the nonlinearity takes over")
    legend_below(left, handles, labels, ncol=2)

    table = results.linear_comparison()
    x, predicted, simulated = table[:, 0] * 100, table[:, 1], table[:, 2]
    handles = _branches(ax_dz, x, predicted, "-", color="k")
    labels = ["linearised (Φ from ABA derivatives), ∝ |δz|"] * len(handles)  # none at δz = 0 only
    off = x != 0.0
    shown = np.maximum(simulated[off], ERROR_FLOOR)
    handles += ax_dz.semilogy(x[off], shown, "o", ms=4, color="C3")
    labels.append("nonlinear simulation")
    if not np.all(off):
        # At δz = 0 the simulation stays on the plan: its e(T) is round-off, orders of magnitude
        # below the rest, so it is marked on the bottom edge and its value given, not plotted.
        edge = ax_dz.get_xaxis_transform()
        (on_plan,) = ax_dz.plot(
            0.0, 0.0, "v", ms=7, mfc="none", color="C3", clip_on=False, transform=edge
        )
        handles.append(on_plan)
        labels.append(
            f"δz = 0: e(T) = {simulated[~off][0]:.1e}, on the plan (below the axis); linearised: 0"
        )
    labelled(ax_dz, "start offset δz [cm]", "final error ratio at t = T [-]", "both")
    ax_dz.set_title("Final error: prediction against simulation")
    legend_below(right, handles, labels, ncol=1)
    return fig


def _gamma_figure(results: SweepResults) -> Figure:
    """Adaptive controller: final error ratio and payload estimate against γ."""
    table = results.gamma_table()
    margin = results.gamma_margin()
    fig = Figure(figsize=(8, 5.6), layout="constrained")
    ax = fig.subplots()
    gamma = table[:, 0]
    handles = ax.loglog(gamma, np.maximum(table[:, 1], ERROR_FLOOR), "o-", ms=3, color="C0")
    handles += ax.loglog(gamma, np.maximum(table[:, 4], ERROR_FLOOR), "s--", ms=3, color="C1")
    labels = [
        "final end-effector error ratio",
        r"payload estimate's error $|\hat M(T) - M| \,/\, M$",
    ]
    for value, style, target in ((1e-5, ":", "final error ratio"), (1e-2, "-.", "estimate")):
        handles.append(ax.axhline(value, color="0.5", lw=0.8, ls=style))
        labels.append(f"target of the {target}: {value:g}")
    handles.append(ax.axvline(results.gamma_default, color="C2", lw=1.2))
    labels.append(f"[control] gamma = {results.gamma_default:g} kg²/J")
    if margin["fails_again_at"] is not None:
        handles.append(ax.axvline(margin["fails_again_at"], color="C3", lw=1.2, ls="--"))
        labels.append(f"targets lost from γ = {margin['fails_again_at']:g} (the held update)")
    labelled(ax, "adaptation gain γ [kg²/J]", "relative error [-]", "both")
    legend_below(fig, handles, labels, ncol=2)
    ax.set_title(
        f"Adaptive control, {results.config.gamma_M:g} kg payload: the end of the motion against γ"
        "\n(targets: final error ratio 1e-5, estimate within 1 %)"
    )
    return fig


def sweep_figure_jobs(results: SweepResults, folder: Path) -> list[Callable[[], list[Path]]]:
    """The sweeps' figures as independent jobs, the longest first (each writes one figure)."""

    def job(name: str, draw: Callable[..., Figure], *args) -> Callable[[], list[Path]]:
        return lambda: save(draw(*args), folder, name)

    jobs = []
    if "open-loop" in results.config.controllers:
        jobs.append(job("linearisation", _linearisation_figure, results))
    if results.gamma is not None:
        jobs.append(job("gamma_adaptive", _gamma_figure, results))
    jobs += [job(f"map_{c}", _map_figure, results, c) for c in results.config.map_controllers]
    jobs.append(job("dz", _error_figure, results, "dz", "start offset δz [cm]", 100.0))
    jobs.append(job("M", _error_figure, results, "M", "payload M [kg]", 1.0))
    return jobs
