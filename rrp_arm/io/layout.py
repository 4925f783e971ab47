"""Where a run's files go: the one place that knows file and folder names.

Layout of an output folder (a contract other tools read)::

    summary.json                              the study's document (StudyResults.to_document)
    plan/plan.csv                             t, q, q̇, q̈, τ, f2_axis, joint-2 wrench
    plan/{torques,reaction_force}.{png,svg}   the plan's efforts and joint-2 reaction
    <scenario>/<controller>/simulation.csv    t, q, q̇, tip position, ee_error_ratio
    <scenario>/<controller>/efforts.csv       t, tau1, tau2, tau3 as applied
    <scenario>/<controller>/{joints,ee_error}.{png,svg}
    <scenario>/<controller>/animation.html    the motion in meshcat, offline (viz extra)
    sweep/                                    the sweeps (rrp-arm sweep writes these alone)
    identify/summary.json, noise.csv          the identification against noise (NoiseStudy)
    identify/noise.{png,svg}                  its figure
    report.md, check.json                     rrp-arm report only (with identify/)

Every controller's files sit in ``<scenario>/<controller>/``, whichever controllers were asked
for and in whatever order.
"""

from __future__ import annotations

from pathlib import Path

SUMMARY_FILE = "summary.json"
PLAN_FOLDER = "plan"
SWEEP_FOLDER = "sweep"
IDENTIFY_FOLDER = "identify"
ANIMATION_FILE = "animation.html"
REPORT_FILE = "report.md"
CHECK_FILE = "check.json"
PLAN_FIGURES: tuple[str, ...] = ("torques", "reaction_force")
SIMULATION_FIGURES: tuple[str, ...] = ("joints", "ee_error")
ESTIMATE_FIGURES: tuple[str, ...] = ("payload_estimate",)
"""Base names of the figures (each written as .png and .svg); a controller that estimates
(adaptive) adds ESTIMATE_FIGURES to its runs."""


def run_folder(scenario: str, controller: str) -> Path:
    """A simulation's folder, relative to the output folder."""
    return Path(scenario) / controller
