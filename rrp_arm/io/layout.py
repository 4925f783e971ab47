"""Where a run's files go (README.md's table of outputs): the one place that names them."""

from __future__ import annotations

from pathlib import Path

SUMMARY_FILE = "summary.json"
PLAN_FOLDER = "plan"
SWEEP_FOLDER = "sweep"
IDENTIFY_FOLDER = "identify"
ANIMATION_FILE = "animation.html"
REPORT_FILE = "report.md"
CHECK_FILE = "check.json"
# Base names of the figures, each written as .png and .svg.
PLAN_FIGURES: tuple[str, ...] = ("torques", "reaction_force", "path", "phase_plane", "limits")
SIMULATION_FIGURES: tuple[str, ...] = ("joints", "ee_error", "efforts")
ESTIMATE_FIGURES: tuple[str, ...] = ("payload_estimate",)


def run_folder(scenario: str, controller: str) -> Path:
    """A simulation's folder, relative to the output folder."""
    return Path(scenario) / controller
