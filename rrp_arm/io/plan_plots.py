"""The plan's own figures: its path, its phase plane, and how near it runs to the arm's limits."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator

from rrp_arm.arm.parameters import JOINT_NAMES
from rrp_arm.io.plots import JOINT_LABELS, LIMIT_STYLE, labelled, legend_below, save, wrapped
from rrp_arm.motion.plan import Plan
from rrp_arm.motion.timing import Limits, max_velocity_curve
from rrp_arm.study.engine import Setup

CORNER_STYLE: dict[str, Any] = {"color": "0.4", "ls": ":", "lw": 1, "label": "a segment starts"}
PHASE_COLUMNS = 4  # segments side by side before the phase plane starts a new row
MVC_VIEW = 3.0  # the phase plane shows ṡ up to this many times the profile's peak, at most
SYMBOLS = [label.split(" [")[0] for label in JOINT_LABELS]  # θ1, θ2, d3 in mathtext


def plot_plan_figures(setup: Setup, folder: Path) -> list[Path]:
    """Write the plan's path, phase plane and limit fractions into ``folder``.

    Args:
        setup: The run's arm, plan, samples and efforts.
        folder: Where ``path``, ``phase_plane`` and ``limits`` go, each as PNG and SVG.

    Returns:
        The six files written.
    """
    figures = {"path": _path, "phase_plane": _phase_plane, "limits": _limits}
    return [p for name, draw in figures.items() for p in save(draw(setup), folder, name)]


def _about(plan: Plan) -> str:
    """The plan in a few words, for a title."""
    nbsp = "\u00a0"  # no-break spaces: a wrapped title keeps "T = 0.812 s" on one line
    count = len(plan.segments)
    segments = f"{count}{nbsp}segment{'s' * (count > 1)}"
    return f"{plan.profile}, T{nbsp}={nbsp}{plan.T:.4g}{nbsp}s, {segments}"


def _ends(plan: Plan) -> np.ndarray:
    """The tip [m, world] where each segment starts and where the last ends, (segments + 1, 3)."""
    zero, one = np.zeros(1), np.ones(1)
    starts = [seg.path.tip(zero, zero, zero)[0][0] for seg in plan.segments]
    return np.array([*starts, plan.segments[-1].path.tip(one, zero, zero)[0][0]])


def _mark_corners(ax: Axes, plan: Plan) -> list:
    """A dotted line at each time [s] a segment after the first starts (the arm rests there)."""
    return [ax.axvline(seg.start, **CORNER_STYLE) for seg in plan.segments[1:]]


def _path(setup: Setup) -> Figure:
    """The tip's path in 3-D (equal axes) beside θ1, θ2 and d3 against time.

    The joints are drawn against time, not as a curve in joint space: their units differ (rad,
    rad, m), so such a curve has no meaningful aspect, and against time the timing shows too:
    where the arm is fast and where it rests at a corner.
    """
    p, plan = setup.samples.p, setup.plan
    fig = Figure(figsize=(11, 6), layout="constrained")
    left, right = fig.subfigures(1, 2, squeeze=False, width_ratios=(1.15, 1))[0]
    ax = left.add_subplot(projection="3d")
    ends = _ends(plan)
    handles = ax.plot(*p.T, color="C0", label="the tip's path")
    handles += ax.plot(*ends[:1].T, "o", color="tab:green", label="start")
    handles += ax.plot(*ends[-1:].T, "s", color="tab:red", label="end")
    if len(ends) > 2:
        handles += ax.plot(*ends[1:-1].T, "D", color="k", ms=5, label="corner (the arm rests)")
    # A cube around the path: equal scales on x, y, z, so that the path keeps its shape.
    centre, half = (p.max(0) + p.min(0)) / 2, 0.55 * max(float(np.ptp(p, axis=0).max()), 1e-3)
    for k, axis in enumerate("xyz"):
        getattr(ax, f"set_{axis}lim")(centre[k] - half, centre[k] + half)
        getattr(ax, f"set_{axis}label")(f"{axis} [m]")
        getattr(ax, f"{axis}axis").set_major_locator(MaxNLocator(5))  # 0.05 m steps crowd
    # Its shadow on the cube's floor: a single line in 3-D hides how it runs in depth.
    floor = np.full(len(p), centre[2] - half)
    handles += ax.plot(p[:, 0], p[:, 1], floor, color="0.65", lw=1, label="its shadow on x-y")
    ax.set_box_aspect((1, 1, 1), zoom=0.9)  # the zoom leaves the z label room
    ax.set_title("tip, world frame", fontsize=10)
    axes = right.subplots(3, 1, sharex=True)
    for k, joint_ax in enumerate(axes):
        joint_ax.plot(setup.samples.t, setup.samples.q[:, k], color=f"C{k}", label=JOINT_NAMES[k])
        corners = _mark_corners(joint_ax, plan)
        labelled(joint_ax, "t [s]" if k == 2 else "", JOINT_LABELS[k])
    handles += corners[:1]
    legend_below(fig, handles, [h.get_label() for h in handles], ncol=len(handles))
    title = f"The planned path in 3-D (left) and in the joints (right): {_about(plan)}"
    fig.suptitle(wrapped(title, fig))
    return fig


def _phase_plane(setup: Setup) -> Figure:
    """Each segment's ṡ(s) under its maximum velocity curve, ``[plan] margin`` of the limits."""
    plan, t, margin = setup.plan, setup.samples.t, setup.config.plan.margin
    limits = Limits.of(setup.arm, margin)
    count = len(plan.segments)
    columns, rows = min(count, PHASE_COLUMNS), math.ceil(count / PHASE_COLUMNS)
    fig = Figure(figsize=(max(9.0, 3.6 * columns), 1.6 + 3.6 * rows), layout="constrained")
    axes = list(fig.subplots(rows, columns, squeeze=False).flat)
    for k, (ax, seg) in enumerate(zip(axes, plan.segments, strict=False)):
        s_mvc, mvc = max_velocity_curve(seg.path, setup.arm, limits)
        # The samples inside the segment, and its ends exactly: the curve runs from rest to rest.
        inside = t[(t >= seg.start) & (t <= seg.start + seg.timing.T)] - seg.start
        s, sd, _ = seg.timing.at(np.unique(np.concatenate([[0.0], inside, [seg.timing.T]])))
        # nanmin: where TOPP-RA finds no bound (a joint at rest along the path) the MVC is inf.
        top = 1.08 * float(np.nanmin([mvc.max(), MVC_VIEW * sd.max()]))
        ax.fill_between(s_mvc, mvc, np.maximum(mvc, top), **LIMIT_STYLE)
        handles = ax.plot(s_mvc, mvc, color="k", lw=1.2, label="MVC")
        handles += ax.plot(s, sd, color="C0", label="profile")
        ax.set(xlim=(0.0, 1.0), ylim=(0.0, top))
        labelled(ax, "s [-]", r"$\dot s$ [1/s]")
        ends = f"t = {seg.start:.3f} to {seg.start + seg.timing.T:.3f} s"
        ax.set_title(f"segment {k + 1}: {ends}", fontsize=10)
    for ax in axes[count:]:  # the grid's cells past the last segment
        ax.set_axis_off()
    labels = [
        f"maximum velocity curve (MVC), {margin:g} of the limits",
        rf"the plan's $\dot s(s)$ ({plan.profile})",
        r"above the MVC: no $\ddot s$ keeps every limit",
    ]
    legend_below(fig, [*handles, Patch(**LIMIT_STYLE)], labels, ncol=3)
    title = f"Phase plane, s from 0 to 1 along each segment: {_about(plan)}"
    fig.suptitle(wrapped(title, fig))
    return fig


