"""The figure of the identification's accuracy against noise (``identify/noise`` in a report)."""

from __future__ import annotations

from matplotlib.figure import Figure

from rrp_arm.io.plots import legend_below
from rrp_arm.study.sweep import NoiseStudy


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
    ax.set_xlabel("position noise σ_q [rad, m]  (effort noise 1000 σ_q [N·m, N])")
    ax.set_ylabel("relative to M [-]")
    ax.grid(True, which="both", alpha=0.3)
    legend_below(fig, handles, labels, ncol=4)
    ax.set_title(
        f"Payload identification from the planned motion ({study.M:g} kg), "
        f"{study.trials} seeded trials per level"
    )
    return fig
