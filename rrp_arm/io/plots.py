"""Figures of the plan, a simulation and the identification (no pyplot state), as PNG and SVG."""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure, FigureBase
from matplotlib.legend_handler import HandlerTuple
from matplotlib.patches import Patch

from rrp_arm.arm.parameters import JOINT_NAMES, Q_LOWER, Q_UPPER
from rrp_arm.study.scenarios import TRACKING_THRESHOLD, ScenarioResult, Setup

if TYPE_CHECKING:
    from rrp_arm.study.sweep import NoiseStudy

# SVG ids and metadata fixed, so that a figure's file does not change from run to run.
matplotlib.rcParams["svg.hashsalt"] = "rrp_arm"

# Mathtext, not Unicode combining dots: a combining dot is placed badly by most fonts.
JOINT_LABELS = (r"$\theta_1$ [rad]", r"$\theta_2$ [rad]", r"$d_3$ [m]")
RATE_LABELS = (r"$\dot\theta_1$ [rad/s]", r"$\dot\theta_2$ [rad/s]", r"$\dot d_3$ [m/s]")
EFFORT_LABELS = (r"$\tau_1$ [N·m]", r"$\tau_2$ [N·m]", r"$f_3$ [N]")
PLAN_DOT_EVERY = 40  # plan samples between two dots: every 40 ms on the 1 ms grid
ERROR_FLOOR = 1e-16  # log axis: exact zeros (t = 0 on the plan) are drawn at this floor
LIMIT_MARGIN = 0.1  # of a joint's range: how much of the region past a limit stays visible
LIMIT_NEAR = 0.25  # of a joint's range: a limit this close to the plan is brought into view
LIMIT_STYLE: dict[str, Any] = {"color": "0.55", "alpha": 0.2, "lw": 0}
THRESHOLD_LABEL = (
    f"{TRACKING_THRESHOLD * 100:g} % threshold "
    "(tracked: stays below; converged: ends below; diverged: ends above)"
)


def save(fig: Figure, folder: Path, name: str) -> list[Path]:
    """Write a figure as ``name.png`` and ``name.svg`` into ``folder``; return both paths."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = [folder / f"{name}.png", folder / f"{name}.svg"]
    # The layout does not depend on the resolution: solve it once, for both files.
    FigureCanvasAgg(fig)
    engine = fig.get_layout_engine()
    if engine is not None:
        engine.execute(fig)
        fig.set_layout_engine(None)
    fig.savefig(paths[0], dpi=100, metadata={"Software": None})
    fig.savefig(paths[1], metadata={"Date": None})
    return paths


def labelled(ax: Axes, xlabel: str, ylabel: str, which: Literal["major", "both"] = "major") -> None:
    """Label the axes and grid them lightly (``which="both"`` on a log axis)."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, which=which, alpha=0.3)


def legend_below(fig: FigureBase, handles: list, labels: list[str], ncol: int) -> None:
    """One legend for the whole figure, below its axes (the layout leaves it room)."""
    fig.legend(
        handles,
        labels,
        loc="outside lower center",
        ncol=ncol,
        fontsize=8,
        frameon=False,
        handler_map={tuple: HandlerTuple(ndivide=None)},
    )


def wrapped(title: str, fig: Figure) -> str:
    """A title (12 pt) broken into lines no wider than the figure, a character taken as 0.62 em."""
    return textwrap.fill(title, max(int(fig.get_figwidth() * 72.0 / (0.62 * 12.0)), 20))


def _mark_violation(axes, result: ScenarioResult) -> tuple[list, list[str]]:
    """Mark the first time out of (or onto) the joint limits; return its legend entry, if any.

    Given one axes per joint, only the joint that left its limits is marked, or with stops each
    contact in its joint's panel.
    """
    sim = result.simulation
    t_violation, what = sim.limit_violation_time, sim.limit_violation
    if t_violation is None or what is None:
        return [], []
    if sim.contacts and len(axes) == len(JOINT_NAMES):
        lines = [axes[c.joint].axvline(c.t, color="tab:red", ls=":", lw=1.2) for c in sim.contacts]
        return lines[:1], [f"contact with a stop (first: {what}, t = {t_violation:.3f} s)"]
    if len(axes) == len(JOINT_NAMES):
        axes = [axes[JOINT_NAMES.index(what.split()[0])]]
    lines = [ax.axvline(t_violation, color="tab:red", ls=":", lw=1.2) for ax in axes]
    return lines[:1], [f"{what}, t = {t_violation:.3f} s"]


