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

from rrp_arm.config import CONTROLLER_NAMES
from rrp_arm.scenarios import TRACKING_THRESHOLD, ScenarioResult
from rrp_arm.sweep import (
    MAP_CONTROLLERS,
    MAP_DZ,
    MAP_M,
    SweepResults,
    linear_comparison,
    open_loop_histories,
)

# SVG ids and metadata fixed, so that a figure's file does not change from run to run.
matplotlib.rcParams["svg.hashsalt"] = "rrp_arm"
_SVG_METADATA = {"Date": None}
_PNG_METADATA = {"Software": None}

JOINT_LABELS = ("θ1 [rad]", "θ2 [rad]", "d3 [m]")
RATE_LABELS = ("θ̇1 [rad/s]", "θ̇2 [rad/s]", "ḋ3 [m/s]")
EFFORT_LABELS = ("τ1 [N·m]", "τ2 [N·m]", "f3 [N]")
PLAN_DOT_EVERY = 40  # plan samples between two dots: every 40 ms on the 1 ms grid
ERROR_FLOOR = 1e-16  # log axis: exact zeros (t = 0 on the plan) are drawn at this floor

FIGURES: tuple[str, ...] = ("torques", "reaction_force", "joints", "ee_error")
"""Base names of a scenario's figures (each written as .png and .svg)."""


def _save(fig: Figure, folder: Path, name: str) -> list[Path]:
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