def _limits(setup: Setup) -> Figure:
    """|q̇_i| and |τ_i| over the arm's own (unmargined) limits against time, the margin drawn."""
    t, plan, margin = setup.samples.t, setup.plan, setup.config.plan.margin
    fractions = {
        "velocities": np.abs(setup.samples.qd) / setup.arm.model.velocityLimit,
        "efforts (RNEA, nominal payload)": np.abs(setup.dynamics.tau) / setup.arm.effort_limit,
    }
    ylabels = (r"$|\dot q_i| \,/\, \dot q_{i,\max}$ [-]", r"$|\tau_i| \,/\, \tau_{i,\max}$ [-]")
    fig = Figure(figsize=(9, 7), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    for ax, (what, values), ylabel in zip(axes, fractions.items(), ylabels, strict=True):
        handles = ax.plot(t, values, label=JOINT_NAMES)  # C0, C1, C2 as everywhere
        handles.append(ax.axhline(margin, color="0.3", ls="--", lw=1, label="margin"))
        handles.append(ax.axhline(1.0, color="k", lw=1.2, label="limit"))
        _mark_corners(ax, plan)
        ax.set_ylim(0.0, 1.08 * max(1.0, float(values.max())))
        worst = SYMBOLS[int(np.argmax(values.max(axis=0)))]
        ax.set_title(f"{what}: largest {values.max():.3f} ({worst})", fontsize=10)
        labelled(ax, "t [s]" if ax is axes[-1] else "", ylabel)
    labels = [f"{name}: joint {k + 1}" for k, name in enumerate(SYMBOLS)]
    labels += [f"[plan] margin = {margin:g}", "limit (the URDF's <limit>)"]
    legend_below(fig, handles, labels, ncol=5)
    title = f"Joint velocities and efforts over their limits: {_about(plan)}"
    fig.suptitle(wrapped(title, fig))
    return fig
