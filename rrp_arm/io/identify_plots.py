"""The identification's accuracy against noise: its table and figure (``identify/`` in a report)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
from matplotlib.figure import Figure

from rrp_arm.arm.model import with_payload
from rrp_arm.io.figure_layout import grid
from rrp_arm.io.plots import legend_below, save
from rrp_arm.io.tables import csv_text
from rrp_arm.study.identify_noise import noise_study
from rrp_arm.study.scenarios import Setup

NOISE_COLUMNS = (
    "sigma_q", "sigma_tau", "mean_relative_error", "max_relative_error", "mean_relative_stderr",
    "coverage_2sigma",
)  # fmt: skip
M_IDENTIFIED = 0.6
"""Payload the study's efforts carry [kg] (the heavy payload)."""
TRIALS = 10
"""Seeded trials per noise level."""


def write_noise_study(setup: Setup, folder: Path) -> list[Path]:
    """Identify the payload of the planned motion under noise; write noise.csv and its figure."""
    s = setup.samples
    arm = with_payload(setup.arm, M_IDENTIFIED)
    data = arm.model.createData()
    tau = np.array([pin.rnea(arm.model, data, s.q[k], s.qd[k], s.qdd[k]) for k in range(len(s.t))])
    table = noise_study(setup.arm, s.t, s.q, tau, M_IDENTIFIED, trials=TRIALS,
                        config=setup.config.identify)  # fmt: skip
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "noise.csv"
    path.write_text(csv_text(NOISE_COLUMNS, table), encoding="utf-8")
    fig = Figure(figsize=(8, 5.4))
    ax = fig.subplots(gridspec_kw=grid(fig, top=0.45, bottom=0.95))
    sigma = table[:, 0]
    handles = ax.loglog(sigma, table[:, 2], "o-", color="C0")
    handles += ax.loglog(sigma, table[:, 3], "v--", color="C0", lw=1)
    handles += ax.loglog(sigma, table[:, 4], "s:", color="C1")
    handles.append(ax.axhline(0.02, color="0.5", lw=0.8, ls="-."))
    labels = ["mean |M̂ − M| / M", "max |M̂ − M| / M", "mean standard error / M", "2 % target"]
    ax.set_xlabel("position noise σ_q [rad, m]  (effort noise 1000 σ_q [N·m, N])")
    ax.set_ylabel("relative to M [-]")
    ax.grid(True, which="both", alpha=0.3)
    legend_below(fig, handles, labels, ncol=4)
    ax.set_title(f"Payload identification from the planned motion ({M_IDENTIFIED:g} kg), "
                 f"{TRIALS} seeded trials per level")  # fmt: skip
    return [path, *save(fig, folder, "noise")]
