"""Figures of the sweeps: error against δz and M per controller, the maps, the linearisation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

from rrp_arm.io.plots import ERROR_FLOOR, save
from rrp_arm.study.scenarios import TRACKING_THRESHOLD
from rrp_arm.study.sweep import SweepResults

SWEEP_FIGURES: tuple[str, ...] = ("dz", "M", "linearisation")
"""Base names of the sweeps' figures, besides one ``map_<controller>`` per map controller."""


def plot_sweeps(results: SweepResults, folder: Path) -> list[Path]:
    """Write the sweeps' figures: error against δz and M, the two maps, the linearisation."""
    paths = []
    for key, result, unit, scale in (
        ("dz", results.dz, "start offset δz [cm]", 100.0),
        ("M", results.M, "payload M [kg]", 1.0),
    ):
        fig = Figure(figsize=(8, 5), layout="constrained")
        ax = fig.subplots()
        for k, controller in enumerate(results.config.controllers):
            cols = result.columns(controller)
            x = np.array([getattr(result.specs[i], key) for i in cols]) * scale
            ax.semilogy(x, np.maximum(result.final_error[cols], ERROR_FLOOR), "o-", ms=3,
                        color=f"C{k}", label=f"{controller}, final")  # fmt: skip
            ax.semilogy(x, np.maximum(result.max_error[cols], ERROR_FLOOR), "--", lw=1,
                        color=f"C{k}", label=f"{controller}, max")  # fmt: skip
        if key == "dz" and "open-loop" in results.config.controllers:
            table = results.linear_comparison()
            table = table[table[:, 0] != 0.0]  # the prediction is exactly 0 on the plan
            ax.semilogy(table[:, 0] * scale, table[:, 1], ":", color="k",
                        label="open-loop, final, linearised")  # fmt: skip
        ax.axhline(TRACKING_THRESHOLD, color="0.5", lw=0.8, ls="-.")
        ax.set_xlabel(unit)
        ax.set_ylabel("end-effector error ratio [-]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8, ncol=2)
        ax.set_title(f"Error ratio against the {unit.split(' [')[0]} (2 s motion)")
        paths += save(fig, folder, key)

    map_dz, map_M = results.map_dz, results.map_M
    for controller in results.config.map_controllers:
        cols = results.map.columns(controller)
        final = results.map.final_error[cols].reshape(len(map_M), len(map_dz))
        fig = Figure(figsize=(7, 5.5), layout="constrained")
        ax = fig.subplots()
        mesh = ax.pcolormesh(
            map_dz * 100.0, map_M, np.maximum(final, ERROR_FLOOR), shading="nearest",
            norm=LogNorm(vmin=max(final.min(), ERROR_FLOOR), vmax=final.max()), cmap="viridis",
        )  # fmt: skip
        fig.colorbar(mesh, ax=ax, label="final end-effector error ratio [-]")
        ax.set_xlabel("start offset δz [cm]")
        ax.set_ylabel("payload M [kg]")
        ax.set_title(f"{controller}: final error ratio over (δz, M)")
        paths += save(fig, folder, f"map_{controller}")

    if "open-loop" not in results.config.controllers:
        return paths
    histories = results.open_loop_histories((0.001, 0.005, 0.01, 0.02))
    fig = Figure(figsize=(12, 4.8), layout="constrained")
    ax_t, ax_dz = fig.subplots(1, 2)
    t = results.dz.t
    for k, (dz, (simulated, predicted)) in enumerate(histories.items()):
        ax_t.semilogy(t, np.maximum(simulated, ERROR_FLOOR), color=f"C{k}",
                      label=f"δz = {dz * 100:g} cm, simulated")  # fmt: skip
        ax_t.semilogy(t, np.maximum(predicted, ERROR_FLOOR), "--", color=f"C{k}",
                      label=f"δz = {dz * 100:g} cm, linearised")  # fmt: skip
    ax_t.set_xlabel("t [s]")
    ax_t.set_ylabel("open-loop error ratio [-]")
    ax_t.set_title("Linear growth until the nonlinearity takes over")
    ax_t.grid(True, which="both", alpha=0.3)
    ax_t.legend(fontsize=7, ncol=2)
    table = results.linear_comparison()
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
    paths += save(fig, folder, "linearisation")
    return paths
