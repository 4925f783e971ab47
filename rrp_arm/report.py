"""The Markdown of ``report.md`` and of the docs' generated tables.

Everything here is built from the results (or from a ``summary.json`` document), so that the
report and the committed docs show the same numbers.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from rrp_arm.checker import CheckReport
from rrp_arm.config import CONTROLLER_NAMES
from rrp_arm.outputs import ANIMATION_FILE, SWEEP_FOLDER
from rrp_arm.sweep import SweepResults

if TYPE_CHECKING:  # the pipeline imports this module to write the report
    from rrp_arm.pipeline import RunResults


def results_table(summary: dict[str, Any], *, timing: bool) -> list[str]:
    """The scenarios' results as Markdown table lines, from a ``summary.json`` document.

    Args:
        summary: The document (see :meth:`RunResults.summary`).
        timing: Include the wall time (which changes from run to run).

    Returns:
        The table's lines.
    """
    header = (
        "| scenario | simulated payload [kg] | status | max error ratio | final error ratio "
        "| leaves joint limits at [s] | solver evaluations |"
    )
    rule = "|---|---|---|---|---|---|---|"
    if timing:
        header += " wall time [s] |"
        rule += "---|"
    lines = [header, rule]
    for name, s in summary["scenarios"].items():
        t_violation = s["limit_violation_time"]
        row = (
            f"| {name} | {summary['config']['scenarios'][name]['M']:g} | {s['status']} "
            f"| {s['max_ee_error_ratio']:.3e} | {s['final_ee_error_ratio']:.3e} "
            f"| {'—' if t_violation is None else f'{t_violation:.3f}'} | {s['nfev']} |"
        )
        if timing:
            row += f" {s['wall_s']:.3f} |"
        lines.append(row)
    return lines


def controllers_table(summary: dict[str, Any]) -> list[str]:
    """Scenario × controller results as Markdown table lines, from a ``summary.json``."""
    lines = [
        "| scenario | controller | max error ratio | error ratio after 0.5 s | final error ratio "
        "| peak \\|τ1\\| [N·m] | peak \\|τ2\\| [N·m] | peak \\|f3\\| [N] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, record in summary["scenarios"].items():
        for controller, c in record["controllers"].items():
            tau = c["max_abs_tau"]
            lines.append(
                f"| {name} | {controller} | {c['max_ee_error_ratio']:.3e} "
                f"| {c['max_ee_error_ratio_after_0_5_s']:.3e} | {c['final_ee_error_ratio']:.3e} "
                f"| {tau[0]:.3f} | {tau[1]:.3f} | {tau[2]:.3f} |"
            )
    return lines


def sweep_markdown(sweeps: SweepResults, folder: str = "sweep") -> list[str]:
    """The sweeps' section of a report: worst cases, the linearisation, the figures."""
    lines = [
        "| controller | worst final error ratio, δz ∈ [−2, 2] cm | worst final error ratio, "
        "M ∈ [0.3, 0.8] kg |",
        "|---|---|---|",
    ]
    for controller in CONTROLLER_NAMES:
        worst = []
        for result in (sweeps.dz, sweeps.M):
            cols = [i for i, s in enumerate(result.specs) if s.controller == controller]
            worst.append(float(result.final_error[cols].max()))
        lines.append(f"| {controller} | {worst[0]:.3e} | {worst[1]:.3e} |")
    lin = sweeps.summary()["linearisation"]
    direction = ", ".join(f"{round(v, 3) + 0.0:.3f}" for v in lin["direction_q"])  # no "-0.000"
    tip = ", ".join(f"{round(v, 3) + 0.0:.3f}" for v in lin["direction_tip"])
    lines += [
        "",
        f"Linearised open loop along the plan: the largest singular value of the position block "
        f"of Φ(T) is {lin['sigma_max_position_block']:.4g}, along δq(0) ∝ ({direction}); a "
        f"start offset of the tip grows at most {lin['sigma_max_tip']:.4g} times, along "
        f"({tip}). A 1 cm offset along z is predicted to end at an error ratio of "
        f"{lin['predicted_final_error_ratio_per_cm']:.4g}; over the last second of the motion "
        f"‖Φ‖ grows {lin['phi_growth_last_second']:.4g} times.",
        "",
    ]
    for name, caption in (
        ("dz", "error ratio against the start offset"),
        ("M", "error ratio against the payload"),
        ("map_open-loop", "open loop over (δz, M)"),
        ("map_computed-torque", "computed torque over (δz, M)"),
        ("linearisation", "linearised prediction against simulation"),
    ):
        lines.append(f"![{caption}]({folder}/{name}.png)")
    lines.append("")
    return lines


def report_markdown(
    results: RunResults, check: CheckReport, sweeps: SweepResults | None = None
) -> str:
    """``report.md``: the checker's verdict, the results tables and the figures.

    Args:
        results: The run.
        check: The checker's report.
        sweeps: The sensitivity sweeps, if run.

    Returns:
        Markdown text.
    """
    worst = max((*check.checks, *check.skew), key=lambda c: c.max_rel)
    summary = results.summary()
    lines = [
        "# rrp_arm report",
        "",
        "Written by `make report` (`rrp-arm report`); every number below comes from this run.",
        "",
        "## Pinocchio against the report's closed form",
        "",
        f"`rrp-arm check`: {check.samples} random states (seed {check.seed}) and "
        f"{check.n_states - check.samples} edge states; "
        f"{'every check passed' if check.passed else 'SOME CHECKS FAILED'}. Largest relative "
        f"error: {worst.max_rel:.2e} ({worst.name}), tolerance {worst.tol:.0e}. "
        "Details: [check.json](check.json).",
        "",
        "## Scenarios",
        "",
        *results_table(summary, timing=True),
    ]
    solver, control = results.config.solver, results.config.control
    sampling = "continuous" if control.continuous else f"sampled every {control.period:g} s (ZOH)"
    lines += [
        "",
        f"Error ratio e(t) = ‖p(t) − p_d(t)‖ / ‖B − A‖, for the first controller run. Forward "
        f"dynamics: `solve_ivp`, torque_interp = {solver.torque_interp}, rtol {solver.rtol:g}, "
        f"atol {solver.atol:g}. Wall time is the forward simulation alone.",
        "",
        "## Controllers",
        "",
        *controllers_table(summary),
        "",
        f"Feedback: ω_n = {control.omega_n:g} rad/s, ζ = {control.zeta:g}, {sampling}; "
        "the controllers use the nominal model (the [arm] payload) in every scenario.",
        "",
    ]
    for name, group in results.by_scenario().items():
        lines += [f"### {name}", ""]
        lines.append(f"![{name}: feed-forward efforts]({name}/torques.png)")
        lines.append(f"![{name}: reaction force at joint 2]({name}/reaction_force.png)")
        for i, r in enumerate(group):
            folder = name if i == 0 else f"{name}/{r.controller}"
            lines += [
                "",
                f"**{r.controller}** ({r.status}); animation, offline in a browser: "
                f"[{folder}/{ANIMATION_FILE}]({folder}/{ANIMATION_FILE})",
                "",
                f"![{name}, {r.controller}: joints against the plan]({folder}/joints.png)",
                f"![{name}, {r.controller}: end-effector error ratio]({folder}/ee_error.png)",
            ]
        lines.append("")
    if sweeps is not None:
        lines += ["## Sensitivity sweeps", "", *sweep_markdown(sweeps, SWEEP_FOLDER)]
    return "\n".join(lines)
