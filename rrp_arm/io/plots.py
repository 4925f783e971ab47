"""Figures of a scenario: efforts, joint-2 reaction, joints against the plan, tip error.

Each figure is written as PNG and SVG with a title, axis units and a legend. Figures are built on
``matplotlib.figure.Figure`` (no pyplot state), so plotting is safe in any thread and needs no
display.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from rrp_arm.study.scenarios import TRACKING_THRESHOLD, ScenarioResult, Setup

# SVG ids and metadata fixed, so that a figure's file does not change from run to run.
matplotlib.rcParams["svg.hashsalt"] = "rrp_arm"
_SVG_METADATA = {"Date": None}
_PNG_METADATA = {"Software": None}

JOINT_LABELS = ("θ1 [rad]", "θ2 [rad]", "d3 [m]")
RATE_LABELS = ("θ̇1 [rad/s]", "θ̇2 [rad/s]", "ḋ3 [m/s]")
EFFORT_LABELS = ("τ1 [N·m]", "τ2 [N·m]", "f3 [N]")
PLAN_DOT_EVERY = 40  # plan samples between two dots: every 40 ms on the 1 ms grid
ERROR_FLOOR = 1e-16  # log axis: exact zeros (t = 0 on the plan) are drawn at this floor


def save(fig: Figure, folder: Path, name: str) -> list[Path]:
    """Write a figure as ``name.png`` and ``name.svg`` into ``folder``; return both paths."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = [folder / f"{name}.png", folder / f"{name}.svg"]
    fig.savefig(paths[0], dpi=100, metadata=_PNG_METADATA)
    fig.savefig(paths[1], metadata=_SVG_METADATA)
    return paths


def _mark_violation(axes, result: ScenarioResult) -> None:
    t_violation = result.simulation.limit_violation_time
    if t_violation is None:
        return
    for i, ax in enumerate(axes):
        ax.axvline(
            t_violation,
            color="tab:red",
            ls=":",
            lw=1.2,
            label=f"leaves joint limits, t = {t_violation:.3f} s" if i == 0 else None,
        )


def plot_torques(setup: Setup, folder: Path) -> list[Path]:
    """Feed-forward efforts along the plan (section 2)."""
    t, tau = setup.samples.t, setup.dynamics.tau
    fig = Figure(figsize=(8, 7), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    for k, ax in enumerate(axes):
        ax.plot(t, tau[:, k], color=f"C{k}", label=EFFORT_LABELS[k].split(" ")[0])
        ax.set_ylabel(EFFORT_LABELS[k])
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best")
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("Feed-forward joint efforts along the plan, τ = RNEA(q, q̇, q̈), nominal payload")
    return save(fig, folder, "torques")


def plot_reaction_force(setup: Setup, folder: Path) -> list[Path]:
    """Force along joint 2's axis that link 1 exerts on link 2 (section 3)."""
    t, f2 = setup.samples.t, setup.dynamics.f2_axis
    fig = Figure(figsize=(8, 4), layout="constrained")
    ax = fig.subplots()
    ax.plot(t, f2, color="C3", label="f2_axis (along (0, −1, 0) of link 2)")
    ax.plot(t, -f2, color="C7", ls="--", lw=1, label="report's f2(2) = −f2_axis (along +y)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("force [N]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    ax.set_title("Reaction force at joint 2 along its axis (link 2 frame)")
    return save(fig, folder, "reaction_force")


def plot_joints(result: ScenarioResult, folder: Path) -> list[Path]:
    """Simulated joint positions and velocities against the plan (plan as dots)."""
    s, sim = result.samples, result.simulation
    dots = slice(None, None, PLAN_DOT_EVERY)
    fig = Figure(figsize=(11, 6.5), layout="constrained")
    axes = fig.subplots(2, 3, sharex=True)
    for k in range(3):
        for row, (planned, simulated, label) in enumerate(
            ((s.q, sim.q, JOINT_LABELS), (s.qd, sim.qd, RATE_LABELS))
        ):
            ax = axes[row, k]
            ax.plot(sim.t, simulated[:, k], color=f"C{k}", label="simulated")
            ax.plot(s.t[dots], planned[dots, k], ".", color="k", ms=3.5, label="plan")
            ax.set_ylabel(label[k])
            ax.grid(True, alpha=0.3)
        axes[1, k].set_xlabel("t [s]")
    _mark_violation(axes.ravel(), result)
    axes[0, 0].legend(loc="best", fontsize=8)
    fig.suptitle(
        f"{result.name}, {result.controller}: joint positions (top) and velocities (bottom), "
        f"simulated payload {result.payload:g} kg"
    )
    return save(fig, folder, "joints")


def plot_ee_error(result: ScenarioResult, folder: Path) -> list[Path]:
    """End-effector error ratio ‖p − p_d‖ / ‖B − A‖ on a log axis."""
    sim = result.simulation
    fig = Figure(figsize=(8, 4.5), layout="constrained")
    ax = fig.subplots()
    ax.semilogy(sim.t, np.maximum(result.ee_error_ratio, ERROR_FLOOR), color="C0", label="e(t)")
    ax.axhline(TRACKING_THRESHOLD, color="0.4", ls="--", lw=1, label="1 % (diverged above)")
    _mark_violation([ax], result)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("e = ‖p − p_d‖ / ‖B − A‖ [-]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="best")
    ax.set_title(
        f"{result.name}, {result.controller}: end-effector error ratio, "
        f"max {result.ee_error_ratio.max():.3g} ({result.status})"
    )
    return save(fig, folder, "ee_error")


def plot_plan(setup: Setup, folder: Path) -> list[Path]:
    """Write the plan's figures (efforts and joint-2 reaction) into ``folder``."""
    return plot_torques(setup, folder) + plot_reaction_force(setup, folder)


def plot_simulation(result: ScenarioResult, folder: Path) -> list[Path]:
    """Write a simulation's figures (joints against the plan, error ratio) into ``folder``."""
    return plot_joints(result, folder) + plot_ee_error(result, folder)