def plot_torques(result: ScenarioResult, folder: Path) -> list[Path]:
    """Feed-forward efforts along the plan (section 2)."""
    t, tau = result.samples.t, result.dynamics.tau
    fig = Figure(figsize=(8, 7), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    for k, ax in enumerate(axes):
        ax.plot(t, tau[:, k], color=f"C{k}", label=EFFORT_LABELS[k].split(" ")[0])
        ax.set_ylabel(EFFORT_LABELS[k])
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best")
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("Feed-forward joint efforts along the plan, τ = RNEA(q, q̇, q̈), nominal payload")
    return _save(fig, folder, "torques")


def plot_reaction_force(result: ScenarioResult, folder: Path) -> list[Path]:
    """Force along joint 2's axis that link 1 exerts on link 2 (section 3)."""
    t, f2 = result.samples.t, result.dynamics.f2_axis
    fig = Figure(figsize=(8, 4), layout="constrained")
    ax = fig.subplots()
    ax.plot(t, f2, color="C3", label="f2_axis (along (0, −1, 0) of link 2)")
    ax.plot(t, -f2, color="C7", ls="--", lw=1, label="report's f2(2) = −f2_axis (along +y)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("force [N]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    ax.set_title("Reaction force at joint 2 along its axis (link 2 frame)")
    return _save(fig, folder, "reaction_force")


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
    return _save(fig, folder, "joints")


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
    return _save(fig, folder, "ee_error")


def plot_plan(result: ScenarioResult, folder: Path) -> list[Path]:
    """Write the plan's figures (efforts and joint-2 reaction) into ``folder``."""
    return plot_torques(result, folder) + plot_reaction_force(result, folder)


def plot_simulation(result: ScenarioResult, folder: Path) -> list[Path]:
    """Write a simulation's figures (joints against the plan, error ratio) into ``folder``."""
    return plot_joints(result, folder) + plot_ee_error(result, folder)


def plot_sweeps(results: SweepResults, folder: Path) -> list[Path]:
    """Write the sweeps' figures: error against δz and M, the two maps, the linearisation."""
    from matplotlib.colors import LogNorm

    paths = []
    for key, result, unit, scale in (
        ("dz", results.dz, "start offset δz [cm]", 100.0),
        ("M", results.M, "payload M [kg]", 1.0),
    ):
        fig = Figure(figsize=(8, 5), layout="constrained")
        ax = fig.subplots()
        for k, controller in enumerate(CONTROLLER_NAMES):
            cols = [i for i, s in enumerate(result.specs) if s.controller == controller]
            x = np.array([getattr(result.specs[i], key) for i in cols]) * scale
            ax.semilogy(x, np.maximum(result.final_error[cols], ERROR_FLOOR), "o-", ms=3,
                        color=f"C{k}", label=f"{controller}, final")  # fmt: skip
            ax.semilogy(x, np.maximum(result.max_error[cols], ERROR_FLOOR), "--", lw=1,
                        color=f"C{k}", label=f"{controller}, max")  # fmt: skip
        if key == "dz":
            table = linear_comparison(results)
            table = table[table[:, 0] != 0.0]  # the prediction is exactly 0 on the plan
            ax.semilogy(table[:, 0] * scale, table[:, 1], ":", color="k",
                        label="open-loop, final, linearised")  # fmt: skip
        ax.axhline(TRACKING_THRESHOLD, color="0.5", lw=0.8, ls="-.")
        ax.set_xlabel(unit)
        ax.set_ylabel("end-effector error ratio [-]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8, ncol=2)
        ax.set_title(f"Error ratio against the {unit.split(' [')[0]} (2 s motion)")
        paths += _save(fig, folder, key)

    for controller in MAP_CONTROLLERS:
        cols = [i for i, s in enumerate(results.map.specs) if s.controller == controller]
        final = results.map.final_error[cols].reshape(len(MAP_M), len(MAP_DZ))
        fig = Figure(figsize=(7, 5.5), layout="constrained")
        ax = fig.subplots()
        mesh = ax.pcolormesh(
            MAP_DZ * 100.0, MAP_M, np.maximum(final, ERROR_FLOOR), shading="nearest",
            norm=LogNorm(vmin=max(final.min(), ERROR_FLOOR), vmax=final.max()), cmap="viridis",
        )  # fmt: skip
        fig.colorbar(mesh, ax=ax, label="final end-effector error ratio [-]")
        ax.set_xlabel("start offset δz [cm]")
        ax.set_ylabel("payload M [kg]")
        ax.set_title(f"{controller}: final error ratio over (δz, M)")
        paths += _save(fig, folder, f"map_{controller}")

    offsets = (0.001, 0.005, 0.01, 0.02)
    histories = open_loop_histories(results, offsets)
    fig = Figure(figsize=(12, 4.8), layout="constrained")
    ax_t, ax_dz = fig.subplots(1, 2)
    t = results.dz.t
    for k, dz in enumerate(offsets):
        simulated, predicted = histories[dz]
        ax_t.semilogy(t, np.maximum(simulated, ERROR_FLOOR), color=f"C{k}",
                      label=f"δz = {dz * 100:g} cm, simulated")  # fmt: skip
        ax_t.semilogy(t, np.maximum(predicted, ERROR_FLOOR), "--", color=f"C{k}",
                      label=f"δz = {dz * 100:g} cm, linearised")  # fmt: skip
    ax_t.set_xlabel("t [s]")
    ax_t.set_ylabel("open-loop error ratio [-]")
    ax_t.set_title("Linear growth until the nonlinearity takes over")
    ax_t.grid(True, which="both", alpha=0.3)
    ax_t.legend(fontsize=7, ncol=2)
    table = linear_comparison(results)
    table = table[table[:, 0] != 0.0]
    ax_dz.semilogy(table[:, 0] * 100, table[:, 1], "-", color="k",
                   label="linearised (Φ from ABA derivatives)")  # fmt: skip
    ax_dz.semilogy(table[:, 0] * 100, np.maximum(table[:, 2], ERROR_FLOOR), "o", ms=4,
                   color="C3", label="nonlinear simulation")  # fmt: skip
    ax_dz.set_xlabel("start offset δz [cm]")
    ax_dz.set_ylabel("final error ratio at t = T [-]")
    ax_dz.set_title("Final error: prediction against simulation")
    ax_dz.grid(True, which="both", alpha=0.3)
    ax_dz.legend(fontsize=8)
    paths += _save(fig, folder, "linearisation")
    return paths