def plot_torques(setup: Setup, folder: Path) -> list[Path]:
    """Feed-forward efforts along the plan (section 2)."""
    t, tau = setup.samples.t, setup.dynamics.tau
    fig = Figure(figsize=(8, 7.3), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    lines = []
    for k, ax in enumerate(axes):
        lines += ax.plot(t, tau[:, k], color=f"C{k}")
        ax.set_ylabel(EFFORT_LABELS[k])
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    legend_below(fig, lines, [label.split(" [")[0] for label in EFFORT_LABELS], ncol=3)
    fig.suptitle(
        r"Feed-forward joint efforts along the plan, $\tau = \mathrm{RNEA}(q, \dot q, \ddot q)$,"
        " nominal payload"
    )
    return save(fig, folder, "torques")


def plot_efforts(result: ScenarioResult, folder: Path) -> list[Path]:
    """Each joint's effort against its motor's limits (dashed), the time at a limit shaded."""
    sim, limit, at_limit = result.simulation, result.arm.effort_limit, result.at_effort_limit
    fig = Figure(figsize=(8, 7.3), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    lines = []
    for k, ax in enumerate(axes):
        lines += ax.plot(sim.t, sim.tau[:, k], color=f"C{k}")
        bounds = [ax.axhline(sign * limit[k], color="k", ls="--", lw=1) for sign in (-1, 1)]
        span = ax.get_xaxis_transform()  # x in data, y from the axes' bottom (0) to top (1)
        ax.fill_between(sim.t, 0, 1, where=at_limit[:, k], transform=span, **LIMIT_STYLE)
        # Dots as well: a few milliseconds at the limit is too thin a band to see.
        (dots,) = ax.plot(sim.t[at_limit[:, k]], sim.tau[at_limit[:, k], k], ".", color="tab:red")
        ax.set_ylabel(EFFORT_LABELS[k])
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    seconds = ", ".join(f"{s:.3f}" for s in result.saturated_s)
    handles = [tuple(lines), bounds[0], (Patch(**LIMIT_STYLE), dots)]
    labels = ["the motors' efforts", "its limit, ±[arm] effort_limit", f"at the limit: {seconds} s"]
    legend_below(fig, handles, labels, ncol=3)
    title = f"{result.name}, {result.controller}: joint efforts against the motors' limits"
    fig.suptitle(wrapped(title, fig))
    return save(fig, folder, "efforts")


def plot_reaction_force(setup: Setup, folder: Path) -> list[Path]:
    """Force along joint 2's axis that link 1 exerts on link 2 (section 3)."""
    t, f2 = setup.samples.t, setup.dynamics.f2_axis
    fig = Figure(figsize=(8, 4.4), layout="constrained")
    ax = fig.subplots()
    lines = ax.plot(t, f2, color="C3") + ax.plot(t, -f2, color="C7", ls="--", lw=1)
    labelled(ax, "t [s]", "force [N]")
    labels = ["f2_axis (along (0, −1, 0) of link 2)", "report's f2(2) = −f2_axis (along +y)"]
    legend_below(fig, lines, labels, ncol=2)
    ax.set_title("Reaction force at joint 2 along its axis (link 2 frame)")
    return save(fig, folder, "reaction_force")


def _y_range(shown: list[np.ndarray], lowest: float, highest: float) -> tuple[float, float]:
    """The span of ``shown`` clipped to ``[lowest, highest]`` (NaN ignored), padded 5 % inside."""
    bottom = max(min(float(np.nanmin(a)) for a in shown), lowest)
    top = min(max(float(np.nanmax(a)) for a in shown), highest)
    pad = 0.05 * max(top - bottom, 1e-9)
    return max(bottom - pad, lowest), min(top + pad, highest)


def _position_range(k: int, planned: np.ndarray, simulated: np.ndarray) -> tuple[float, float]:
    """The view of joint k: the plan, the simulated curve and the limits near the plan."""
    lower, upper = float(Q_LOWER[k]), float(Q_UPPER[k])
    margin, near = LIMIT_MARGIN * (upper - lower), LIMIT_NEAR * (upper - lower)
    shown = [planned, simulated]
    if planned.min() - lower < near:
        shown.append(np.array([lower - margin]))
    if upper - planned.max() < near:
        shown.append(np.array([upper + margin]))
    return _y_range(shown, lower - margin, upper + margin)


def _shade_limits(ax: Axes, k: int, view: tuple[float, float]) -> bool:
    """Shade what of the view lies past joint k's limits; return whether anything did."""
    lower, upper = float(Q_LOWER[k]), float(Q_UPPER[k])
    if view[0] < lower:
        ax.axhspan(view[0], lower, **LIMIT_STYLE)
    if view[1] > upper:
        ax.axhspan(upper, view[1], **LIMIT_STYLE)
    return view[0] < lower or view[1] > upper


def _note_off_axis(
    ax: Axes, t: np.ndarray, y: np.ndarray, view: tuple[float, float], unit: str, color: str
) -> None:
    """Say where and how far the simulated curve leaves the visible range (nothing if never)."""
    bottom, top = view
    outside = (y < bottom) | (y > top)
    if not np.any(outside):
        return
    first = int(np.argmax(outside))
    farthest = y[int(np.argmax(np.maximum(y - top, bottom - y)))]
    above = bool(y[first] > top)
    # The note is the axes' title, as inside the plotting area it would cover some curve.
    marker = "^" if above else "v"
    edge = ax.get_xaxis_transform()
    ax.plot(t[first], float(above), marker, color=color, ms=6, transform=edge, clip_on=False)
    ax.set_title(
        f"outside the plotted range from t = {t[first]:.2f} s,\n"
        f"reaches {f'{farthest:#.3g}'.rstrip('.')} {unit}".replace("-", "\N{MINUS SIGN}"),
        fontsize=8,
        color="0.25",
    )


def plot_joints(result: ScenarioResult, folder: Path) -> list[Path]:
    """Simulated joint positions and velocities against the plan (dots), limits shaded."""
    s, sim = result.samples, result.simulation
    dots = slice(None, None, PLAN_DOT_EVERY)
    fig = Figure(figsize=(11, 7), layout="constrained")
    axes = fig.subplots(2, 3, sharex=True)
    position_lines, shaded = [], False
    for k in range(3):
        for row, (planned, simulated, names) in enumerate(
            ((s.q[:, k], sim.q[:, k], JOINT_LABELS), (s.qd[:, k], sim.qd[:, k], RATE_LABELS))
        ):
            ax = axes[row, k]
            (line,) = ax.plot(sim.t, simulated, color=f"C{k}")
            (plan_dots,) = ax.plot(s.t[dots], planned[dots], ".", color="k", ms=3.5)
            if row == 0:
                position_lines.append(line)
                view = _position_range(k, planned, simulated)
                shaded = _shade_limits(ax, k, view) or shaded
            else:
                span = max(float(np.ptp(planned)), 1e-3)
                view = _y_range([planned, simulated], planned.min() - span, planned.max() + span)
            unit = names[k].split("[")[1].rstrip("]")
            _note_off_axis(ax, sim.t, simulated, view, unit, f"C{k}")
            ax.set_ylim(*view)
            ax.set_ylabel(names[k])
            ax.grid(True, alpha=0.3)
        axes[1, k].set_xlabel("t [s]")
    handles = [tuple(position_lines), plan_dots]
    labels = [r"simulated ($\theta_1$, $\theta_2$, $d_3$)", "plan"]
    if shaded:
        handles.append(Patch(**LIMIT_STYLE))
        labels.append("outside the joint limits")
    violation = _mark_violation(axes[0], result)
    legend_below(fig, handles + violation[0], labels + violation[1], ncol=4)
    title = (
        f"{result.name}, {result.controller}: joint positions (top) and velocities (bottom), "
        f"simulated payload {result.payload:g} kg"
    )
    fig.suptitle(wrapped(title, fig))
    return save(fig, folder, "joints")


def plot_ee_error(result: ScenarioResult, folder: Path) -> list[Path]:
    """Error ratio ‖p − p_d‖ / L (L the tip path's length), log axis, with the 1 % threshold."""
    sim = result.simulation
    fig = Figure(figsize=(8, 5), layout="constrained")
    ax = fig.subplots()
    error = result.ee_error_ratio
    # The axis spans the data: exact zeros (t = 0 on the plan) sit at its bottom edge.
    bottom = max(float(error[error > 0].min(initial=TRACKING_THRESHOLD)), ERROR_FLOOR)
    lines = ax.semilogy(sim.t, np.maximum(error, bottom), color="C0")
    ax.set_ylim(bottom=bottom)
    lines.append(ax.axhline(TRACKING_THRESHOLD, color="0.4", ls="--", lw=1))
    violation = _mark_violation([ax], result)
    labelled(ax, "t [s]", r"$e = \Vert p - p_d \Vert \,/\, \Vert B - A \Vert$ [-]", "both")
    labels = ["e(t)", THRESHOLD_LABEL] + violation[1]
    legend_below(fig, lines + violation[0], labels, ncol=1 if violation[1] else 2)
    title = (
        f"{result.name}, {result.controller}: end-effector error ratio, "
        f"max {result.ee_error_ratio.max():.3g} ({result.status})"
    )
    ax.set_title(wrapped(title, fig))
    return save(fig, folder, "ee_error")


def plot_payload_estimate(result: ScenarioResult, folder: Path) -> list[Path]:
    """The adaptive controller's payload estimate M̂(t) against the simulated payload."""
    sim = result.simulation
    M_hat = sim.estimates["M_hat"]
    fig = Figure(figsize=(8, 6.5), layout="constrained")
    title = f"{result.name}, {result.controller}: payload estimate, final {M_hat[-1]:.5g} kg"
    if result.payload > 0:
        title += f" ({(M_hat[-1] - result.payload) / result.payload:+.2e})"
    fig.suptitle(wrapped(title, fig))
    ax_M, ax_error = fig.subplots(2, 1, sharex=True)
    lines = ax_M.plot(sim.t, M_hat, color="C0")
    lines.append(ax_M.axhline(result.payload, color="0.4", ls="--", lw=1))
    ax_M.set_ylabel(r"$\hat M$ [kg]")
    ax_M.grid(True, alpha=0.3)
    relative = np.maximum(np.abs(M_hat - result.payload) / max(result.payload, 1e-300), ERROR_FLOOR)
    ax_error.semilogy(sim.t, relative, color="C1")
    labelled(ax_error, "t [s]", r"$|\hat M - M| \,/\, M$ [-]", "both")
    labels = [r"estimate $\hat M(t)$", f"simulated payload M = {result.payload:g} kg"]
    legend_below(fig, lines, labels, ncol=2)
    return save(fig, folder, "payload_estimate")


def plot_plan(setup: Setup, folder: Path) -> list[Path]:
    """Write the plan's figures (efforts and joint-2 reaction) into ``folder``."""
    return plot_torques(setup, folder) + plot_reaction_force(setup, folder)


def noise_figure(study: NoiseStudy) -> Figure:
    """Relative error and standard error of the payload estimate against the noise level."""
    fig = Figure(figsize=(8, 5.4), layout="constrained")
    ax = fig.subplots()
    sigma, rows = study.rows[:, 0], study.rows
    handles = ax.loglog(sigma, rows[:, 2], "o-", color="C0")
    handles += ax.loglog(sigma, rows[:, 3], "v--", color="C0", lw=1)
    handles += ax.loglog(sigma, rows[:, 4], "s:", color="C1")
    handles.append(ax.axhline(0.02, color="0.5", lw=0.8, ls="-."))
    labels = ["mean |M̂ − M| / M", "max |M̂ − M| / M", "mean standard error / M", "2 % target"]
    noise = "position noise σ_q [rad, m]  (effort noise 1000 σ_q [N·m, N])"
    labelled(ax, noise, "relative to M [-]", "both")
    legend_below(fig, handles, labels, ncol=4)
    title = (
        f"Payload identification from the planned motion ({study.M:g} kg), "
        f"{study.trials} seeded trials per level"
    )
    ax.set_title(wrapped(title, fig))  # within the figure whatever the payload and trials
    return fig
